"""The one angle-wrap helper: the same bits as ``math.remainder`` for scalars and arrays, any period."""

from __future__ import annotations

import math

import numpy as np
import pytest
from acousticdiffusion.angles import TWO_PI, wrap
from hypothesis import given
from hypothesis import strategies as st

finite = st.floats(min_value=-1e7, max_value=1e7, allow_nan=False, allow_infinity=False)


@given(st.lists(finite, min_size=1, max_size=40), st.sampled_from([TWO_PI, 360.0, 1.0]))
def test_arrays_give_the_bits_of_math_remainder(xs: list[float], period: float) -> None:
    got = wrap(np.asarray(xs), period)
    want = np.array([math.remainder(x, period) for x in xs])
    assert got.dtype == np.float64 and got.shape == (len(xs),)
    assert np.array_equal(got.view(np.int64), want.view(np.int64))


@given(finite)
def test_scalars_lie_in_the_half_period_and_differ_by_whole_turns(x: float) -> None:
    w = wrap(x)
    assert isinstance(w, float) and -math.pi <= w <= math.pi
    assert abs(math.remainder(x - w, TWO_PI)) <= 1e-9 * max(1.0, abs(x))


def test_ties_go_to_the_even_multiple_as_math_remainder_does() -> None:
    xs = np.array([180.0, -180.0, 540.0, -540.0, 900.0])
    assert wrap(xs, 360.0).tolist() == [math.remainder(x, 360.0) for x in xs] == [180.0, -180.0, -180.0, 180.0, 180.0]


def test_the_old_formula_is_off_by_rounding_and_this_one_is_exact() -> None:
    assert wrap(0.1) == 0.1 and wrap(np.array([0.1]))[0] == 0.1
    assert (0.1 + math.pi) % TWO_PI - math.pi != 0.1  # why the package has one exact helper


def test_a_bad_period_is_an_error_naming_it() -> None:
    with pytest.raises(ValueError, match="period = 0.0"):
        wrap(1.0, 0.0)
