"""Obstacles in: the core holds on a stale or missing grid, the feeds take good grids and log bad
ones, the run log and the ROS 2 mapping carry grids exactly."""

from __future__ import annotations

import math
import socket
import time
import types
from pathlib import Path

import numpy as np
import pytest
from acousticdiffusion.errors import OccupancyError
from acousticdiffusion.occupancy import wire
from acousticdiffusion.occupancy.grid import OccupancyGrid
from acousticdiffusion.odas.link_config import OdasConfig
from acousticdiffusion.runtime.config import LoopConfig, ObstacleConfig, RuntimeConfig
from acousticdiffusion.runtime.core import RuntimeCore
from acousticdiffusion.runtime.obstacles import ObstacleFeed, ObstacleState, stamped_grids
from acousticdiffusion.runtime.planner import PlannerResult
from acousticdiffusion.runtime.ros2_grid import grid_from_msg
from acousticdiffusion.runtime.runlog import decode_input, encode_input
from acousticdiffusion.runtime.timebase import TimeBase
from acousticdiffusion.tomlconfig import ConfigError
from acousticdiffusion.windows.assembler import OdomHistory
from acousticdiffusion.windows.builder import WindowConfig, WindowInputs
from acousticdiffusion.odas.observations import SslObs, SstObs
from acousticdiffusion.windows.observations import OdomObs

HOP_S = 128 / 16000


def g(stamp: float, frame: str = "odom", cell: tuple[int, int] = (2, 3)) -> OccupancyGrid:
    d = np.zeros((8, 8), np.int8)
    d[cell] = 100
    return OccupancyGrid(stamp, frame, 0.25, (-1.0, -1.0, 0.0), d)


class GridPlanner:
    name = "grid"

    def __init__(self) -> None:
        self.windows: list[WindowInputs] = []

    def plan(self, window: WindowInputs, rng: np.random.Generator) -> PlannerResult:
        self.windows.append(window)
        return PlannerResult(np.ones((80, 2), np.float32), None, 0.0, {})


def feed(core: RuntimeCore, t0: float, t1: float, grid_every: float | None) -> list:
    plans, ts, last = [], int(round(t0 / HOP_S)) + 1, -math.inf
    while ts * HOP_S <= t1:
        t = ts * HOP_S
        plans += core.push(OdomObs(t, 0.0, 0.0, 0.0))
        if grid_every is not None and t - last >= grid_every:
            plans += core.push(g(t))
            last = t
        plans += core.push(SslObs(ts, np.array([0.5]), np.array([0.1]), np.array([0.6]), np.array([True])))
        plans += core.push(SstObs(ts, np.array([4]), np.array([0.5]), np.array([0.1]), np.array([0.9]), np.array([True])))
        ts += 1
    return plans


def make_core(planner: GridPlanner, required: bool) -> RuntimeCore:
    return RuntimeCore(planner, loop=LoopConfig(replan_period_s=0.5, replan_on_new_target=False), windows=WindowConfig(),
                       odas=OdasConfig(), speech_threshold=0.5, beta=0.6, max_age_s=1.0, obstacles_required=required)


def test_the_core_renders_the_grid_holds_when_it_goes_stale_and_resumes_with_a_fresh_one() -> None:
    planner = GridPlanner()
    core = make_core(planner, required=True)
    plans = feed(core, 0.0, 3.0, grid_every=0.1)
    assert plans and not any(p.hold for p in plans)
    w = planner.windows[-1]
    assert w.grid is not None and w.arrays["occupancy"].sum() == 1.0
    stale = feed(core, 3.0, 5.0, grid_every=None)  # the lidar stops
    assert stale and stale[-1].hold and "stale" in stale[-1].reason and "max_age_s = 1" in stale[-1].reason
    assert not any(p.hold for p in stale if p.t is not None and p.t <= 3.0 + 1.0)  # not before the age is reached
    again = feed(core, 5.0, 6.0, grid_every=0.1)
    assert again and not again[-1].hold


def test_without_a_source_space_is_free_and_with_one_the_robot_waits_for_the_first_grid() -> None:
    free = GridPlanner()
    plans = feed(make_core(free, required=False), 0.0, 1.5, grid_every=None)
    assert plans and not any(p.hold for p in plans) and free.windows[-1].arrays["occupancy"].sum() == 0.0
    waiting = feed(make_core(GridPlanner(), required=True), 0.0, 1.5, grid_every=None)
    assert waiting and all(p.hold and p.reason == "waiting for an occupancy grid" for p in waiting)


def test_state_anchors_base_link_grids_at_their_stamp_and_ignores_older_ones() -> None:
    st = ObstacleState(1.0, required=False)
    odom = OdomHistory([OdomObs(0.0, 0.0, 0.0, 0.0), OdomObs(1.0, 2.0, 0.0, math.pi / 2)])
    out = st.push(g(1.0, "base_link"), odom)
    assert out is not None and out.frame == "odom" and out.origin == pytest.approx((3.0, -1.0, math.pi / 2))
    assert st.push(g(0.5), odom) is out and st.dropped == 1  # late and older: kept the newer one
    assert st.hold_reason(1.9) is None and "stale" in (st.hold_reason(2.1) or "")
    assert ObstacleState(1.0, True).push(g(0.0, "base_link"), OdomHistory()) is None  # nothing to place it with


def test_run_log_carries_a_grid_bit_for_bit() -> None:
    a = g(12.345678901234)
    b = decode_input(encode_input(a))
    assert isinstance(b, OccupancyGrid) and b.stamp == a.stamp and b.origin == a.origin and np.array_equal(b.data, a.data)


def _wait(feed: ObstacleFeed, n: int) -> list:
    got: list = []
    t_end = time.monotonic() + 5.0
    while len(got) < n and time.monotonic() < t_end:
        got += feed.drain()
        time.sleep(0.01)
    return got


@pytest.mark.parametrize("transport", ["udp", "tcp"])
def test_feed_takes_good_grids_and_logs_bad_ones(transport: str) -> None:
    feed = ObstacleFeed(ObstacleConfig(transport=transport, port=0))
    try:
        msgs = [wire.encode_binary(g(1.0)), b"garbage that is no grid\n", (wire.encode_json(g(2.0)) + "\n").encode()]
        if transport == "udp":
            with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
                for m in msgs:
                    s.sendto(m, ("127.0.0.1", feed.port))
        else:
            with socket.create_connection(("127.0.0.1", feed.port)) as s:
                data = b"".join(msgs)
                for i in range(0, len(data), 97):  # arbitrary chunks
                    s.sendall(data[i:i + 97])
                    time.sleep(0.001)
                got = _wait(feed, 2)
        got = got if transport == "tcp" else _wait(feed, 2)
        assert [a.grid.stamp for a in got] == pytest.approx([1.0, 2.0])
        t_end = time.monotonic() + 2.0
        while feed.errors < 1 and time.monotonic() < t_end:
            time.sleep(0.01)
        assert feed.errors == 1
        tb = TimeBase(128, 16000)
        assert stamped_grids(feed, tb) == []  # nothing before ODAS anchors time
    finally:
        feed.close()


def test_grids_are_stamped_with_their_arrival_on_the_odas_time_base() -> None:
    class Feed:
        def drain(self) -> list:
            from acousticdiffusion.runtime.obstacles import GridArrival
            return [GridArrival(time.monotonic(), g(99.0), "test")]

    tb = TimeBase(128, 16000)
    tb.message("sst", 1250, time.monotonic())  # ODAS at 10 s
    out = stamped_grids(Feed(), tb)
    assert len(out) == 1 and 10.0 <= out[0].stamp < 10.5


def test_ros_occupancy_grid_maps_field_by_field() -> None:
    NS = types.SimpleNamespace
    q = NS(x=0.0, y=0.0, z=math.sin(0.3), w=math.cos(0.3))
    msg = NS(header=NS(frame_id="base_link"), info=NS(resolution=0.05, width=3, height=2,
                                                      origin=NS(position=NS(x=-1.0, y=2.0, z=0.0), orientation=q)),
             data=[0, 100, -1, 0, 0, 50])
    grid = grid_from_msg(msg, stamp=3.0)
    assert grid.frame == "base_link" and grid.resolution == 0.05 and grid.origin == pytest.approx((-1.0, 2.0, 0.6))
    assert grid.data.tolist() == [[0, 100, -1], [0, 0, 50]] and grid.stamp == 3.0
    with pytest.raises(OccupancyError, match="frame_id"):
        grid_from_msg(NS(**{**vars(msg), "header": NS(frame_id="map")}))
    with pytest.raises(OccupancyError, match="cells"):
        grid_from_msg(NS(**{**vars(msg), "data": [0, 1]}))
    with pytest.raises(OccupancyError, match="not a nav_msgs"):
        grid_from_msg(NS(header=NS(frame_id="odom")))


@pytest.mark.parametrize("text, match", [
    ('[obstacles]\ntransport = "serial"\n', "transport"),
    ("[obstacles]\nmax_age_s = 0\n", "max_age_s"),
    ("[obstacles]\nport = -1\n", "port"),
    ("[candidates]\nk = 0\n", "k"),
    ("[candidates]\ninpaint_prefix = 80\n", "inpaint_prefix"),
    ("[candidates]\nconsistency_weight = -1\n", "consistency_weight"),
])
def test_bad_obstacle_and_candidate_settings_name_the_key(tmp_path: Path, text: str, match: str) -> None:
    p = tmp_path / "robot.toml"
    p.write_text(text)
    with pytest.raises(ConfigError, match=match):
        RuntimeConfig.from_toml(p)
