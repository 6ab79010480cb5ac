"""L2-regularized logistic regression (Newton / IRLS) and threshold calibration, in numpy."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class LogisticModel:
    weights: np.ndarray  # (d,)
    bias: float

    def logits(self, x: np.ndarray) -> np.ndarray:
        return np.asarray(x, dtype=np.float64) @ self.weights + self.bias


def fit_logistic(x: np.ndarray, y: np.ndarray, l2: float = 1.0, iters: int = 50) -> LogisticModel:
    """Minimize mean log-loss + ``l2 / (2 n)`` * |w|^2 (the bias is not penalized)."""
    x = np.asarray(x, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    if x.ndim != 2 or y.shape != (x.shape[0],):
        raise ValueError(f"x must be (n, d) and y (n,), got {x.shape} and {y.shape}")
    if not np.all((y == 0) | (y == 1)):
        raise ValueError("y must be 0/1 labels")
    if y.min() == y.max():
        raise ValueError(f"need both classes to fit, got only label {int(y[0])}")
    n, d = x.shape
    a = np.hstack([x, np.ones((n, 1))])
    w = np.zeros(d + 1)
    reg = np.full(d + 1, l2)
    reg[-1] = 0.0
    for _ in range(iters):
        p = 1.0 / (1.0 + np.exp(-(a @ w)))
        g = a.T @ (p - y) + reg * w
        h = (a * (p * (1 - p))[:, None]).T @ a + np.diag(reg) + 1e-9 * np.eye(d + 1)
        step = np.linalg.solve(h, g)
        w -= step
        if np.max(np.abs(step)) < 1e-8:
            break
    return LogisticModel(w[:-1].copy(), float(w[-1]))


def balanced_threshold(probs: np.ndarray, y: np.ndarray, lo: float = 0.05, hi: float = 0.95) -> float:
    """The probability threshold in [lo, hi] that maximizes balanced accuracy (midpoint of the best run)."""
    p = np.asarray(probs, dtype=np.float64)
    yy = np.asarray(y).astype(bool)
    grid = np.linspace(lo, hi, 181)
    scores = np.array([0.5 * ((p[yy] >= t).mean() + (p[~yy] < t).mean()) for t in grid])
    best = np.flatnonzero(scores >= scores.max() - 1e-12)
    return float(np.median(grid[best]))
