"""The occupancy grid type: validation naming the field, frames, the BEV channel, clearances."""

from __future__ import annotations

import math

import numpy as np
import pytest
from acousticdiffusion.errors import OccupancyError
from acousticdiffusion.occupancy.grid import OccupancyGrid, clearance, robot_centric, to_robot
from hypothesis import given, settings
from hypothesis import strategies as st


def grid(data: np.ndarray | None = None, **kw: object) -> OccupancyGrid:
    args = {"stamp": 1.0, "frame": "odom", "resolution": 0.1, "origin": (0.0, 0.0, 0.0),
            "data": np.zeros((4, 5), np.int8) if data is None else data, **kw}
    return OccupancyGrid(**args)  # type: ignore[arg-type]


@pytest.mark.parametrize("kw, match", [
    ({"frame": "map"}, "frame"),
    ({"resolution": 0.0}, "resolution"),
    ({"resolution": float("nan")}, "resolution"),
    ({"resolution": "0.1"}, "resolution"),
    ({"stamp": float("inf")}, "stamp"),
    ({"origin": (0.0, 0.0)}, "origin"),
    ({"origin": (0.0, float("nan"), 0.0)}, r"origin\[1\]"),
    ({"data": np.zeros((4, 5), np.int16)}, "data"),
    ({"data": np.zeros(20, np.int8)}, "data"),
    ({"data": np.full((2, 2), -2, np.int8)}, "-2"),
    ({"data": np.full((2, 2), 101, np.int8)}, "101"),
    ({"data": np.zeros((1, 3000), np.int8)}, "size"),
])
def test_a_bad_grid_names_the_field(kw: dict, match: str) -> None:
    with pytest.raises(OccupancyError, match=match):
        grid(**kw)


def test_occupied_points_are_cell_centres_in_the_frame() -> None:
    d = np.zeros((4, 5), np.int8)
    d[2, 3] = 100  # row 2 (y), column 3 (x)
    d[0, 0] = 49  # below the threshold
    d[1, 1] = -1  # unknown counts as free
    g = grid(d, origin=(1.0, 2.0, math.pi / 2))
    p = g.occupied_points()
    # grid frame (0.35, 0.25) rotated by 90 deg: (-0.25, 0.35), plus the origin
    assert p.shape == (1, 2) and np.allclose(p[0], [1.0 - 0.25, 2.0 + 0.35])


@settings(max_examples=30, deadline=None)
@given(st.floats(-5, 5), st.floats(-5, 5), st.floats(-math.pi, math.pi), st.floats(-math.pi, math.pi))
def test_a_base_link_grid_anchored_in_odom_keeps_its_cells_on_the_robot(x: float, y: float, yaw: float, oyaw: float) -> None:
    d = np.zeros((6, 6), np.int8)
    d[1, 4] = d[5, 0] = 100
    base = grid(d, frame="base_link", origin=(-0.3, 0.2, oyaw))
    odom = base.in_odom((x, y, yaw))
    assert odom.frame == "odom"
    assert np.allclose(to_robot((x, y, yaw), odom.occupied_points()), base.occupied_points(), atol=1e-9)


def test_the_bev_channel_marks_the_cell_an_obstacle_lies_in_for_a_turned_robot() -> None:
    d = np.zeros((10, 10), np.int8)
    d[5, 5] = 100  # centre (0.55, 0.55) with a 0.1 m grid at the origin
    g = grid(d)
    pose = (0.55 - 2.0 * math.cos(0.7), 0.55 - 2.0 * math.sin(0.7), 0.7)  # the cell is 2 m straight ahead
    ch = robot_centric(g, pose, 64, 0.25)
    assert ch.sum() == 1.0
    iy, ix = np.argwhere(ch)[0]
    assert (ix, iy) == (int(math.floor(2.0 / 0.25 + 32)), 32)
    assert robot_centric(None, pose, 64, 0.25).sum() == 0.0
    with pytest.raises(OccupancyError, match="odom"):
        robot_centric(grid(d, frame="base_link"), pose, 64, 0.25)


@settings(max_examples=20, deadline=None)
@given(st.integers(0, 2 ** 31))
def test_clearance_is_the_distance_to_the_nearest_obstacle_point(seed: int) -> None:
    rng = np.random.default_rng(seed)
    obs = rng.uniform(-3, 3, (int(rng.integers(1, 30)), 2))
    q = rng.uniform(-3, 3, (7, 5, 2))
    want = np.sqrt(((q[..., None, :] - obs) ** 2).sum(-1)).min(-1)
    assert np.allclose(clearance(q, obs), want)
    near = clearance(q, obs, reach=0.5)  # only exact where the nearest point is within reach
    assert np.allclose(near[want <= 0.5], want[want <= 0.5]) and np.all(near >= want - 1e-12)
    assert np.isinf(clearance(q, np.zeros((0, 2)))).all()
