"""The simulated 2-D lidar: ranges to circles, its sensor radius, and the grid it publishes."""

from __future__ import annotations

import math

import numpy as np
import pytest
from acousticdiffusion.occupancy.lidar import LidarConfig, scan, scan_grid
from acousticdiffusion.tomlconfig import ConfigError


def test_a_beam_stops_at_the_first_circle_surface_and_sees_nothing_beyond_the_radius() -> None:
    cfg = LidarConfig(max_range_m=4.0, beams=360)
    pose = (1.0, 1.0, math.pi / 2)  # facing +y
    ang, rng = scan(cfg, pose, [[1.0, 3.0, 0.5], [1.0, 5.0, 0.5], [-5.0, 1.0, 0.5]])
    assert ang.shape == rng.shape == (360,)
    assert rng[0] == pytest.approx(1.5)  # beam 0 points where the robot faces: the near circle hides the far one
    assert np.isinf(rng[90])  # the circle to the left is 6 m away: beyond the sensor radius
    assert np.isfinite(rng).sum() < 40
    _, inside = scan(cfg, (0.0, 0.0, 0.0), [[0.0, 0.0, 1.0]])
    assert np.isinf(inside).all()  # a robot inside an obstacle sees nothing of it


def test_the_grid_marks_hits_occupied_the_beam_free_and_what_is_hidden_unknown() -> None:
    cfg = LidarConfig(max_range_m=3.0, resolution_m=0.1)
    g = scan_grid(cfg, (0.0, 0.0, 0.0), [[2.0, 0.0, 0.5]], stamp=4.5)
    assert g.frame == "odom" and g.stamp == 4.5

    def cell(x: float, y: float) -> int:
        return int(g.data[int((y - g.origin[1]) / g.resolution), int((x - g.origin[0]) / g.resolution)])

    assert cell(1.52, 0.0) == 100  # the surface facing the robot
    assert cell(0.8, 0.0) == 0  # along the beam before the hit
    assert cell(2.5, 0.0) == -1  # behind the obstacle: hidden
    assert cell(0.0, 2.0) == 0 and cell(2.9, 2.9) == -1  # free up to the radius, unknown beyond it
    occ = g.occupied_points()
    assert np.all(np.hypot(occ[:, 0] - 2.0, occ[:, 1]) < 0.5 + 0.1)


@pytest.mark.parametrize("kw, match", [({"max_range_m": 0.0}, "max_range_m"), ({"beams": 4}, "beams"),
                                       ({"resolution_m": float("nan")}, "resolution_m")])
def test_bad_lidar_settings_name_the_key(kw: dict, match: str) -> None:
    with pytest.raises(ConfigError, match=match):
        LidarConfig(**kw)
