"""The closed-loop world: ODAS simulated chunk by chunk as the robot moves (same model as the dataset)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from acousticdiffusion import _core
from acousticdiffusion.scenes.scene import Obstacle
from acousticdiffusion.sim.doa import OdasSim, SimSource, simulate
from acousticdiffusion.sim.params import SimParams
from acousticdiffusion.closedloop.world import ClosedLoopWorld, make_scene
from synth_helpers import library, needs_espeak


def _sources(n: int, rng: np.random.Generator) -> list[SimSource]:
    out = []
    for i in range(3):
        act = (np.arange(n) // (40 + 15 * i)) % 3 != 0
        out.append(SimSource(np.linspace(-2 + i, 1.0 + i, n), np.full(n, 0.2), act, 1.0, 1.0,
                             (rng.standard_normal(n * 128) * 0.05).astype(np.float32)))
    return out


def _cut(srcs: list[SimSource], a: int, b: int) -> list[SimSource]:
    return [SimSource(s.az[a:b], s.el[a:b], s.active[a:b], s.level, s.detectability,
                      None if s.audio is None else s.audio[a * 128 : b * 128]) for s in srcs]


def test_one_chunk_is_the_batch_simulation() -> None:
    srcs = _sources(700, np.random.default_rng(1))
    a = simulate(srcs, SimParams(), np.random.default_rng(5), first_timestamp=3)
    b = OdasSim(SimParams(), np.random.default_rng(5), first_timestamp=3).step(srcs)
    for f in ("timestamp", "ssl", "sst_id", "sst_xyz", "sst_activity", "separated"):
        assert np.array_equal(getattr(a, f), getattr(b, f)), f
    assert a.track_source == b.track_source


@pytest.mark.parametrize("chunk", [1, 7, 64])
def test_chunks_carry_tracks_across_boundaries(chunk: int) -> None:
    n = 900
    srcs = _sources(n, np.random.default_rng(2))
    sim = OdasSim(SimParams(), np.random.default_rng(9))
    parts = [sim.step(_cut(srcs, a, min(n, a + chunk))) for a in range(0, n, chunk)]
    ts = np.concatenate([p.timestamp for p in parts])
    ids = np.concatenate([p.sst_id for p in parts])
    assert np.array_equal(ts, np.arange(1, n + 1))
    # a live track keeps its slot from hop to hop, chunk boundaries included
    for h in range(1, n):
        for k in range(ids.shape[1]):
            tid = ids[h, k]
            if tid and tid in ids[h - 1]:
                assert ids[h - 1, k] == tid
    assert 0.4 < (ids > 0).mean() < 0.95  # the chunked run tracks about as much as one batch
    one = simulate(srcs, SimParams(), np.random.default_rng(9))
    assert abs((ids > 0).mean() - (one.sst_id > 0).mean()) < 0.15
    # every source got tracks; the separated audio of a track is its source's signal
    sep = np.concatenate([p.separated for p in parts])
    assert sep.shape == (n, 4, 128)
    assert set(parts[-1].track_source.values()) >= {0, 1, 2}


@needs_espeak
def test_world_bearings_follow_the_robot_and_obstacles_stop_it(tmp_path_factory) -> None:  # type: ignore[no-untyped-def]
    cfg, lib = library(tmp_path_factory, "val")
    scene = make_scene(cfg, lib, 4, "female", False)
    world = ClosedLoopWorld(scene, lib, cfg, with_audio=True)
    chunks = [world.advance(5, lambda p: (0.0, 0.5)) for _ in range(250)]  # turn in place, 10 s
    assert world.hop == 1250 and world.t == pytest.approx(1250 * world.hop_s)
    assert world.pose[:2] == pytest.approx(scene.start[:2])
    caller = scene.by_role("caller")[0]
    # SST tracks of the caller, parsed like real ODAS bytes, point at it from the pose of their hop
    sst = _core.parse_odas(b"".join(b for c in chunks for b in c.sst), "sst", config=cfg.odas.core_dict())["messages"]
    poses = np.concatenate([c.poses for c in chunks])
    src = chunks[-1].stream.track_source
    caller_idx = scene.sources.index(caller)
    errs = []
    for i in range(200, 1250):
        for k in range(4):
            tid = int(sst["id"][i, k])
            if tid and src.get(tid) == caller_idx and tid not in chunks[-1].stream.duplicates:
                x, y, yaw = poses[i]
                truth = math.atan2(caller.y - y, caller.x - x) - yaw
                errs.append(abs(math.remainder(float(sst["azimuth"][i, k]) - truth, 2 * math.pi)))
    assert errs and np.degrees(np.median(errs)) < 25.0  # tracks lag a turning robot, but follow it
    recs = [r for c in chunks for r in c.recognitions]
    assert recs and all(r.track_id in src for r in recs)
    assert len(chunks[0].audio) == 5 and len(chunks[0].audio[0]) == 4 * 128 * 2
    # a wall straight ahead: the robot is refused entry and the refusal is counted
    x, y, yaw = world.pose
    wall = Obstacle(x + 0.8 * math.cos(yaw), y + 0.8 * math.sin(yaw), 0.3)
    world.scene = dataclasses.replace(world.scene, obstacles=(wall,))
    for _ in range(200):
        world.advance(5, lambda p: (0.35, 0.0))
    assert world.blocked_hops > 0
    assert math.hypot(world.pose[0] - wall.x, world.pose[1] - wall.y) >= wall.radius + 0.2 - 1e-9


def test_the_follower_turns_in_place_on_a_rotate_and_then_stands_still() -> None:
    import math

    from acousticdiffusion.closedloop.follower import PathFollower

    f = PathFollower()
    f.set_rotate(math.radians(60), (1.0, 2.0, 0.5))
    v, w = f.command((1.0, 2.0, 0.5))
    assert v == 0.0 and w > 0  # toward +60 deg, in place
    assert f.command((1.0, 2.0, 0.5 + math.radians(60))) == (0.0, 0.0)  # there: stands still
    f.set_path(np.array([[1.0, 0.0], [2.0, 0.0]]), (0.0, 0.0, 0.0))
    assert f.command((0.0, 0.0, 0.0))[0] > 0  # a new path replaces the turn


@needs_espeak
def test_a_scene_without_sources_still_streams_every_hop(tmp_path_factory) -> None:  # type: ignore[no-untyped-def]
    cfg, lib = library(tmp_path_factory, "val")
    scene = dataclasses.replace(make_scene(cfg, lib, 4, None, False), sources=())
    world = ClosedLoopWorld(scene, lib, cfg, with_audio=True)
    chunks = [world.advance(25, lambda p: (0.0, 0.3)) for _ in range(4)]
    assert world.hop == 100
    assert np.array_equal(np.concatenate([c.timestamps for c in chunks]), np.arange(1, 101))
    assert all(len(c.sst) == 25 and len(c.audio or []) == 25 for c in chunks)
    assert not any(any(b) for c in chunks for b in (c.audio or []))  # silence, no tracks
    assert not any(c.recognitions for c in chunks)


def test_the_simulator_refuses_a_chunk_length_that_disagrees_with_its_sources() -> None:
    srcs = _sources(50, np.random.default_rng(3))
    with pytest.raises(ValueError, match=r"shape \(40,\)"):
        OdasSim(SimParams(), np.random.default_rng(1)).step(srcs, 40)
    assert OdasSim(SimParams(), np.random.default_rng(1)).step([], 40).timestamp.shape == (40,)
