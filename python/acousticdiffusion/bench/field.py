"""Field tick latency: predict + 4 bearings on 3 channels + render + readouts, vs numpy.

The compiled field runs on one core (rayon disabled); the reference is the vectorized numpy
implementation of the same algorithm (``acousticdiffusion.reference.field_numpy``), timed in the
same run on the same inputs.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
from collections.abc import Callable
from typing import Any

import numpy as np

from acousticdiffusion.bench.timing import machine, summary_ms, time_calls
from acousticdiffusion.field import FieldConfig


def _inputs(i: int) -> tuple[tuple[float, float, float, float], list[float], list[float], list[int]]:
    t = i * 0.01
    delta = (0.03, 0.005, 0.02 * math.sin(t), 0.1)
    theta = [0.6 + 0.1 * math.sin(t), -1.2, 2.0, 2.9]
    kappa = [90.0, 40.0, 20.0, 15.0]
    channel = [1, 2, 0, 0]
    return delta, theta, kappa, channel


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--size", type=int, default=128, help="cells per side (default 128)")
    parser.add_argument("--ticks", type=int, default=3000, help="timed ticks of the compiled field")
    parser.add_argument("--numpy-ticks", type=int, default=200, help="timed ticks of the numpy reference")


def run(args: argparse.Namespace) -> dict[str, Any]:
    from acousticdiffusion.reference.field_numpy import NumpyBevField

    cfg = FieldConfig(size=args.size, resolution=16.0 / args.size, parallel_min_cells=1 << 62)
    field = cfg.build()
    pre = [_inputs(i) for i in range(max(args.ticks, args.numpy_ticks) + 25)]
    pre_np = [(d, np.array(t), np.array(k), np.array(c)) for d, t, k, c in pre]

    def ticker(f: Any) -> Callable[[int], None]:
        def tick(i: int) -> None:
            d, t, k, c = pre_np[i]
            f.predict(*d)
            f.observe(t, k, c)
            f.readouts()

        return tick

    rust = time_calls(ticker(field), args.ticks, warmup=20)
    numpy_s = time_calls(ticker(NumpyBevField(cfg)), args.numpy_ticks, warmup=5)
    out: dict[str, Any] = {"grid": f"{args.size}x{args.size}", "channels": 3, "bearings_per_tick": 4,
                           "threads": 1, "ticks": args.ticks}
    out.update(summary_ms(rust))
    out.update(summary_ms(numpy_s, "numpy_"))
    out["speedup_vs_numpy"] = round(float(np.median(numpy_s) / np.median(rust)), 1)
    out["cpu"] = machine()
    out["config"] = {k: v for k, v in dataclasses.asdict(cfg).items() if k in ("size", "resolution")}
    return out
