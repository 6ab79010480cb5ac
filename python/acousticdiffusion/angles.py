"""The one angle-wrap helper of the package.

``wrap(a)`` is the IEEE remainder of ``a`` by the period (``math.remainder``): ``a - n * period``
with ``n`` the integer nearest to ``a / period`` (ties to even), so the result lies in
``[-period / 2, period / 2]`` and is exact (no rounding error is added, unlike ``(a + pi) % (2 pi) - pi``).
Scalars go through ``math.remainder``; arrays through ``numpy.fmod`` (exact) and one exact correction
by the period (Sterbenz), which gives the same bits as ``math.remainder`` element by element.
"""

from __future__ import annotations

import math
from typing import overload

import numpy as np
import numpy.typing as npt

TWO_PI = 2.0 * math.pi


@overload
def wrap(angle: float, period: float = TWO_PI) -> float: ...


@overload
def wrap(angle: npt.NDArray[np.floating], period: float = TWO_PI) -> npt.NDArray[np.float64]: ...


def wrap(angle, period=TWO_PI):  # type: ignore[no-untyped-def]
    """``angle`` wrapped to ``[-period / 2, period / 2]`` (radians by default; ``period=360.0`` for degrees)."""
    if not (math.isfinite(period) and period > 0):
        raise ValueError(f"period = {period!r}: must be a finite number > 0")
    if isinstance(angle, (int, float, np.floating, np.integer)) and not isinstance(angle, (bool, np.bool_)):
        return math.remainder(float(angle), period)
    a = np.asarray(angle, dtype=np.float64)
    r = np.fmod(a, period)
    half = period / 2.0
    tie = np.abs(r) == half
    out = np.where(r > half, r - period, np.where(r < -half, r + period, r))
    if np.any(tie):  # |r| = period / 2: the nearest multiple is the even one, as math.remainder picks
        q = np.round((a - r) / period)
        out = np.where(tie & (np.fmod(q, 2.0) != 0.0), -r, out)
    return out
