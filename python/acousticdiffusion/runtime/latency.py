"""Per-stage latency: count and mean over the whole run, P95 over the most recent samples (bounded)."""

from __future__ import annotations

from collections import deque
from collections.abc import Mapping

import numpy as np


class LatencyStats:
    def __init__(self, window: int = 4096) -> None:
        self._recent: dict[str, deque[float]] = {}
        self._count: dict[str, int] = {}
        self._sum: dict[str, float] = {}
        self.window = window

    def add(self, stage: str, ms: float) -> None:
        if stage not in self._recent:
            self._recent[stage] = deque(maxlen=self.window)
            self._count[stage] = 0
            self._sum[stage] = 0.0
        self._recent[stage].append(float(ms))
        self._count[stage] += 1
        self._sum[stage] += float(ms)

    def add_all(self, stages: Mapping[str, float]) -> None:
        for k, v in stages.items():
            self.add(k, v)

    def summary(self) -> dict[str, dict[str, float]]:
        """stage -> {count, mean_ms, p95_ms, max_ms} (p95 and max over the recent window)."""
        out = {}
        for k, rec in self._recent.items():
            a = np.asarray(rec)
            out[k] = {"count": self._count[k], "mean_ms": self._sum[k] / self._count[k],
                      "p95_ms": float(np.percentile(a, 95)), "max_ms": float(a.max())}
        return out

    def table(self) -> str:
        rows = ["| stage | count | mean ms | P95 ms | max ms |", "|---|---:|---:|---:|---:|"]
        for k, s in self.summary().items():
            rows.append(f"| {k} | {s['count']} | {s['mean_ms']:.2f} | {s['p95_ms']:.2f} | {s['max_ms']:.2f} |")
        return "\n".join(rows)
