"""Runtime parts without sockets: time base, run-log encoding, the core's hold logic, config errors,
odometry parsing, the ROS 2 adapter's conversions, the path follower and the closed-loop world."""

from __future__ import annotations

import dataclasses
import math
import sys
import types
from pathlib import Path

import numpy as np
import pytest
from acousticdiffusion.odas.emulate import EmulatorSettings, Hop
from acousticdiffusion.odas.link_config import OdasConfig
from acousticdiffusion.resources import shipped_config
from acousticdiffusion.runtime import ros2
from acousticdiffusion.runtime.config import LoopConfig, RuntimeConfig
from acousticdiffusion.runtime.core import Health, RuntimeCore, TrackReset
from acousticdiffusion.runtime.latency import LatencyStats
from acousticdiffusion.runtime.odometry import parse_line
from acousticdiffusion.runtime.planner import PlannerResult, attraction_posterior
from acousticdiffusion.runtime.runlog import (
    RunLog,
    decode_input,
    encode_input,
    read_inputs,
)
from acousticdiffusion.runtime.timebase import TimeBase
from acousticdiffusion.closedloop.follower import PathFollower, to_odom
from acousticdiffusion.tomlconfig import ConfigError
from acousticdiffusion.windows.builder import TrackView, WindowConfig, WindowInputs
from acousticdiffusion.odas.observations import SslObs, SstObs
from acousticdiffusion.windows.observations import OdomObs, RecognitionObs
from hypothesis import given, settings
from hypothesis import strategies as st
from runtime_helpers import assert_same_obs


def make_core(planner, **loop) -> RuntimeCore:  # type: ignore[no-untyped-def]
    """A core with the test's loop settings; early replanning only where a test asks for it."""
    return RuntimeCore(planner, loop=LoopConfig(**{"replan_on_new_target": False, **loop}), windows=WindowConfig(),
                       odas=OdasConfig(), speech_threshold=0.5, beta=0.6)


HOP_S = 128 / 16000


# ---- time base ---------------------------------------------------------------------------------
def test_timebase_keeps_stamps_then_continues_after_an_odas_restart() -> None:
    tb = TimeBase()
    assert [tb.message("sst", ts, 100.0 + ts * HOP_S) for ts in (1, 2, 3)] == [1, 2, 3]
    assert tb.now(100.0 + 3 * HOP_S + 0.5) == pytest.approx(3 * HOP_S + 0.5)
    # ODAS restarts 2 s later: its stamps begin at 1 again; the stream continues from "now", not from 1
    wall = 100.0 + 3 * HOP_S + 2.0
    ts = tb.message("sst", 1, wall)
    assert tb.restarts == 1 and ts * HOP_S == pytest.approx(3 * HOP_S + 2.0, abs=HOP_S)
    assert tb.message("sst", 2, wall + HOP_S) == ts + 1


@given(st.lists(st.floats(0.0, 0.05), min_size=2, max_size=40))
@settings(max_examples=60, deadline=None)
def test_timebase_now_never_goes_back(gaps: list[float]) -> None:
    tb = TimeBase()
    wall, ts, last = 0.0, 1, -math.inf
    for i, g in enumerate(gaps):
        wall += g
        if i % 3 == 0:
            tb.message("ssl", ts, wall + 0.01 * (i % 2))  # jittered arrival
            ts += 2
        now = tb.now(wall)
        assert now >= last
        last = now


def test_timebase_before_odas_is_an_error() -> None:
    with pytest.raises(RuntimeError, match="no ODAS message yet"):
        TimeBase().now(1.0)


# ---- run log ------------------------------------------------------------------------------------
def _inputs() -> list:
    rng = np.random.default_rng(0)
    return [
        SslObs(5, rng.normal(size=4), rng.normal(size=4), rng.random(4), np.array([True, False, True, True])),
        SstObs(6, np.array([3, 0, 9, 0]), np.array([0.1, np.nan, -2.0, np.nan]), rng.normal(size=4), rng.random(4),
               np.array([True, False, False, False])),
        OdomObs(0.123456789, 1.0 / 3.0, -2e-17, math.pi),
        RecognitionObs(1.5, 9, -0.25, 0.75, rng.normal(size=128).astype(np.float32)),
        Health(False, "no odometry for 0.31 s"),
        TrackReset(),
    ]


def test_run_log_inputs_round_trip_exactly(tmp_path: Path) -> None:
    log = RunLog(tmp_path, {"format": "test"}, record_audio=False)
    for obs in _inputs():
        log.input(obs)
    log.close()
    back = list(read_inputs(tmp_path))
    for a, b in zip(_inputs(), back):
        assert_same_obs(a, b)


def test_run_log_never_appends_to_an_earlier_run(tmp_path: Path) -> None:
    log = RunLog(tmp_path / "run", {"format": "test"}, record_audio=False)
    log.input(_inputs()[0])
    log.close()
    before = (tmp_path / "run" / "inputs.jsonl").read_bytes()
    with pytest.raises(FileExistsError, match="already holds a run"):
        RunLog(tmp_path / "run", {"format": "other"}, record_audio=False)
    assert (tmp_path / "run" / "inputs.jsonl").read_bytes() == before  # the old run is untouched
    assert '"test"' in (tmp_path / "run" / "meta.json").read_text()


def test_demo_keeps_the_previous_run_log_one_generation_back(tmp_path: Path) -> None:
    from acousticdiffusion.demo import fresh_run_dir

    assert fresh_run_dir(tmp_path) == tmp_path / "run" and not (tmp_path / "run").exists()
    for gen in ("first", "second"):
        run = fresh_run_dir(tmp_path)
        run.mkdir()
        (run / "inputs.jsonl").write_text(gen)
    fresh_run_dir(tmp_path)
    assert not (tmp_path / "run").exists() and (tmp_path / "run.previous" / "inputs.jsonl").read_text() == "second"


def test_run_log_skips_a_torn_last_line_and_rejects_unknown_types(tmp_path: Path) -> None:
    log = RunLog(tmp_path, {}, record_audio=False)
    log.input(_inputs()[2])
    log.close()
    with (tmp_path / "inputs.jsonl").open("a") as fh:
        fh.write('{"type": "odom", "t": 1')  # the run died mid-write
    assert len(list(read_inputs(tmp_path))) == 1
    with pytest.raises(ValueError, match="unknown input type 'gps'"):
        decode_input({"type": "gps"})
    with pytest.raises(TypeError, match="not a runtime input"):
        encode_input(3.0)  # type: ignore[arg-type]


# ---- core: holds --------------------------------------------------------------------------------
class CountingPlanner:
    name = "counting"

    def __init__(self) -> None:
        self.calls: list[int] = []

    def plan(self, window: WindowInputs, rng: np.random.Generator) -> PlannerResult:
        self.calls.append(window.k)
        return PlannerResult(np.full((80, 2), float(rng.random()), np.float32), None, 0.0, {})


def _feed(core: RuntimeCore, t_end: float, start_ts: int = 1) -> list:
    plans = []
    ts = start_ts
    while ts * HOP_S <= t_end:
        t = ts * HOP_S
        plans += core.push(OdomObs(t, 0.0, 0.0, 0.0))
        plans += core.push(SslObs(ts, np.array([0.5]), np.array([0.1]), np.array([0.6]), np.array([True])))
        plans += core.push(SstObs(ts, np.array([4, 0]), np.array([0.5, np.nan]), np.array([0.1, np.nan]),
                                  np.array([0.9, 0.0]), np.array([True, False])))
        ts += 1
    return plans


def test_core_replans_every_period_holds_with_a_reason_and_resumes() -> None:
    planner = CountingPlanner()
    core = make_core(planner, replan_period_s=0.5, seed=3)
    plans = _feed(core, 3.0)
    ts = [p.t for p in plans]
    assert len(plans) == 6 and np.allclose(np.diff(ts), 0.5)
    hold = core.push(Health(False, "no odometry for 0.40 s"))
    assert len(hold) == 1 and hold[0].hold and hold[0].path.shape == (0, 2) and "odometry" in hold[0].reason
    assert core.push(Health(False, "no odometry for 0.40 s")) == []  # the same hold is not repeated
    n = len(planner.calls)
    assert _feed(core, 4.0, start_ts=int(3.0 / HOP_S) + 1) == [] and len(planner.calls) == n  # no planning while held
    assert core.push(Health(True)) == []
    again = _feed(core, 4.2, start_ts=int(4.0 / HOP_S) + 1)
    assert again and not again[0].hold and again[0].t <= 4.0 + 0.1 + 1e-9


def test_track_reset_forgets_recognitions_of_the_old_track_ids() -> None:
    core = make_core(CountingPlanner())
    core.push(RecognitionObs(0.0, 4, 5.0, 0.9, np.zeros(128, np.float32)))
    assert core.online.assembler.recs.at(4, 1.0) is not None
    core.push(TrackReset())
    assert core.online.assembler.recs.at(4, 1.0) is None  # a new track 4 after the restart is someone else


def test_track_continuity_hands_a_recognition_to_the_same_voice_after_a_pause() -> None:
    from acousticdiffusion.runtime.continuity import TrackContinuity
    from acousticdiffusion.windows.assembler import OdomHistory

    tc = TrackContinuity(math.radians(20.0), 3.0, HOP_S)
    odom = OdomHistory([OdomObs(0.0, 0.0, 0.0, 0.0), OdomObs(2.0, 0.0, 0.0, 1.0)])  # turned 1 rad meanwhile
    rec = RecognitionObs(0.5, 4, 6.0, 0.95, np.ones(128, np.float32))
    tc.on_recognition(rec)
    on = lambda ts, ids, az: tc.on_sst(SstObs(ts, np.array(ids), np.array(az), np.zeros(len(ids)),  # noqa: E731
                                              np.ones(len(ids)), np.array([i != 0 for i in ids])), odom)
    assert on(100, [4, 0], [0.30, np.nan]) == []
    assert on(150, [0, 0], [np.nan, np.nan]) == []  # track 4 ends (silence)
    # 2 s later, the robot has turned by 1 rad: the same world direction is now at 0.30 - 1.0 rad
    assert on(400, [0, 9], [np.nan, 2.5]) == []  # far from it: no inheritance
    (got,) = on(401, [7, 9], [0.30 - 1.0 + 0.05, 2.5])
    assert got.track_id == 7 and got.speech_logit == 6.0 and np.array_equal(got.latent, rec.latent)
    assert on(402, [7, 9], [0.25 - 1.0, 2.5]) == []  # inherited once
    assert on(500, [0, 0], [np.nan, np.nan]) == []  # 7 and 9 end
    assert on(500 + int(3.5 / HOP_S), [0, 12], [np.nan, 0.30 - 1.0]) == []  # 3.5 s later: too late, forgotten


def test_core_plans_are_deterministic_in_the_seed_and_sequence() -> None:
    a = _feed(make_core(CountingPlanner(), seed=1), 2.0)
    b = _feed(make_core(CountingPlanner(), seed=1), 2.0)
    c = _feed(make_core(CountingPlanner(), seed=2), 2.0)
    assert [p.path.tobytes() for p in a] == [p.path.tobytes() for p in b]
    assert [p.path.tobytes() for p in a] != [p.path.tobytes() for p in c]


def _feed_two(core: RuntimeCore, recs: dict[int, RecognitionObs], t_end: float) -> list:
    """Tracks 4 (0.5 rad) and 5 (-1.0 rad) both active; ``recs[ts]`` is pushed before hop ``ts``."""
    plans = []
    for ts in range(1, int(t_end / HOP_S) + 1):
        if ts in recs:
            core.push(recs[ts])
        t = ts * HOP_S
        plans += core.push(OdomObs(t, 0.0, 0.0, 0.0))
        plans += core.push(SslObs(ts, np.array([0.5]), np.array([0.1]), np.array([0.6]), np.array([True])))
        plans += core.push(SstObs(ts, np.array([4, 5]), np.array([0.5, -1.0]), np.array([0.1, 0.1]),
                                  np.array([0.9, 0.9]), np.array([True, True])))
    return plans


@pytest.mark.parametrize("early", [True, False])
def test_core_replans_early_when_the_preferred_track_changes(early: bool) -> None:
    lat = np.zeros(128, np.float32)
    calm, caller = RecognitionObs(0.0, 4, 5.0, 0.1, lat), RecognitionObs(0.0, 5, 5.0, 0.95, lat)
    switch = int(0.45 / HOP_S)
    core = make_core(CountingPlanner(), replan_period_s=1.0, replan_on_new_target=early, min_replan_s=0.3)
    plans = _feed_two(core, {1: calm, switch: dataclasses.replace(caller, t=switch * HOP_S)}, 2.5)
    t = np.array([p.t for p in plans])
    pref = [p.preferred_track for p in plans]
    assert pref[0] == 4 and pref[-1] == 5
    if early:
        # the caller's recognition lands at 0.45 s: a plan for it at the first tick 0.3 s after the last
        # plan instead of a full period later, then the period again (the preferred track stays 5)
        assert pref[:2] == [4, 5] and 0.3 - 1e-9 <= t[1] - t[0] < 1.0 and t[1] >= switch * HOP_S
        assert np.allclose(np.diff(t[1:]), 1.0)
    else:
        assert np.allclose(np.diff(t), 1.0)


def test_core_rejects_bad_settings_and_inputs() -> None:
    with pytest.raises(ValueError, match="replan_period_s"):
        make_core(CountingPlanner(), replan_period_s=0.0)
    with pytest.raises(ValueError, match="min_replan_s"):
        make_core(CountingPlanner(), replan_period_s=0.5, min_replan_s=0.6)
    with pytest.raises(TypeError):  # the core's settings are keywords, not nine positions
        RuntimeCore(CountingPlanner(), LoopConfig(), WindowConfig(), OdasConfig(), 0.5, 0.6)  # type: ignore[misc]
    core = make_core(CountingPlanner())
    with pytest.raises(TypeError, match="not a runtime input: str"):
        core.push("ssl")  # type: ignore[arg-type]


def test_attraction_posterior_shares_preference_among_attract_tracks() -> None:
    tracks = (TrackView(1, 0.0, 1.0, True, 0.9), TrackView(2, 1.0, 1.0, False, 0.0), TrackView(3, 2.0, 1.0, True, 0.6))
    post = attraction_posterior(tracks)
    assert post.sum() == pytest.approx(1.0) and post[1] == 0.0 and post[0] == pytest.approx(0.6)
    assert attraction_posterior((TrackView(1, 0.0, 1.0, False, 0.0),)).tolist() == [0.0]


# ---- config and inputs --------------------------------------------------------------------------
def test_robot_toml_is_the_documented_default() -> None:
    assert RuntimeConfig.from_toml(shipped_config("robot")) == RuntimeConfig()


@pytest.mark.parametrize("text, match", [
    ('[odometry]\ntransport = "serial"\n', "transport"),
    ("[runtime]\nreplan_period_s = 0.0\n", "replan_period_s"),
    ("[runtime]\nmin_replan_s = 1.0\n", "min_replan_s"),
    ("[publish]\nport = 70000\n", "port"),
    ("[odometri]\nport = 1\n", "unknown table"),
    ("[runtime]\npolicy_thread = 2\n", "policy_thread"),
    ("[runtime]\nrecognizer_first_s = 0.75\n", "`recognizer_first_s` = 0.75: must be at most `recognizer_hop_s`"),
    ("[runtime]\nrecognizer_first_s = -0.25\n", "recognizer_first_s"),
])
def test_bad_runtime_config_names_the_field(tmp_path: Path, text: str, match: str) -> None:
    p = tmp_path / "robot.toml"
    p.write_text(text)
    with pytest.raises(ConfigError, match=match):
        RuntimeConfig.from_toml(p)


def test_the_recognizer_stage_schedules_the_configured_first_decision() -> None:
    from acousticdiffusion.runtime.build import load_stage

    assert load_stage(RuntimeConfig()).scheduler.first_samples == 4000  # the default: 0.25 s
    one_hop = RuntimeConfig(runtime=dataclasses.replace(LoopConfig(), recognizer_first_s=0.0))
    assert load_stage(one_hop).scheduler.first_samples == 8000  # 0: one hop, as the later ones
    cfg = RuntimeConfig(runtime=dataclasses.replace(LoopConfig(), recognizer_first_s=0.25))
    stage = load_stage(cfg)
    assert (stage.scheduler.first_samples, stage.scheduler.hop_samples) == (4000, 8000)
    stage.reset()  # an ODAS restart keeps the schedule
    assert stage.scheduler.first_samples == 4000


def test_odometry_lines_are_checked_field_by_field() -> None:
    assert parse_line(b'{"x": 1, "y": -2.5, "yaw": 0.25, "t": 3}') == (1.0, -2.5, 0.25)
    for line, match in [(b"nope", "not JSON"), (b"[1, 2]", "JSON object"), (b'{"x": 1, "y": 2}', "`yaw`"),
                        (b'{"x": NaN, "y": 0, "yaw": 0}', "`x`"), (b'{"x": true, "y": 0, "yaw": 0}', "`x`")]:
        with pytest.raises(ValueError, match=match):
            parse_line(line)


def test_latency_stats_mean_and_p95() -> None:
    s = LatencyStats(window=1000)
    for v in range(1, 101):
        s.add("plan", float(v))
    got = s.summary()["plan"]
    assert got["count"] == 100 and got["mean_ms"] == pytest.approx(50.5) and got["p95_ms"] == pytest.approx(95.05)
    assert "| plan | 100 | 50.50 |" in s.table()


# ---- ROS 2 adapter --------------------------------------------------------------------------------
def test_ros2_without_rclpy_is_a_clear_error(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(ros2, "available", lambda: False)
    with pytest.raises(ros2.Ros2Unavailable, match="rclpy is not importable"):
        ros2.Ros2Bridge("/odom", "/path", "base_link")


@given(st.floats(-math.pi + 1e-6, math.pi - 1e-6))
def test_ros2_yaw_of_inverts_a_yaw_quaternion(yaw: float) -> None:
    assert ros2.yaw_of(0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2)) == pytest.approx(yaw, abs=1e-9)


def test_ros2_bridge_converts_odometry_and_paths_with_a_stand_in_rclpy(monkeypatch: pytest.MonkeyPatch) -> None:
    """rclpy cannot be installed here (it ships with ROS 2, not PyPI): exercise the bridge against
    minimal stand-ins of the message types and node API it uses."""
    NS = types.SimpleNamespace
    node = NS(subs=[], pubs=[])

    class Pub:
        def __init__(self) -> None:
            self.sent: list = []

        def publish(self, m) -> None:  # type: ignore[no-untyped-def]
            self.sent.append(m)

    def create_node(name):  # type: ignore[no-untyped-def]
        n = NS(name=name)
        n.create_subscription = lambda typ, topic, cb, q: node.subs.append((topic, cb))
        pub = Pub()
        n.create_publisher = lambda typ, topic, q: (node.pubs.append((topic, pub)), pub)[1]
        n.get_clock = lambda: NS(now=lambda: NS(to_msg=lambda: "stamp"))
        n.destroy_node = lambda: None
        return n

    state = {"ok": False}
    rclpy = types.ModuleType("rclpy")
    rclpy.ok = lambda: state["ok"]  # type: ignore[attr-defined]
    rclpy.init = lambda: state.update(ok=True)  # type: ignore[attr-defined]
    rclpy.shutdown = lambda: state.update(ok=False)  # type: ignore[attr-defined]
    rclpy.create_node = create_node  # type: ignore[attr-defined]
    rclpy.spin = lambda n: None  # type: ignore[attr-defined]

    class PoseStamped:
        def __init__(self) -> None:
            self.header = None
            self.pose = NS(position=NS(x=0.0, y=0.0), orientation=NS(z=0.0, w=1.0))

    class Path_:
        def __init__(self) -> None:
            self.header = NS(frame_id="", stamp=None)
            self.poses: list = []

    nav = types.ModuleType("nav_msgs.msg")
    nav.Odometry, nav.Path = object, Path_  # type: ignore[attr-defined]
    geo = types.ModuleType("geometry_msgs.msg")
    geo.PoseStamped = PoseStamped  # type: ignore[attr-defined]
    for name, mod in {"rclpy": rclpy, "nav_msgs": types.ModuleType("nav_msgs"), "nav_msgs.msg": nav,
                      "geometry_msgs": types.ModuleType("geometry_msgs"), "geometry_msgs.msg": geo}.items():
        monkeypatch.setitem(sys.modules, name, mod)
    monkeypatch.setattr(ros2, "available", lambda: True)
    bridge = ros2.Ros2Bridge("/odom", "/ad/path", "base_link")
    (topic, cb), = node.subs
    assert topic == "/odom"
    yaw = 0.7
    cb(NS(pose=NS(pose=NS(position=NS(x=1.5, y=-2.0), orientation=NS(x=0.0, y=0.0, z=math.sin(yaw / 2), w=math.cos(yaw / 2))))))
    (s,) = bridge.drain()
    assert (s.x, s.y) == (1.5, -2.0) and s.yaw == pytest.approx(yaw)
    bridge.publish({"path": [[0.0, 0.0], [1.0, 1.0], [1.0, 2.0]]})
    (_, pub), = node.pubs
    msg = pub.sent[0]
    assert msg.header.frame_id == "base_link" and len(msg.poses) == 3
    assert msg.poses[1].pose.position.x == 1.0
    assert 2 * math.atan2(msg.poses[0].pose.orientation.z, msg.poses[0].pose.orientation.w) == pytest.approx(math.pi / 4)
    bridge.close()
    assert not state["ok"]


# ---- simulated robot ------------------------------------------------------------------------------
def test_follower_drives_to_the_end_of_a_path_and_stops_on_a_hold() -> None:
    f = PathFollower()
    pose = (1.0, 2.0, 0.5)
    path = np.stack([np.linspace(0.05, 2.0, 80), np.linspace(0.0, 1.0, 80) ** 2], axis=1)
    f.set_path(path, pose)
    goal = to_odom(pose, path)[-1]
    x, y, yaw = pose
    for _ in range(4000):
        v, w = f.command((x, y, yaw))
        assert 0.0 <= v <= 0.35 + 1e-12 and abs(w) <= 0.5 + 1e-12
        x, y, yaw = x + v * math.cos(yaw) * 0.01, y + v * math.sin(yaw) * 0.01, yaw + w * 0.01
    assert math.hypot(x - goal[0], y - goal[1]) < 0.1
    f.set_path(np.zeros((0, 2)), (x, y, yaw))
    assert f.command((x, y, yaw)) == (0.0, 0.0)


def test_emulate_takes_any_iterable_of_hops_and_needs_the_stream_list() -> None:
    from acousticdiffusion.odas.emulate import emulate

    hops: list[Hop] = [(b"{}\n", None, None)]
    with pytest.raises(ValueError, match="streams="):
        emulate(hops, EmulatorSettings())


# ---- sockets: odometry feed and path publisher ------------------------------------------------------
def _wait(cond, timeout: float = 5.0) -> None:  # type: ignore[no-untyped-def]
    import time

    end = time.monotonic() + timeout
    while not cond():
        assert time.monotonic() < end, "timed out"
        time.sleep(0.01)


@pytest.mark.parametrize("transport", ["udp", "tcp"])
def test_odometry_feed_receives_lines_and_skips_bad_ones(transport: str) -> None:
    import socket

    from acousticdiffusion.runtime.config import OdometryConfig
    from acousticdiffusion.runtime.odometry import OdometryFeed

    feed = OdometryFeed(OdometryConfig(transport=transport, port=0))
    try:
        kind = socket.SOCK_DGRAM if transport == "udp" else socket.SOCK_STREAM
        s = socket.socket(socket.AF_INET, kind)
        payload = b'{"x": 1, "y": 2, "yaw": 0.5}\nnot json\n{"x": 3, "y": 4, "yaw": -0.5}\n'
        if transport == "udp":
            s.sendto(payload, ("127.0.0.1", feed.port))
        else:
            s.connect(("127.0.0.1", feed.port))
            s.sendall(payload[:20])  # a line split across segments
            s.sendall(payload[20:])
        got: list = []
        _wait(lambda: len(got.extend(feed.drain()) or got) >= 2)  # type: ignore[func-returns-value]
        assert [(g.x, g.y, g.yaw) for g in got] == [(1.0, 2.0, 0.5), (3.0, 4.0, -0.5)]
        assert feed.errors == 1
        s.close()
    finally:
        feed.close()


def test_udp_publisher_keeps_the_first_plan_after_the_receiver_comes_up() -> None:
    """A hold sent while nobody listens is refused by ICMP; the connected socket reports that on the
    next send, which must not cost the first plan the receiver could have had."""
    import json
    import socket
    import time

    from acousticdiffusion.runtime.config import PublishConfig
    from acousticdiffusion.runtime.publish import PathPublisher

    probe = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    probe.bind(("127.0.0.1", 0))
    port = probe.getsockname()[1]
    probe.close()  # a free port nobody listens on yet
    pub = PathPublisher(PublishConfig(transport="udp", host="127.0.0.1", port=port))
    try:
        pub.publish({"type": "hold", "seq": 0})  # refused: nobody listens
        time.sleep(0.1)  # the ICMP error arrives
        rx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        rx.bind(("127.0.0.1", port))
        rx.settimeout(5)
        try:
            pub.publish({"type": "stay", "seq": 1})
            assert json.loads(rx.recv(4096)) == {"type": "stay", "seq": 1}
        finally:
            rx.close()
        assert pub.sent == 2
    finally:
        pub.close()


def test_tcp_publisher_sends_every_line_to_every_client_and_drops_gone_ones() -> None:
    import json
    import socket

    from acousticdiffusion.runtime.config import PublishConfig
    from acousticdiffusion.runtime.publish import PathPublisher

    pub = PathPublisher(PublishConfig(transport="tcp", port=0))
    try:
        a, b = socket.create_connection(("127.0.0.1", pub.port)), socket.create_connection(("127.0.0.1", pub.port))
        _wait(lambda: len(pub._clients) == 2)
        pub.publish({"type": "hold", "seq": 0})
        for c in (a, b):
            c.settimeout(5)
            assert json.loads(c.recv(4096).decode().splitlines()[0]) == {"type": "hold", "seq": 0}
        b.close()
        for i in range(50):  # writes to the closed client fail sooner or later; it is dropped, a keeps receiving
            pub.publish({"type": "path", "seq": i + 1})
        _wait(lambda: len(pub._clients) == 1)
        assert pub.sent == 51
        a.close()
    finally:
        pub.close()
