"""Every field binding agrees with the plain numpy implementation of the same math (1e-5)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from acousticdiffusion import _core
from acousticdiffusion.field import FieldConfig
from acousticdiffusion.reference import field_numpy as ref

configs = st.builds(
    FieldConfig,
    size=st.sampled_from([16, 32, 48]),
    resolution=st.sampled_from([0.1, 0.125, 0.25]),
    half_life_s=st.sampled_from([2.0, 8.0, math.inf]),
    effective_sample_factor=st.sampled_from([0.2, 0.5, 1.0]),
    min_range=st.sampled_from([0.0, 0.3]),
    max_range=st.sampled_from([3.0, 12.0]),
    clamp_min=st.sampled_from([-20.0, -60.0]),
)


def close(a: np.ndarray, b: np.ndarray, tol: float = 1e-5) -> float:
    """Largest |a - b| relative to max(1, |b|)."""
    a, b = np.asarray(a, np.float64), np.asarray(b, np.float64)
    return float(np.max(np.abs(a - b) / np.maximum(1.0, np.abs(b))))


def run_both(cfg: FieldConfig, seed: int, ticks: int = 12):
    rng = np.random.default_rng(seed)
    fast, slow = cfg.build(), ref.NumpyBevField(cfg)
    for _ in range(ticks):
        delta = (rng.normal(0, 0.15), rng.normal(0, 0.15), rng.normal(0, 0.2), rng.uniform(0, 0.2))
        fast.predict(*delta)
        slow.predict(*delta)
        k = int(rng.integers(0, 5))
        theta = rng.uniform(-math.pi, math.pi, k)
        kappa = rng.uniform(0, 60, k)
        chan = rng.integers(0, 3, k)
        fast.observe(theta, kappa, chan)
        slow.observe(theta, kappa, chan)
    return fast, slow


@settings(max_examples=25, deadline=None)
@given(cfg=configs, seed=st.integers(0, 2**31))
def test_view_store_and_levels_match_the_oracle(cfg: FieldConfig, seed: int) -> None:
    fast, slow = run_both(cfg, seed)
    assert np.allclose(fast.pose, slow.pose, atol=1e-9)
    assert np.allclose(fast.unobserved_level, slow.unobserved, rtol=1e-9, atol=1e-9)
    for ch in range(3):
        grid, x0, y0 = fast.store_grid(ch)
        assert close(grid, slow.data[ch]) < 1e-5
        assert math.isclose(x0, (slow.ox + 0.5) * cfg.resolution, abs_tol=1e-9)
        assert math.isclose(y0, (slow.oy + 0.5) * cfg.resolution, abs_tol=1e-9)
    assert close(fast.view(), slow.view()) < 1e-5


@settings(max_examples=25, deadline=None)
@given(cfg=configs, seed=st.integers(0, 2**31))
def test_readouts_and_posterior_match_the_oracle(cfg: FieldConfig, seed: int) -> None:
    fast, slow = run_both(cfg, seed)
    got = fast.readout_array()
    want = np.stack([r.vector() for r in slow.readouts()])
    view = slow.view()
    for ch in range(3):
        # bearing is ill-defined at the origin: compare it only for a centroid away from it
        cols = list(range(10)) if want[ch, 9] > 0.05 else [0, 1, 2, 3, 4, 5, 6, 7, 9]
        assert np.allclose(got[ch, cols], want[ch, cols], rtol=1e-5, atol=1e-5), (ch, got[ch], want[ch])
        assert np.allclose(fast.posterior(ch), ref.posterior(view[ch]), rtol=1e-5, atol=1e-7)
    objs = fast.readouts()
    assert np.allclose([objs[1].centroid[0], objs[1].range, objs[1].confidence],
                       [got[1, 0], got[1, 9], got[1, 5]])


@settings(max_examples=20, deadline=None)
@given(cfg=configs, seed=st.integers(0, 2**31))
def test_ray_maps_match_the_oracle(cfg: FieldConfig, seed: int) -> None:
    rng = np.random.default_rng(seed)
    k = int(rng.integers(1, 6))
    theta, kappa, chan = rng.uniform(-4, 4, k), rng.uniform(0, 200, k), rng.integers(0, 3, k)
    got = cfg.build().ray_maps(theta, kappa, chan)
    want = ref.NumpyBevField(cfg).ray_maps(theta, kappa, chan)
    assert np.max(np.abs(got - want)) < 1e-5


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2**31), n=st.sampled_from([8, 17, 32]))
def test_warp_grid_matches_the_oracle(seed: int, n: int) -> None:
    rng = np.random.default_rng(seed)
    grid = rng.uniform(-30, 0, (n, n)).astype(np.float32)
    dx, dy, dyaw = rng.normal(0, 0.5), rng.normal(0, 0.5), rng.normal(0, 0.6)
    got = _core.warp_grid(grid, 0.125, dx, dy, dyaw, -7.0)
    want = ref.warp_grid(grid, 0.125, dx, dy, dyaw, -7.0)
    assert close(got, want) < 1e-5


def test_oracle_disagrees_when_the_core_would_be_wrong() -> None:
    """The comparison has teeth: a field with another decay is detected."""
    cfg = FieldConfig(size=32)
    fast, slow = run_both(cfg, 1)
    other, _ = run_both(FieldConfig(size=32, half_life_s=7.0), 1)
    assert close(fast.view(), slow.view()) < 1e-5
    assert close(other.view(), slow.view()) > 1e-3


@pytest.mark.parametrize("size", [64, 128])
def test_softmax_posterior_sums_to_one(size: int) -> None:
    f, _ = run_both(FieldConfig(size=size), 3, ticks=5)
    for ch in range(3):
        assert abs(float(f.posterior(ch).astype(np.float64).sum()) - 1.0) < 1e-5
