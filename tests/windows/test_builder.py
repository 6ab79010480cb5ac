"""The window builder's config derives its defaults from the field's instead of copying them."""

from __future__ import annotations

import dataclasses

from acousticdiffusion.field import FieldConfig
from acousticdiffusion.windows import layout as L
from acousticdiffusion.windows.builder import WindowConfig


def test_window_defaults_are_the_field_defaults() -> None:
    field = FieldConfig()
    for f in dataclasses.fields(WindowConfig):
        assert getattr(WindowConfig(), f.name) == getattr(field, f.name), f.name


def test_field_config_takes_the_layout_grid_and_every_window_setting() -> None:
    w = WindowConfig(half_life_s=3.0, kappa_max=90.0, max_range=6.0)
    fc = w.field_config()
    assert (fc.size, fc.resolution) == (L.BEV_SIZE, L.BEV_RESOLUTION)
    assert (fc.half_life_s, fc.kappa_max, fc.max_range) == (3.0, 90.0, 6.0)
    assert fc.clamp_min == FieldConfig().clamp_min  # what the window does not set keeps the field default


def test_the_occupancy_channel_follows_the_grid_it_is_given() -> None:
    import numpy as np
    import pytest
    from acousticdiffusion.occupancy.grid import OccupancyGrid
    from acousticdiffusion.windows.assembler import TickObs
    from acousticdiffusion.windows.builder import WindowBuilder

    b = WindowBuilder(WindowConfig(), 0.5, 0.6)
    b.apply(TickObs(1, 0.1, None, (), (1.0, 0.0, 0.0), {}))
    assert b.window().arrays["occupancy"].sum() == 0.0 and b.window().grid is None  # no grid: free
    d = np.zeros((4, 4), np.int8)
    d[0, 0] = 100
    g = OccupancyGrid(0.1, "odom", 0.1, (3.0, 0.0, 0.0), d)  # a cell 2.05 m ahead of the robot
    b.set_occupancy(g)
    w = b.window()
    assert w.grid is g and np.argwhere(w.arrays["occupancy"]).tolist() == [[32, 32 + 8]]
    with pytest.raises(ValueError, match="odom-frame"):
        b.set_occupancy(OccupancyGrid(0.1, "base_link", 0.1, (0.0, 0.0, 0.0), d))


def test_the_target_is_where_the_preferred_track_was_last_accepted_in_the_newest_robot_frame() -> None:
    import math

    import numpy as np
    import pytest
    from acousticdiffusion.windows.assembler import TickObs, TrackObs
    from acousticdiffusion.windows.builder import WindowBuilder
    from acousticdiffusion.windows.observations import RecognitionObs

    def rec(tid: int, distress: float) -> RecognitionObs:
        return RecognitionObs(0.0, tid, 5.0, distress, np.zeros(L.LATENT_DIM, np.float32))

    def track(tid: int, az: float, accepted: bool) -> TrackObs:
        return TrackObs(tid, tid % 4, 1, az, 0.1, 1.0 if accepted else 0.0, accepted)

    b = WindowBuilder(WindowConfig(), 0.5, 0.6)
    b.apply(TickObs(1, 0.1, None, (track(6, 1.4, True),), (0.0, 0.0, 0.0), {6: rec(6, 0.2)}))
    assert b.window().target is not None and b.window().target.track_id == 6
    # the caller is recognized while ODAS's activity for it is 0 in this tick: no bearing heard yet
    b.apply(TickObs(2, 0.2, None, (track(6, 1.4, True), track(7, -0.5, False)), (0.0, 0.0, 0.0),
                    {6: rec(6, 0.2), 7: rec(7, 0.95)}))
    assert b.preferred_track == 7 and b.window().target is None
    b.apply(TickObs(3, 0.3, None, (track(7, -0.5, True),), (0.0, 0.0, 0.0), {7: rec(7, 0.95)}))
    t = b.window().target
    assert t is not None and (t.track_id, t.age_s) == (7, 0.0) and t.bearing == pytest.approx(-0.5)
    # the robot turns 0.3 rad left and the caller's activity drops: its bearing turns with the robot
    b.apply(TickObs(8, 0.8, None, (track(7, -0.8, False),), (0.0, 0.0, 0.3), {7: rec(7, 0.95)}))
    t = b.window().target
    assert t is not None and t.bearing == pytest.approx(-0.8) and t.age_s == pytest.approx(0.5)
    assert b.window().tracks == () and math.isclose(t.bearing, -0.5 - 0.3)
    b.apply(TickObs(9, 0.9, None, (), (0.0, 0.0, 0.3), {}))
    assert b.preferred_track is None and b.window().target is None  # no preferred track: no target
