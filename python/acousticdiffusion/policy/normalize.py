"""Trajectory normalization to [-1, 1] per coordinate, with statistics stored in the model."""

from __future__ import annotations

import dataclasses

import numpy as np
import numpy.typing as npt


@dataclasses.dataclass(frozen=True)
class RangeNormalizer:
    """x_n = 2 (x - lo) / (hi - lo) - 1 per action dimension."""

    lo: tuple[float, ...]
    hi: tuple[float, ...]

    @classmethod
    def fit(cls, trajectories: npt.ArrayLike, margin: float = 0.05) -> RangeNormalizer:
        """From (N, K, D) trajectories; ``margin`` widens the range so unseen data stays inside."""
        t = np.asarray(trajectories, dtype=np.float64)
        if t.ndim != 3 or t.shape[0] == 0:
            raise ValueError(f"trajectories must be (N, K, D) with N > 0, got shape {t.shape}")
        lo, hi = t.min(axis=(0, 1)), t.max(axis=(0, 1))
        span = np.maximum(hi - lo, 1e-3)
        return cls(tuple(map(float, lo - margin * span)), tuple(map(float, hi + margin * span)))

    def _arrays(self) -> tuple[np.ndarray, np.ndarray]:
        return np.asarray(self.lo, np.float32), np.asarray(self.hi, np.float32)

    def normalize(self, x: npt.ArrayLike) -> npt.NDArray[np.float32]:
        lo, hi = self._arrays()
        return (2.0 * (np.asarray(x, np.float32) - lo) / (hi - lo) - 1.0).astype(np.float32)

    def unnormalize(self, x: npt.ArrayLike) -> npt.NDArray[np.float32]:
        lo, hi = self._arrays()
        return ((np.asarray(x, np.float32) + 1.0) * 0.5 * (hi - lo) + lo).astype(np.float32)

    def to_dict(self) -> dict:
        return {"lo": list(self.lo), "hi": list(self.hi)}

    @classmethod
    def from_dict(cls, d: dict) -> RangeNormalizer:
        return cls(tuple(float(v) for v in d["lo"]), tuple(float(v) for v in d["hi"]))
