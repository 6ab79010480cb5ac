"""The shared window builder: layout, 10 Hz assembly, and parity between the runtime's online path and
the dataset's batch path on simulated ODAS streams."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from synth_helpers import library, needs_espeak

from acousticdiffusion.dataset.episode import simulate_episode
from acousticdiffusion.dataset.windows import batch_inputs
from acousticdiffusion.odas.link_config import OdasConfig
from acousticdiffusion.scenes.scene import Recipe, sample_scene
from acousticdiffusion.sim.odas_format import sst_message, ssl_message
from acousticdiffusion.windows import layout as L
from acousticdiffusion.windows.assembler import OnlineAssembler, TickClock
from acousticdiffusion.windows.builder import WindowBuilder, WindowConfig
from acousticdiffusion.windows.observations import OdomObs, RecognitionObs
from acousticdiffusion.windows.online import OnlineWindows

ODAS = OdasConfig()


@pytest.fixture(scope="module")
def lib(tmp_path_factory: pytest.TempPathFactory):  # type: ignore[no-untyped-def]
    if needs_espeak.args[0]:
        pytest.skip(needs_espeak.kwargs["reason"])
    return library(tmp_path_factory)


def _episodes(cfg, lib, n: int):  # type: ignore[no-untyped-def]
    counts = {c: lib.count(c) for c in lib.audio}
    recipes = [Recipe("female", True), Recipe("male", False), Recipe(None, False), Recipe("female", False)]
    out = []
    for i in range(n):
        scfg = dataclasses.replace(cfg.scene, motion_probs=((1.0, 0, 0, 0), (0, 1.0, 0, 0), (0, 0, 1.0, 0), (0.5, 0.5, 0, 0))[i % 4])
        sc = sample_scene(scfg, counts, 9000 + i, i, recipes[i % 4])
        out.append(simulate_episode(sc, lib, cfg.sim, cfg.expert, cfg.odas))
    return out


def _online(ep, lib, rng: np.random.Generator, per_message: bool):  # type: ignore[no-untyped-def]
    """As on the robot: each hop's bytes become available at its time, cut into TCP-like chunks that
    ignore message boundaries (or one message per write); SSL and SST interleave in random order;
    odometry and recognitions are pushed when their time has come."""
    on = OnlineWindows(WindowConfig(), ODAS, lib.speech_threshold, lib.beta)
    odom, recs = list(ep.odom), list(ep.recognitions)
    chunks: dict[str, list[bytes]] = {}
    ends: dict[str, np.ndarray] = {}
    for name, msgs in (("ssl", ep.ssl_bytes), ("sst", ep.sst_bytes)):
        data = b"".join(msgs)
        ends[name] = np.cumsum([len(m) for m in msgs])
        if per_message:
            chunks[name] = list(msgs)
        else:
            cuts = np.sort(rng.choice(np.arange(1, len(data)), size=len(data) // 600, replace=False))
            chunks[name] = [data[a:b] for a, b in zip(np.r_[0, cuts], np.r_[cuts, len(data)])]
    sent = {"ssl": 0, "sst": 0}  # chunks sent
    offset = {"ssl": 0, "sst": 0}  # bytes sent
    for hop in range(len(ep.ssl_bytes)):
        t_now = ep.t0 + hop * ep.hop_s
        while odom and odom[0].t <= t_now + 1e-9:
            on.push_odom(odom.pop(0))
        while recs and recs[0].t <= t_now + 1e-9:
            on.push_recognition(recs.pop(0))
        for name in ("sst", "ssl") if rng.random() < 0.5 else ("ssl", "sst"):
            while sent[name] < len(chunks[name]) and offset[name] < ends[name][hop]:
                c = chunks[name][sent[name]]
                on.feed(name, c)
                sent[name] += 1
                offset[name] += len(c)
    for o in odom:
        on.push_odom(o)
    for r in recs:
        on.push_recognition(r)
    for name in chunks:
        for c in chunks[name][sent[name]:]:
            on.feed(name, c)
    on.finish()
    assert on.errors == []
    return on.window()


@pytest.mark.parametrize("per_message", [False, True])
def test_online_path_equals_dataset_windows(lib, per_message: bool) -> None:  # type: ignore[no-untyped-def]
    cfg, library_ = lib
    for i, ep in enumerate(_episodes(cfg, library_, 4)):
        batch = batch_inputs(ep, cfg.windows, cfg.odas, library_.speech_threshold, library_.beta)
        online = _online(ep, library_, np.random.default_rng(i), per_message)
        assert online.k == batch.k and online.pose == batch.pose and online.preferred_track == batch.preferred_track
        for name, arr in batch.arrays.items():
            assert np.array_equal(arr, online.arrays[name]), (i, name, np.abs(arr - online.arrays[name]).max())
            assert arr.dtype == np.dtype(L.ARRAYS[name][1])


def test_window_contents(lib) -> None:  # type: ignore[no-untyped-def]
    cfg, library_ = lib
    eps = _episodes(cfg, library_, 4)
    seen_attract = False
    for ep in eps:
        w = batch_inputs(ep, cfg.windows, cfg.odas, library_.speech_threshold, library_.beta).arrays
        assert w["bev"].shape == (6, 64, 64)
        assert w["bev"][:3].max() == 0.0 and w["bev"][:3].min() >= -1.0  # normalized log-odds
        assert 0.0 <= w["bev"][3:].min() and w["bev"][3:].max() <= 1.0  # ray maps
        mask = w["doa"][..., 7]
        assert set(np.unique(mask)) <= {0.0, 1.0}
        assert not w["doa"][mask == 0].any()  # masked rows are all zero
        on = mask == 1
        assert np.allclose(w["doa"][on][:, 0] ** 2 + w["doa"][on][:, 1] ** 2, 1.0, atol=1e-5)
        assert np.allclose(w["ego_pose"][-1], 0.0)  # the current pose is the origin of its own frame
        has_caller = bool(ep.scene.by_role("caller"))
        if w["latent_mask"] == 1.0:
            assert np.abs(w["latent"]).sum() > 0
            seen_attract = True
            assert has_caller or bool(ep.scene.by_role("competing"))
        else:
            assert not w["latent"].any()
        if not has_caller:
            assert w["doa"][..., 4].max() == 0.0  # no speech, no ATTRACT token
    assert seen_attract


def _msg_ssl(ts: int) -> dict:
    return {"type": "ssl", "timestamp": ts, "pots": np.array([[1.0, 0.0, 0.0, 0.5]] * 2), "azimuth": np.array([0.0, 1.0]),
            "elevation": np.array([0.1, 1.5]), "near_vertical": np.array([False, True]), "inactive": np.array([False, False]),
            "accepted": np.array([True, False])}  # as the parser flags them: the second potential is near-vertical


def _msg_sst(ts: int, tid: int, az: float, act: float, near_vertical: bool = False) -> dict:
    return {"type": "sst", "timestamp": ts, "id": np.array([tid, 0, 0, 0]), "tag": ["dynamic", "", "", ""], "xyz": np.zeros((4, 3)),
            "activity": np.array([act, 0, 0, 0]), "azimuth": np.array([az, np.nan, np.nan, np.nan]),
            "elevation": np.array([0.2, np.nan, np.nan, np.nan]), "near_vertical": np.array([near_vertical, False, False, False]),
            "inactive": np.array([act < 0.5, True, True, True]),
            "accepted": np.array([act >= 0.5 and not near_vertical, False, False, False])}  # the parser's flag


def test_assembler_keeps_the_latest_observation_per_track_per_tick_and_filters() -> None:
    from acousticdiffusion.odas.observations import SslObs, SstObs

    asm = OnlineAssembler(TickClock())
    asm.push_odom(OdomObs(0.0, 0.0, 0.0, 0.0))
    asm.push_odom(OdomObs(0.05, 0.0, 0.0, 0.0))  # odometry has not reached tick 1 (t = 0.1 s) yet
    closed = []
    # hops 1..12 are tick 1 (t <= 0.1 s); track 7 moves from 0.5 to 0.6 rad inside the tick
    for ts in range(1, 13):
        closed += asm.push_ssl(SslObs.from_event(_msg_ssl(ts)))
        closed += asm.push_sst(SstObs.from_event(_msg_sst(ts, 7, 0.5 if ts < 12 else 0.6, 1.0)))
    assert closed == []  # not closed until both streams pass it
    closed += asm.push_ssl(SslObs.from_event(_msg_ssl(13)))
    assert closed == []
    closed += asm.push_sst(SstObs.from_event(_msg_sst(13, 7, 0.7, 1.0, near_vertical=True)))
    assert closed == []  # both streams passed tick 1, odometry did not: no stale pose
    closed += asm.push_odom(OdomObs(0.1, 0.0, 0.0, 0.0))
    assert [t.k for t in closed] == [1]
    (tick,) = closed
    assert len(tick.tracks) == 1 and tick.tracks[0].azimuth == 0.6 and tick.tracks[0].timestamp == 12
    assert tick.ssl is not None and tick.ssl.timestamp == 12
    assert tick.ssl.accepted.tolist() == [True, False]  # the near-vertical potential is filtered
    tick2 = asm.flush()[0]
    assert tick2.tracks[0].accepted is False  # near-vertical track: filtered

    b = WindowBuilder(WindowConfig(), 0.5, 0.6)
    b.apply(tick)
    w = b.window().arrays
    assert w["doa"][-1, 0, 7] == 1.0 and abs(np.arctan2(w["doa"][-1, 0, 1], w["doa"][-1, 0, 0]) - 0.6) < 1e-6
    assert w["doa"][-1, 0, 4] == 0.0  # no recognition yet: NEUTRAL
    assert w["bev"][5].max() > 0.9 and w["bev"][4].max() == 0.0  # neutral ray, no attract ray
    asm2 = OnlineAssembler(TickClock())
    asm2.push_odom(OdomObs(0.0, 0.0, 0.0, 0.0))
    asm2.push_recognition(RecognitionObs(0.05, 7, 5.0, 0.9, np.ones(L.LATENT_DIM, dtype=np.float32)))
    for ts in range(1, 13):
        asm2.push_ssl(SslObs.from_event(_msg_ssl(ts)))
        asm2.push_sst(SstObs.from_event(_msg_sst(ts, 7, 0.6, 1.0)))
    b2 = WindowBuilder(WindowConfig(), 0.5, 0.6)
    b2.run(asm2.flush())
    w2 = b2.window().arrays
    assert w2["doa"][-1, 0, 4] == 1.0 and abs(w2["doa"][-1, 0, 6] - (0.6 + 0.4 * 0.9)) < 1e-6
    assert w2["latent_mask"] == 1.0 and w2["latent"].sum() == L.LATENT_DIM
    assert w2["bev"][4].max() > 0.9 and w2["bev"][5].max() == 0.0


def test_tick_clock_is_exact_integer_arithmetic() -> None:
    c = TickClock()
    assert [c.tick_of(ts) for ts in (1, 12, 13, 25, 26)] == [1, 1, 2, 2, 3]  # 12.5 hops per tick
    assert c.time_of_tick(3) == 0.3


def test_layout_version_mismatch_is_a_clear_error() -> None:
    with pytest.raises(L.LayoutError, match=r"layout version 'ad-windows-0'.*does not match.*ad-windows-2.*regenerate"):
        L.check_layout_version("ad-windows-0", "some/manifest.json")
    L.check_layout_version(L.LAYOUT_VERSION, "ok")
    # a model of layout 1 (no occupancy array) runs on layout 2 windows; nothing else is compatible
    assert L.model_layout_ok("ad-windows-1", L.LAYOUT_VERSION) and L.model_layout_ok("x", "x")
    assert not L.model_layout_ok("ad-windows-0", L.LAYOUT_VERSION) and not L.model_layout_ok("ad-windows-2", "ad-windows-1")


def test_serialized_messages_round_trip_through_the_online_parser() -> None:
    on = OnlineWindows(WindowConfig(), ODAS, 0.5, 0.6)
    on.push_odom(OdomObs(0.0, 0.0, 0.0, 0.0))
    pots = np.array([[0.0, 0.0, 1.0, 0.0]] * 4)
    data_ssl = b"".join(ssl_message(ts, pots).encode() for ts in range(1, 40))
    data_sst = b"".join(sst_message(ts, np.zeros(4, dtype=np.int64), np.zeros((4, 3)), np.zeros(4)).encode() for ts in range(1, 40))
    on.feed("ssl", data_ssl)
    on.feed("sst", data_sst)
    on.finish()
    assert on.ticks_applied == 4 and on.errors == []
