"""The field's Python surface: errors, zero-copy view, config, readouts."""

from __future__ import annotations

import dataclasses
import gc
import math

import numpy as np
import pytest

from acousticdiffusion import _core
from acousticdiffusion.field import ATTRACT, NEUTRAL, FieldConfig
from acousticdiffusion.resources import shipped_config
from acousticdiffusion.tomlconfig import ConfigError, from_mapping, load, to_toml


def test_python_defaults_equal_the_rust_defaults() -> None:
    assert dataclasses.asdict(FieldConfig()) == _core.field_config_defaults()
    assert FieldConfig().build().config == _core.field_config_defaults()


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"size": 2}, "`size` = 2"),
        ({"resolution": 0.0}, "`resolution` = 0"),
        ({"half_life_s": -1.0}, "`half_life_s` = -1"),
        ({"kappa_max": float("nan")}, "`kappa_max` = NaN"),
        ({"effective_sample_factor": 1.5}, "`effective_sample_factor` = 1.5"),
    ],
)
def test_bad_config_names_the_field_and_value(kwargs: dict, message: str) -> None:
    with pytest.raises(_core.FieldError, match=message.replace("(", r"\(")):
        _core.BevField(**kwargs)
    assert issubclass(_core.FieldError, ValueError)


def test_bad_inputs_raise_clear_errors() -> None:
    f = FieldConfig(size=32).build()
    with pytest.raises(_core.FieldError, match=r"`theta\[1\]` = NaN"):
        f.observe([0.1, float("nan")], [1.0, 1.0], [0, 0])
    with pytest.raises(_core.FieldError, match=r"`kappa\[0\]` = inf"):
        f.observe([0.1], [float("inf")], [0])
    with pytest.raises(_core.FieldError, match=r"`kappa\[0\]` = -2"):
        f.observe([0.1], [-2.0], [0])
    with pytest.raises(_core.FieldError, match=r"`channel\[0\]` = 5"):
        f.observe([0.1], [1.0], [5])
    with pytest.raises(_core.FieldError, match="equal lengths"):
        f.observe([0.1, 0.2], [1.0], [0])
    with pytest.raises(_core.FieldError, match="`dx` = inf"):
        f.predict(math.inf, 0, 0, 0.1)
    with pytest.raises(_core.FieldError, match="`dt` = -0.1"):
        f.predict(0, 0, 0, -0.1)
    with pytest.raises(_core.FieldError, match="`theta` must be"):
        f.observe(["north"], [1.0], [0])
    # nothing was applied by the failed calls
    assert f.ticks == 0 and f.unobserved_level == (0.0, 0.0, 0.0)


def test_view_is_zero_copy_read_only_and_live() -> None:
    f = FieldConfig(size=32).build()
    v1 = f.view()
    assert v1.shape == (3, 32, 32) and v1.dtype == np.float32
    assert not v1.flags.writeable
    with pytest.raises(ValueError):
        v1[0, 0, 0] = 1.0
    before = v1[ATTRACT].copy()
    f.observe([0.3], [50.0], [ATTRACT])
    v2 = f.view()
    assert np.shares_memory(v1, v2)
    assert not np.array_equal(before, v1[ATTRACT])  # the first view shows the update
    del f
    gc.collect()
    assert np.isfinite(v1).all()  # the array keeps the field alive


def test_readouts_describe_a_triangulated_source() -> None:
    f = FieldConfig().build()
    src = (3.0, 1.0)
    for _ in range(40):
        x, y, yaw = f.pose
        f.observe([math.atan2(src[1] - y, src[0] - x) - yaw], [200.0], [ATTRACT])
        f.predict(0.0, 0.05, 0.0, 0.1)
    x, y, _ = f.pose
    r = f.readouts()[ATTRACT]
    assert math.hypot(r.centroid[0] + x - src[0], r.centroid[1] + y - src[1]) < 0.3
    assert math.isclose(r.bearing, math.atan2(r.centroid[1], r.centroid[0]))
    assert math.isclose(r.range, math.hypot(*r.centroid))
    assert 0.0 < r.confidence <= 1.0
    untouched = f.readouts()[NEUTRAL]
    assert untouched.confidence < 1e-6  # uniform belief
    assert "Readout(" in repr(r) and "BevField(" in repr(f)


def test_kappa_for_strength_follows_the_config() -> None:
    cfg = FieldConfig(kappa_min=10.0, kappa_max=110.0, strength_floor=0.2)
    f = cfg.build()
    assert f.kappa_for_strength(0.2) == 0.0
    assert math.isclose(f.kappa_for_strength(1.0), 110.0)
    assert math.isclose(f.kappa_for_strength(0.6), 60.0)


def test_reset_forgets_everything() -> None:
    f = FieldConfig(size=32).build()
    f.predict(1.0, 0.5, 0.3, 0.1)
    f.observe([0.2], [30.0], [0])
    f.reset()
    assert f.pose == (0.0, 0.0, 0.0) and f.ticks == 0
    assert np.all(f.view() == 0.0)


def test_toml_round_trip_and_errors(tmp_path) -> None:
    cfg = FieldConfig(size=64, resolution=0.25, half_life_s=math.inf)
    path = tmp_path / "robot.toml"
    path.write_text(to_toml(cfg, "field"))
    assert FieldConfig.from_toml(path) == cfg
    path.write_text("[field]\nsize = 64\nresolutoin = 0.2\n")
    with pytest.raises(ConfigError, match="unknown key.*'resolutoin'"):
        FieldConfig.from_toml(path)
    path.write_text("[field]\nsize = 'big'\n")
    with pytest.raises(ConfigError, match="`size` = 'big' must be an integer"):
        FieldConfig.from_toml(path)
    with pytest.raises(ConfigError, match="not found"):
        load(FieldConfig, tmp_path / "missing.toml", "field")
    with pytest.raises(ConfigError, match="`resolution` = True must be a number"):
        from_mapping(FieldConfig, {"resolution": True})


def test_shipped_example_config_is_the_default() -> None:
    from pathlib import Path

    path = shipped_config("field")
    assert FieldConfig.from_toml(path) == FieldConfig()
