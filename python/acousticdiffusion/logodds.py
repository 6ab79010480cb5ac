"""The one probability <-> log-odds pair (vectorized, float64), for recognizer outputs and the fits.

``sigmoid`` uses the tanh form, exact and overflow-free for any finite logit; ``logit`` clips
probabilities to ``[eps, 1 - eps]`` so that saturated outputs (a recognizer's 0.0 or 1.0) map to
finite log-odds. (``recognizer.roles.logit`` is the strict scalar form for thresholds, which raises
outside (0, 1).)
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt


def sigmoid(x: npt.ArrayLike) -> np.ndarray:
    """``1 / (1 + exp(-x))`` elementwise."""
    return 0.5 * (1.0 + np.tanh(0.5 * np.asarray(x, dtype=np.float64)))


def logit(p: npt.ArrayLike, eps: float = 1e-6) -> np.ndarray:
    """``log(p / (1 - p))`` elementwise, with ``p`` clipped to ``[eps, 1 - eps]``."""
    if not 0.0 < eps < 0.5:
        raise ValueError(f"logit eps = {eps}: must be in (0, 0.5)")
    q = np.clip(np.asarray(p, dtype=np.float64), eps, 1.0 - eps)
    return np.log(q / (1.0 - q))
