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
