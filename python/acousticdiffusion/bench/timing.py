"""Latency statistics shared by the benchmark targets."""

from __future__ import annotations

import platform
import time
from collections.abc import Callable

import numpy as np


def time_calls(fn: Callable[[int], object], iterations: int, warmup: int = 10) -> np.ndarray:
    """Run ``fn(i)`` ``warmup`` times untimed, then ``iterations`` times; seconds per call."""
    for i in range(warmup):
        fn(i)
    out = np.empty(iterations)
    for i in range(iterations):
        t0 = time.perf_counter_ns()
        fn(warmup + i)
        out[i] = (time.perf_counter_ns() - t0) * 1e-9
    return out


def summary_ms(samples_s: np.ndarray, prefix: str = "") -> dict[str, float]:
    ms = samples_s * 1e3
    return {
        f"{prefix}mean_ms": round(float(ms.mean()), 4),
        f"{prefix}p50_ms": round(float(np.percentile(ms, 50)), 4),
        f"{prefix}p95_ms": round(float(np.percentile(ms, 95)), 4),
        f"{prefix}p99_ms": round(float(np.percentile(ms, 99)), 4),
    }


def machine() -> str:
    name = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith("model name"):
                    name = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    return name
