"""Every metric on hand-made cases with known answers."""

from __future__ import annotations

import math

import numpy as np
import pytest

from acousticdiffusion import metrics as M


def line_to(angle_deg: float, length: float = 2.0, k: int = 80) -> np.ndarray:
    s = np.linspace(length / k, length, k)
    a = math.radians(angle_deg)
    return np.stack([s * math.cos(a), s * math.sin(a)], -1)


def at(angle_deg: float, r: float = 3.0) -> np.ndarray:
    a = math.radians(angle_deg)
    return np.array([r * math.cos(a), r * math.sin(a)])


def test_a_path_ending_on_the_caller_has_zero_error() -> None:
    caller = at(40.0)
    path = np.linspace(0, 1, 80)[:, None] * caller
    assert M.endpoint_bearing_error(path[None], caller[None])[0] == pytest.approx(0.0, abs=1e-12)
    err = M.endpoint_bearing_error(line_to(10.0)[None], at(-20.0)[None])[0]
    assert math.degrees(err) == pytest.approx(30.0)
    # wrap-around: 170 vs -170 is 20 degrees
    assert math.degrees(M.endpoint_bearing_error(line_to(170)[None], at(-170)[None])[0]) == pytest.approx(20.0)


def test_distractor_at_19_deg_and_nearest_is_not_rejected() -> None:
    path = line_to(0.0)[None]
    distractor = at(19.0)[None]
    caller = at(60.0)
    sources = np.stack([caller, at(19.0)])[None]
    mask = np.ones((1, 2), bool)
    assert not M.distractor_rejected(path, distractor, sources, mask)[0]
    # at 21 deg it is rejected (outside the gate) even though nearest
    sources21 = np.stack([caller, at(21.0)])[None]
    assert M.distractor_rejected(path, at(21.0)[None], sources21, mask)[0]
    # at 19 deg but the caller is nearer (10 deg): rejected
    sources_c = np.stack([at(10.0), at(19.0)])[None]
    assert M.distractor_rejected(path, distractor, sources_c, mask)[0]
    # a path that does not move chooses nothing
    assert M.distractor_rejected(np.zeros((1, 80, 2)), at(0.0)[None], at(0.0)[None, None], np.ones((1, 1), bool))[0]


def test_caller_directed_and_preference() -> None:
    path = line_to(5.0)[None]
    assert M.caller_directed(path, at(0.0)[None], at(30.0)[None, None], np.ones((1, 1), bool))[0]
    assert not M.caller_directed(path, at(40.0)[None], at(10.0)[None, None], np.ones((1, 1), bool))[0]
    # masked-out sources do not count
    assert M.caller_directed(path, at(40.0)[None], at(10.0)[None, None], np.zeros((1, 1), bool))[0]
    assert M.prefers(path, at(0.0)[None], at(20.0)[None])[0]
    assert not M.prefers(path, at(20.0)[None], at(0.0)[None])[0]


def test_windowed_error_of_a_constant_error_is_that_error() -> None:
    t = np.arange(0, 60, 0.1)
    assert np.allclose(M.windowed_error(t, np.full_like(t, 0.7)), 0.7)
    # a dip inside each window is its minimum
    e = np.ones_like(t)
    e[(t % 10.24) < 0.5] = 0.2
    w = M.windowed_error(t, e)
    assert len(w) == math.ceil(60 / 10.24) and np.allclose(w, 0.2)
    with pytest.raises(ValueError, match="equal-length"):
        M.windowed_error(t, e[:-1])


def test_trajectory_metrics() -> None:
    a = line_to(0.0)[None]
    b = a + np.array([0.0, 0.5])
    assert M.ade(a, b)[0] == pytest.approx(0.5)
    assert M.fde(a, b)[0] == pytest.approx(0.5)
    assert M.roughness(a)[0] == pytest.approx(0.0, abs=1e-20)
    zig = a.copy()
    zig[0, ::2, 1] += 0.1
    assert M.roughness(zig)[0] > 0.01
    assert M.displacement(a)[0] == pytest.approx(2.0)
    assert M.within(np.radians([29.9, 30.1]), 30.0).tolist() == [True, False]
    assert M.mean_and_std([1.0, 2.0, 3.0]) == (2.0, 1.0)
    assert M.mean_and_std([4.0]) == (4.0, 0.0)
