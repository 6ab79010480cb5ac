"""The real-ODAS loop's parts, without odaslive: scene files, renderer, profile, robot, scoring,
the trial machinery (against a stand-in process, tests/fake_odaslive.py), the corpus and its CI
slice replayed through the runtime. The runs with a real odaslive are in test_odasloop_odas.py
(marker ``odas``, ``scripts/test.sh -m odas``)."""

from __future__ import annotations

import json
import math
import socket
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from acousticdiffusion.odas.link_config import OdasConfig
from acousticdiffusion.odas.observations import SstObs
from acousticdiffusion.odasloop import score
from acousticdiffusion.odasloop.array import ArrayGeometry, OdasProfile
from acousticdiffusion.odasloop.odaslive import OdasDied, OdasliveMissing, find_odaslive
from acousticdiffusion.odasloop.render import (
    RoomRenderer,
    _Images,
    early_rir,
    source_signal,
    to_s16le,
)
from acousticdiffusion.odasloop.robot import OdasGoalController, PathController, ScriptedMotion, Unicycle, UnicycleLimits
from acousticdiffusion.odasloop.scene import LoopScene, RoomSpec, load_scene, shipped_scenes, validate
from acousticdiffusion.tomlconfig import ConfigError

SLICE = Path(__file__).parents[1] / "data" / "odas_corpus"
FAKE = Path(__file__).parents[1] / "fake_odaslive.py"


def _bursts(seconds: float, seed: int = 0, rate: int = 16000) -> np.ndarray:
    """Speech-like noise bursts (0.3 s on, 0.3 s off)."""
    rng = np.random.default_rng(seed)
    n = int(seconds * rate)
    t = np.arange(n) / rate
    return (rng.standard_normal(n) * 0.1 * ((t % 0.6) < 0.3)).astype(np.float64)


@pytest.fixture()
def wav(tmp_path: Path) -> Path:
    import soundfile as sf

    p = tmp_path / "burst.wav"
    sf.write(str(p), _bursts(4.0), 16000)
    return p


def _scene_text(audio: str = "burst.wav", extra_source: str = "", **over: str) -> str:
    src = {"cls": '"caller_female"', "position_m": "[5.0, 3.0, 1.0]", "audio": f'"{audio}"'} | over
    body = "\n".join(f"{k} = {v}" for k, v in src.items())
    return textwrap.dedent(f"""\
        description = "test"
        duration_s = 3.0
        [room]
        size_m = [7.0, 5.0, 3.0]
        rt60_s = 0.3
        noise_dbfs = -60.0
        [robot]
        start = [2.0, 2.5, 0.0]
        [[sources]]
        name = "caller"
        role = "caller"
        """) + body + "\n" + extra_source


def _scene(tmp_path: Path, wav: Path, **over: str) -> LoopScene:
    p = tmp_path / "scene.toml"
    p.write_text(_scene_text(audio=wav.name, **over))
    return load_scene(p)


# ---- scene files ------------------------------------------------------------------------------------
def test_every_shipped_scene_loads_and_the_issue_scenes_are_there() -> None:
    names = shipped_scenes()
    for want in ("caller_only", "caller_music", "caller_telephone", "caller_calm_talker", "caller_behind", "caller_two_distractors"):
        assert want in names
    from acousticdiffusion.odasloop.scene import resolve_scene

    for n in names:
        sc = resolve_scene(n)
        assert sc.caller is not None and len(sc.seeds) >= 2
    behind = resolve_scene("caller_behind")
    x, y, yaw = behind.robot.start
    c = behind.caller
    assert abs(math.remainder(math.atan2(c.position_m[1] - y, c.position_m[0] - x) - yaw, 2 * math.pi)) > math.radians(120)
    two = resolve_scene("caller_two_distractors")
    assert len(two.by_role("distractor")) == 2


@pytest.mark.parametrize(("over", "needle"), [
    ({"cls": '"banjo"'}, "`cls` = 'banjo': unknown source class"),
    ({"position_m": "[9.0, 3.0, 1.0]"}, "`position_m` = [9.0, 3.0, 1.0]: outside the room"),
    ({"audio": '"missing.wav"'}, "`audio` ="),
    ({"level_db": "5.0"}, "`level_db` = 5.0"),
    ({"colour": '"red"'}, "unknown key(s) 'colour'"),
])
def test_bad_scene_files_name_the_file_and_key(tmp_path: Path, wav: Path, over: dict, needle: str) -> None:
    p = tmp_path / "bad.toml"
    p.write_text(_scene_text(**({"audio": wav.name} | {k: v.strip('"') if k == "audio" else v for k, v in over.items()})))
    with pytest.raises(ConfigError) as e:
        load_scene(p)
    msg = str(e.value)
    assert str(p) in msg and "[[sources]] 1" in msg and needle in msg
    if "missing" in str(over.get("audio", "")):
        assert "file not found" in msg


def test_wrong_sample_rate_is_an_error_naming_file_and_key(tmp_path: Path) -> None:
    import soundfile as sf

    sf.write(str(tmp_path / "cd.wav"), _bursts(1.0, rate=22050), 22050)
    p = tmp_path / "rate.toml"
    p.write_text(_scene_text(audio="cd.wav"))
    with pytest.raises(ConfigError, match=r"rate.toml \[\[sources\]\] 1: `audio` = .*cd.wav.*22050 Hz; the loop needs 16000"):
        load_scene(p)


def test_room_and_robot_errors_name_their_table(tmp_path: Path, wav: Path) -> None:
    p = tmp_path / "r.toml"
    p.write_text(_scene_text(audio=wav.name).replace("rt60_s = 0.3", "rt60_s = 9.0"))
    with pytest.raises(ConfigError, match=r"\[room\]: `rt60_s` = 9.0"):
        load_scene(p)
    p.write_text(_scene_text(audio=wav.name).replace("start = [2.0, 2.5, 0.0]", "start = [20.0, 2.5, 0.0]"))
    with pytest.raises(ConfigError, match=r"\[robot\]: `start`"):
        load_scene(p)


# ---- geometry and profile ---------------------------------------------------------------------------
def test_array_sits_where_the_runtime_extrinsic_says() -> None:
    geo, ext = ArrayGeometry(), OdasConfig()
    mics = geo.in_room((3.0, 2.0, 0.0), 0.2, ext)
    centre = mics.mean(axis=0)
    np.testing.assert_allclose(centre, [3.0 - 0.25, 2.0, 0.5], atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(mics - centre, axis=1), geo.side_m / math.sqrt(2))
    # array yaw = base yaw + 180 deg: mic 1 (array +x) lies behind the base
    assert mics[0, 0] < centre[0]
    turned = geo.in_room((3.0, 2.0, math.pi / 2), 0.2, ext)
    np.testing.assert_allclose(turned.mean(axis=0), [3.0, 2.0 - 0.25, 0.5], atol=1e-12)


def test_profile_is_our_socket_dgss_profile_with_the_given_ports() -> None:
    text = OdasProfile(raw_port=41001, ssl_port=41002, sst_port=41003, separated_port=41004).text()
    assert text.count("{") == text.count("}") and text.count("(") == text.count(")")
    assert 'raw: {' in text and 'port = 41001' in text.split("mapping")[0]
    for port in (41002, 41003, 41004):
        assert f'type = "socket"; ip = "127.0.0.1"; port = {port};' in text
    assert 'mode_sep = "dgss";' in text and 'nBits = 16; nChannels = 4;' in text
    assert text.count("mu = (") == 4 and "angle = (90.0, 100.0)" in text
    with pytest.raises(ValueError, match="separation"):
        OdasProfile(1, 2, 3, 4, separation="beam")
    with pytest.raises(ValueError, match="raw_port"):
        OdasProfile(0, 2, 3, 4)


def test_profile_writes_the_sst_energy_model_it_is_given_and_refuses_a_reversed_one() -> None:
    from acousticdiffusion.odasloop.trial import TrialSettings

    sst = lambda p: p.text().split("sst: {")[1].split("sss: {")[0]  # noqa: E731
    default = sst(OdasProfile(1, 2, 3, 4))
    assert "active = ( { weight = 1.0; mu = 0.3; sigma2 = 0.0025; } );" in default
    assert "inactive = ( { weight = 1.0; mu = 0.15; sigma2 = 0.0025; } );" in default
    low = sst(OdasProfile(1, 2, 3, 4, energy_mu=(0.2, 0.08)))
    assert "active = ( { weight = 1.0; mu = 0.2; sigma2" in low and "inactive = ( { weight = 1.0; mu = 0.08; sigma2" in low
    for bad in ((0.15, 0.3), (0.3, 0.0), (1.2, 0.1), (0.3,)):
        with pytest.raises(ValueError, match="energy_mu"):
            OdasProfile(1, 2, 3, 4, energy_mu=bad)  # type: ignore[arg-type]
        with pytest.raises(ValueError, match="odas_energy_mu"):  # refused before a trial starts anything
            TrialSettings(odas_energy_mu=bad)  # type: ignore[arg-type]


def test_profile_writes_the_sst_probation_it_is_given_and_refuses_a_bad_one() -> None:
    from acousticdiffusion.odasloop.trial import TrialSettings

    sst = lambda p: p.text().split("sst: {")[1].split("sss: {")[0]  # noqa: E731
    assert "N_prob = 5; theta_prob = 0.8;" in sst(OdasProfile(1, 2, 3, 4))  # ODAS's ReSpeaker numbers
    assert "N_prob = 40; theta_prob = 0.6;" in sst(OdasProfile(1, 2, 3, 4, probation=(40, 0.6)))
    assert "N_prob = 40;" in sst(OdasProfile(1, 2, 3, 4, probation=(40.0, 0.6)))  # libconfig wants an int
    assert TrialSettings(odas_probation=(40.0, 0.6)).odas_probation == (40, 0.6)  # and trial.json records that
    for bad in ((0, 0.8), (5.5, 0.8), (5, 1.0), (5, 0.0), (5,), ("a", 0.8)):
        with pytest.raises(ValueError, match="probation"):
            OdasProfile(1, 2, 3, 4, probation=bad)  # type: ignore[arg-type]
        with pytest.raises(ValueError, match="odas_probation"):  # refused before a trial starts anything
            TrialSettings(odas_probation=bad)  # type: ignore[arg-type]


# ---- renderer ---------------------------------------------------------------------------------------
def test_early_rir_puts_each_image_at_its_delay_and_distance_loss() -> None:
    im = _Images(pos=np.array([[3.0, 0.0, 0.0]]), gain=np.array([1.0]), t_cut=0.05, tail=np.zeros((2, 10)))
    mics = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]])
    h = early_rir(im, mics)
    for m, d in enumerate((3.0, 2.0)):
        k = int(np.argmax(np.abs(h[m])))
        assert abs(k - d / 343.0 * 16000) <= 0.5 + 1e-9
        assert h[m].sum() == pytest.approx(1 / (4 * math.pi * d), rel=0.02)


def _renderer(tmp_path: Path, wav: Path, noise: str = "-120.0") -> tuple[LoopScene, RoomRenderer, np.ndarray]:
    sc = _scene(tmp_path, wav)
    sc = validate(LoopScene(**{**sc.__dict__, "room": RoomSpec(size_m=(7.0, 5.0, 3.0), rt60_s=0.3, max_order=3, noise_dbfs=float(noise))}))
    x, _ = source_signal(sc, sc.sources[0], np.random.default_rng(0))
    mics = ArrayGeometry().in_room(sc.robot.start, 0.2, OdasConfig())
    return sc, RoomRenderer(sc, [x], mics, seed=0), mics


def test_static_blocks_equal_one_long_convolution(tmp_path: Path, wav: Path) -> None:
    sc, r, mics = _renderer(tmp_path, wav)
    out = np.concatenate([r.block(b, mics) for b in range(r.blocks)])
    x = r.signals[0]
    h = early_rir(r.images[0], mics)
    for m in range(4):
        want = np.convolve(x, h[m])[: out.shape[0]] + r._tail[m, : out.shape[0]]
        np.testing.assert_allclose(out[:, m], want, atol=1e-5)  # sensor noise at -120 dBFS


def test_a_moving_array_has_no_click_at_block_boundaries(tmp_path: Path) -> None:
    import soundfile as sf

    wav = tmp_path / "steady.wav"
    sf.write(str(wav), np.random.default_rng(3).standard_normal(48000) * 0.05, 16000)
    sc, r, mics = _renderer(tmp_path, wav)
    geo, ext = ArrayGeometry(), OdasConfig()
    r.block(9, geo.in_room(sc.robot.start, 0.2, ext))
    x, y, yaw = sc.robot.start
    jumped = geo.in_room((x + 0.3, y, yaw + 0.6), 0.2, ext)  # far more than 0.1 s of motion
    y_new = r.block(10, jumped)
    # the first sample is (almost) the old response's output, the last fade sample the new one's
    old = RoomRenderer(sc, r.signals, mics, seed=0)
    new = RoomRenderer(sc, r.signals, mics, seed=0)  # same images and tail; its first block has no fade
    y_old, y_jump = old.block(10, mics), new.block(10, jumped)
    w = (np.arange(r.fade) + 0.5) / r.fade
    np.testing.assert_allclose(y_new[: r.fade], (1 - w[:, None]) * y_old[: r.fade] + w[:, None] * y_jump[: r.fade], atol=1e-5)
    np.testing.assert_allclose(y_new[r.fade:], y_jump[r.fade:], atol=1e-5)
    assert np.abs(y_old[:20] - y_jump[:20]).max() > 1e-3  # the two responses really differ there


def test_source_level_is_the_direct_sound_at_one_metre(tmp_path: Path) -> None:
    import soundfile as sf

    wav = tmp_path / "steady.wav"
    sf.write(str(wav), np.random.default_rng(3).standard_normal(32000) * 0.05, 16000)  # sounds throughout
    sc = _scene(tmp_path, wav, level_db="-26.0", start_s="1.0")
    x, clip = source_signal(sc, sc.sources[0], np.random.default_rng(1))
    assert clip == -1 and x.size == 3 * 16000
    assert np.all(x[:16000] == 0.0)  # silent before start_s
    active = np.abs(x) > 0
    rms_1m = float(np.sqrt(np.mean(x[active] ** 2))) / (4 * math.pi)
    assert 20 * math.log10(rms_1m) == pytest.approx(-26.0, abs=0.2)


def test_to_s16le_interleaves_and_counts_clipping() -> None:
    data, clipped = to_s16le(np.array([[0.5, -0.5, 1.2, 0.0]]))
    assert np.frombuffer(data, "<i2").tolist() == [16384, -16384, 32767, 0] and clipped == 1


# ---- robot ------------------------------------------------------------------------------------------
@settings(max_examples=40, deadline=None)
@given(st.lists(st.tuples(st.floats(-2, 2), st.floats(-3, 3)), min_size=1, max_size=60))
def test_unicycle_respects_its_limits_and_the_room(cmds: list[tuple[float, float]]) -> None:
    lim = UnicycleLimits()
    u = Unicycle((2.0, 2.0, 0.3), (5.0, 4.0), [(3.0, 2.0)], lim)
    for v, w in cmds:
        v0, w0 = u.v, u.w
        x, y, _ = u.step(v, w, 0.05)
        assert abs(u.v) <= lim.v_max + 1e-12 and abs(u.w) <= lim.w_max + 1e-12
        assert abs(u.v - v0) <= lim.a_max * 0.05 + 1e-12 or u.v == 0.0
        assert abs(u.w - w0) <= lim.alpha_max * 0.05 + 1e-12
        assert lim.wall_margin_m - 1e-9 <= x <= 5.0 - lim.wall_margin_m + 1e-9
        assert math.hypot(x - 3.0, y - 2.0) >= lim.source_margin_m - 1e-9 or (x, y) == (2.0, 2.0)


def test_unicycle_is_blocked_by_a_source() -> None:
    u = Unicycle((2.0, 2.0, 0.0), (6.0, 4.0), [(2.8, 2.0)])
    u.advance(lambda p: (0.35, 0.0), 5.0)
    assert u.blocked_steps > 0 and u.pose[0] < 2.8 - 0.5 + 0.01


def test_odas_goal_picks_the_most_active_live_track() -> None:
    def sst(accepted: list[bool]) -> SstObs:  # the parser's flag: 7 is near-vertical, the empty slot never accepted
        return SstObs(9, np.array([3, 5, 7, 0]), np.array([0.1, -1.0, 2.0, np.nan]), np.zeros(4),
                      np.array([0.9, 0.95, 0.99, 0.0]), np.array(accepted))

    assert OdasGoalController.goal_bearing(sst([True, True, False, False])) == -1.0
    assert OdasGoalController.goal_bearing(sst([False, False, False, False])) is None
    ctl = OdasGoalController(lambda: sst([True, False, False, False]))
    ctl.poll(0.0, (0.0, 0.0, 0.0))
    assert ctl.received[-1]["type"] == "path" and ctl.command((0.0, 0.0, 0.0))[0] > 0  # 0.1 rad ahead: drive


def test_path_controller_follows_published_json_lines() -> None:
    ctl = PathController()
    try:
        line = {"type": "path", "seq": 1, "t": 1.0, "pose": [0.0, 0.0, 0.0], "path": [[0.1 * k, 0.0] for k in range(1, 30)]}
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            s.sendto(json.dumps(line).encode() + b"\n", ("127.0.0.1", ctl.port))
        for _ in range(100):
            ctl.poll(1.0, (0.0, 0.0, 0.0))
            if ctl.received:
                break
            import time

            time.sleep(0.01)
        assert ctl.received and ctl.received[0]["type"] == "path"
        v, w = ctl.command((0.0, 0.0, 0.0))
        assert v > 0 and abs(w) < 1e-9
    finally:
        ctl.close()


def test_scripted_motion() -> None:
    assert ScriptedMotion("turn", w=0.3).command((0, 0, 0)) == (0.0, 0.3)
    with pytest.raises(ValueError, match="kind"):
        ScriptedMotion("fly")


# ---- scoring ----------------------------------------------------------------------------------------
def test_approach_scores() -> None:
    poses = np.array([[0.0, 0.0, 0.0, 0.0], [1.0, 1.0, 0.0, math.pi / 2], [2.0, 2.2, 0.0, 0.0]])
    a = score.approach(poses, (3.0, 0.0))
    assert a["start_distance_m"] == 3.0 and a["final_distance_m"] == pytest.approx(0.8)
    assert a["time_to_1m_s"] == 2.0 and a["min_distance_m"] == pytest.approx(0.8)
    np.testing.assert_allclose(a["heading_error_deg"], [0.0, 90.0, 0.0], atol=1e-9)


def test_odas_accuracy_and_track_association() -> None:
    t = np.arange(100) * 0.008
    truth = np.tile(np.radians([[30.0, -90.0]]), (100, 1))
    ids = np.tile([[4, 9, 0, 0]], (100, 1))
    act = np.tile([[0.9, 0.8, 0.0, 0.0]], (100, 1))
    act[50:, 1] = 0.1  # the second track goes quiet half way
    az = np.tile(np.radians([[33.0, -60.0, 0.0, 0.0]]), (100, 1))
    sst = {"t": t, "id": ids, "activity": act, "azimuth": az}
    acc = score.odas_accuracy(sst, truth, caller=0, caller_from_s=0.0)
    assert acc["caller_tracked"] == 1.0 and acc["caller_nearest_error_deg"] == pytest.approx(3.0)
    assert acc["distractor_tracked"] == 0.0  # 30 deg off the distractor: not within 20
    assert acc["most_active_on_caller"] == 1.0
    tracks = score.associate(sst, truth, ["caller", "radio"])
    assert tracks["4"]["source"] == "caller" and tracks["9"]["source"] is None
    assert tracks["9"]["live_messages"] == 50


def test_true_azimuths_use_the_array_frame() -> None:
    poses = np.array([[0.0, 2.0, 2.0, 0.0]])
    az = score.true_azimuths(poses, np.array([0.0, 5.0]), np.array([[5.0, 2.0, 1.0]]), 0.2, OdasConfig())
    np.testing.assert_allclose(np.abs(az), math.pi, atol=1e-9)  # ahead of the base = behind the reversed array


# ---- odaslive discovery and dead processes ----------------------------------------------------------
def test_find_odaslive_says_how_to_get_it(tmp_path: Path) -> None:
    with pytest.raises(OdasliveMissing, match=r"ODASLIVE=.*nope: no such file.*introlab/odas.*docs/odas.md"):
        find_odaslive({"ODASLIVE": str(tmp_path / "nope"), "PATH": ""})
    with pytest.raises(OdasliveMissing, match="no odaslive on PATH"):
        find_odaslive({"PATH": str(tmp_path)})
    fake = tmp_path / "odaslive"
    fake.write_text("#!/bin/sh\n")
    fake.chmod(0o755)
    assert find_odaslive({"PATH": str(tmp_path)}) == fake


def _fake_binary(tmp_path: Path, body: str | None = None) -> Path:
    b = tmp_path / "odaslive-fake"
    b.write_text(body or f'#!/bin/sh\nexec "{sys.executable}" "{FAKE}" "$@"\n')
    b.chmod(0o755)
    return b


def test_a_dead_odaslive_is_a_clear_error_not_a_hang(tmp_path: Path, wav: Path) -> None:
    from acousticdiffusion.odasloop.trial import TrialSettings, run_trial

    sc = _scene(tmp_path, wav)
    dead = _fake_binary(tmp_path, "#!/bin/sh\necho 'cannot open profile'\nexit 1\n")
    with pytest.raises(OdasDied, match=r"exited with status 1 before connecting to the raw input socket(.|\n)*cannot open profile"):
        run_trial(sc, TrialSettings(controller="none", pace="lockstep"), tmp_path / "t1", dead)
    mute = _fake_binary(tmp_path, "#!/bin/sh\nexec sleep 30\n")
    with pytest.raises(OdasDied, match="without connecting to the raw input socket"):
        run_trial(sc, TrialSettings(controller="none", pace="lockstep", connect_timeout_s=1.0), tmp_path / "t2", mute)


def test_trial_machinery_survives_and_counts_a_crash(tmp_path: Path, wav: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Against the stand-in process: lock-step pacing, the tee, a crash at hop 100 and the restart,
    the odas-goal baseline, the capture folders."""
    from acousticdiffusion.odas.captures import read_capture
    from acousticdiffusion.odasloop.array import ArrayGeometry
    from acousticdiffusion.odasloop.trial import TrialSettings, run_trial

    monkeypatch.setenv("FAKE_ODAS_DIE_AT", "100")
    monkeypatch.setenv("FAKE_ODAS_MARK", str(tmp_path / "died-once"))
    sc = _scene(tmp_path, wav)
    settings = TrialSettings(controller="odas-goal", pace="lockstep", geometry=ArrayGeometry(side_m=0.1),
                             odas_energy_mu=(0.25, 0.1), odas_probation=(30, 0.7))
    res = run_trial(sc, settings, tmp_path / "trial", _fake_binary(tmp_path))
    # a screen's profile is in its record, and it is what the stand-in was given
    assert res["odas_profile"] == {"array_side_m": 0.1, "energy_mu": [0.25, 0.1], "probation": [30, 0.7]}
    cfg = (tmp_path / "trial" / "odas.cfg").read_text()
    assert "mu = 0.25;" in cfg and "N_prob = 30; theta_prob = 0.7;" in cfg
    assert res["odas_restarts"] == 1 and len(res["odas_generations"]) == 2
    assert res["odas_exit_codes"][0] == 3 and res["odas_exit_codes"][-1] == 0
    assert res["pacing"]["blocks"] == 30 and res["pacing"]["late_hops"] == 0
    g0, g1 = res["odas_generations"]
    assert g0["sst_messages"] == 99 and g1["hop_offset"] > 0 and g1["sst_messages"] > 0
    assert res["plans"] > 0 and res["render_cpu_s_per_audio_s"] > 0
    assert (tmp_path / "trial" / "trial.json").is_file()
    cap = read_capture(tmp_path / "trial" / "odas-run1")
    assert cap.sst is not None and len(cap.sst) == g1["sst_messages"]
    truth = json.loads((tmp_path / "trial" / "odas-run1" / "truth.json").read_text())
    assert truth["odometry"][0][0] == pytest.approx(0.0, abs=0.1) and truth["sources"][0]["role"] == "caller"


def test_trial_with_the_runtime_process_on_free_ports(tmp_path: Path, wav: Path) -> None:
    """The runtime as a separate process behind the tee (stand-in ODAS): it gets ODAS and odometry on
    the ports of its trial config and its paths reach the robot."""
    from acousticdiffusion.odasloop.trial import TrialSettings, run_trial

    sc = _scene(tmp_path, wav)
    res = run_trial(sc, TrialSettings(controller="runtime", pace="realtime"), tmp_path / "rt", _fake_binary(tmp_path))
    cfg = (tmp_path / "rt" / "robot.toml").read_text()
    assert "sst_port = 0" in cfg and "postfiltered_port = -1" in cfg  # the runtime binds free ports itself
    assert res["runtime_exit"] == 0 and res["forward_failures"] == 0
    assert res["plans"] + res["holds"] > 0
    assert res["pacing"]["pace"] == "realtime" and res["pacing"]["blocks"] == 30
    # no --policy: the trial config leaves the runtime its default, and the record names it
    from acousticdiffusion.resources import shipped_config
    from acousticdiffusion.tomlconfig import read_toml

    assert "policy =" not in cfg and res["policy"] == read_toml(shipped_config("robot"))["runtime"]["policy"]
    # nor a recognizer: the record names the checkpoint the runtime loaded (its run log's meta.json)
    from acousticdiffusion.runtime.build import recognizer_dir
    from acousticdiffusion.runtime.config import RuntimeConfig

    assert "recognizer =" not in cfg and res["recognizer"] == str(recognizer_dir(RuntimeConfig()))


def test_trial_config_takes_the_chosen_policy_and_recognizer(tmp_path: Path) -> None:
    from acousticdiffusion.odasloop.trial import runtime_config_text
    from acousticdiffusion.runtime.config import RuntimeConfig

    path = tmp_path / "robot.toml"
    path.write_text(runtime_config_text(0, 0, 0, 0, 9101, "my/policy dir", 3, "recognizer/embedded-odas2"))
    cfg = RuntimeConfig.from_toml(path)
    assert (cfg.runtime.policy, cfg.runtime.recognizer, cfg.runtime.seed) == ("my/policy dir", "recognizer/embedded-odas2", 3)
    path.write_text(runtime_config_text(0, 0, 0, 0, 9101, None, 3))
    assert RuntimeConfig.from_toml(path).runtime.recognizer == RuntimeConfig().runtime.recognizer


def test_listening_ports_are_read_from_the_runtime_log() -> None:
    from acousticdiffusion.odasloop.trial import listening_ports

    assert listening_ports("2026 INFO starting\n") is None
    line = "2026-01-01 INFO acousticdiffusion.runtime.run_cli: listening: {'ssl': 4001, 'sst': 4002, 'odometry': 4005, 'publish': None}\n"
    assert listening_ports("x\n" + line) == {"ssl": 4001, "sst": 4002, "odometry": 4005, "publish": None}


def test_odas_loop_cli_without_odaslive_is_a_clear_error(monkeypatch: pytest.MonkeyPatch, tmp_path: Path, caplog) -> None:
    from acousticdiffusion import cli

    monkeypatch.setenv("ODASLIVE", str(tmp_path / "absent"))
    assert cli.main(["odas-loop", "--scene", "caller_only", "--out", str(tmp_path)]) == 2
    assert "introlab/odas" in caplog.text


def test_odas_loop_cli_refuses_an_unknown_model_before_any_trial(tmp_path: Path, caplog) -> None:
    from acousticdiffusion import cli

    assert cli.main(["odas-loop", "--scene", "caller_only", "--recognizer", "recognizer/nope", "--out", str(tmp_path)]) == 2
    assert "`odas-loop --recognizer` = 'recognizer/nope'" in caplog.text and not any(tmp_path.iterdir())


# ---- table ------------------------------------------------------------------------------------------
def _fake_result(scene: str, ctl: str, final: float) -> dict:
    return {"scene": scene, "seed": 0, "controller": ctl, "odas_restarts": 0, "render_cpu_s_per_audio_s": 0.1,
            "pacing": {"late_hops": 2, "hops": 100},
            "approach": {"final_distance_m": final, "min_distance_m": final, "time_to_1m_s": None,
                         "mean_heading_error_deg": 10.0, "windowed_error_deg": 5.0},
            "odas": {"caller_tracked": 0.5, "most_active_on_caller": 0.25}}


def test_table_vi_rows_and_winner() -> None:
    from acousticdiffusion.odasloop.table import comparison, markdown, totals

    rs = [_fake_result("caller_music", "runtime", 5.0), _fake_result("caller_music", "odas-goal", 3.0)]
    md = markdown(rs)
    assert "| caller_music | 0 | runtime | 5.00 | 5.00 | never |" in md
    c = comparison(rs)
    assert c[0]["winner"] == "odas-goal" and c[0]["delta_final_m"] == 2.0
    assert totals(rs)["runtime"]["late_hops"] == 2
    tie = [_fake_result("x", "runtime", 0.5), _fake_result("x", "odas-goal", 0.52)]
    tie[0]["approach"]["time_to_1m_s"], tie[1]["approach"]["time_to_1m_s"] = 30.0, 20.0
    assert comparison(tie)[0]["winner"] == "odas-goal"  # as close at the end: the first within 1 m wins
    tie[1]["approach"]["time_to_1m_s"] = None
    assert comparison(tie)[0]["winner"] == "runtime"


# ---- corpus -----------------------------------------------------------------------------------------
def test_corpus_spec_refuses_a_bad_size_naming_the_field() -> None:
    from acousticdiffusion.odasloop.corpus import CorpusSpec

    with pytest.raises(ValueError, match=r"CorpusSpec.scenes = 0"):
        CorpusSpec(scenes=0)
    with pytest.raises(ValueError, match=r"CorpusSpec.duration_s = 150.0"):
        CorpusSpec(duration_s=150.0)


def test_corpus_scenes_are_seeded_cover_every_class_and_split_by_scene() -> None:
    from acousticdiffusion.odasloop.corpus import CorpusSpec, sample_scene, split_of
    from acousticdiffusion.scenes.library import CLASSES

    spec = CorpusSpec(scenes=20)
    a = [sample_scene(i, spec) for i in range(20)]
    assert [s for s, _ in a] == [sample_scene(i, spec)[0] for i in range(20)]
    assert set().union(*[{x.cls for x in s.sources} for s, _ in a[:10]]) == set(CLASSES)
    assert {m.kind for _, m in a} == {"still", "turn", "drive"}
    assert {len(s.sources) for s, _ in a} == {1, 2, 3}
    assert all(0.2 <= s.room.rt60_s <= 0.8 for s, _ in a)
    assert sum(split_of(i) == "val" for i in range(50)) == 10
    primary_val = {CLASSES[i % 10] for i in range(50) if split_of(i) == "val"}
    assert primary_val == set(CLASSES)  # every class is the defining class of some val scene
    assert all(s.library_split == ("val" if split_of(i) == "val" else "train") for i, (s, _) in enumerate(a))


def test_the_ci_slice_is_real_odas_output_with_labels() -> None:
    from acousticdiffusion.odasloop.corpus import read_scene

    man = json.loads((SLICE / "manifest.json").read_text())
    assert man["scenes"]
    for e in man["scenes"]:
        sc = read_scene(SLICE / "scenes" / e["id"])
        assert sc.ssl.startswith(b"{") and sc.sst.count(b'"timeStamp"') >= sc.separated.shape[0] // 128
        assert sc.truth["tracks"] and any(v["source"] for v in sc.truth["tracks"].values())
        assert {s["cls"] for s in sc.truth["sources"]} == set(e["classes"])


def test_a_recorded_real_odas_run_replays_through_the_runtime(tmp_path: Path) -> None:
    """One corpus scene of the slice (real odaslive output) through the runtime core offline."""
    from acousticdiffusion.odasloop.corpus import to_capture
    from acousticdiffusion.runtime.replay_cli import replay_capture

    man = json.loads((SLICE / "manifest.json").read_text())
    caller_scene = next(e for e in man["scenes"] if any(c.startswith("caller") for c in e["classes"]))
    cap = to_capture(SLICE / "scenes" / caller_scene["id"], tmp_path / "cap")
    summary = replay_capture(cap, tmp_path / "out", None, None, 3.0)
    assert summary["plans"] > 0 and summary["scored_ticks"] > 0
    assert summary["odometry"] == "truth.json"
    assert 0.0 <= summary["within_30deg"] <= 1.0
