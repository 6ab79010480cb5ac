"""The one sigmoid / logit pair."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from acousticdiffusion.logodds import logit, sigmoid


@given(st.floats(-15.0, 15.0))  # beyond, 1 - p runs out of float64 digits
def test_logit_inverts_sigmoid(x: float) -> None:
    assert float(logit(sigmoid(x), eps=1e-15)) == pytest.approx(x, abs=1e-6)


@given(st.floats(-1e6, 1e6))
def test_sigmoid_is_bounded_and_matches_the_formula(x: float) -> None:
    p = float(sigmoid(x))
    assert 0.0 <= p <= 1.0 and math.isfinite(p)
    if abs(x) < 50:
        assert p == pytest.approx(1.0 / (1.0 + math.exp(-x)), rel=1e-12, abs=1e-15)  # tanh form: 0 below ~ -37


def test_logit_clips_saturated_probabilities_and_checks_eps() -> None:
    got = logit(np.array([0.0, 0.5, 1.0]))
    assert np.all(np.isfinite(got)) and got[1] == 0.0
    assert got[0] == pytest.approx(math.log(1e-6 / (1 - 1e-6))) and got[2] == pytest.approx(-got[0])
    with pytest.raises(ValueError, match="eps"):
        logit(0.3, eps=0.0)
