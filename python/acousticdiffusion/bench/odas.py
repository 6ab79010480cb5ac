"""ODAS parser throughput: the compiled SSL/SST parser vs a Python json raw_decode loop.

Both parse the same bytes in the same run: the ssl.json and sst.json files of every capture in
the shared odas-captures folder (about 4 MB, 12 000 messages). The compiled side is
``_core.parse_odas`` (bytes in, typed numpy arrays out); the reference is
``json.JSONDecoder.raw_decode`` in a loop over the decoded text (dicts out). The headline numbers
do the same work as the reference (parse to typed values); ``*_with_bearings`` also derive the
base-frame azimuth, elevation and flags of every direction (what ``read_capture`` returns).
The sides are timed in alternation, ``--reps`` rounds; times are medians, and each speed-up is the
median of the per-round ratios (robust to load changes on a shared machine).
"""

from __future__ import annotations

import argparse
import json
import re
import statistics
import time
from pathlib import Path
from typing import Any

from acousticdiffusion import _core
from acousticdiffusion.bench.timing import machine
from acousticdiffusion.odas.captures import default_captures_dir

_WS = re.compile(r"\s*")


def python_parse(data: bytes) -> list[Any]:
    """The reference: decode, then ``raw_decode`` object after object."""
    text = data.decode("utf-8")
    dec = json.JSONDecoder()
    out = []
    i = _WS.match(text, 0).end()  # type: ignore[union-attr]
    n = len(text)
    while i < n:
        obj, i = dec.raw_decode(text, i)
        out.append(obj)
        i = _WS.match(text, i).end()  # type: ignore[union-attr]
    return out


def rust_parse(data: bytes, kind: str, derive: bool = False) -> int:
    res = _core.parse_odas(data, kind, derive=derive)
    if res["errors"]:
        raise RuntimeError(f"parse errors: {res['errors'][:3]}")
    return len(res["messages"]["timestamp"])


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--captures", type=Path, default=None, help="odas-captures folder (default: the shared one)")
    parser.add_argument("--reps", type=int, default=7, help="timed repetitions of each side (median reported)")


def _time(fn: Any) -> float:
    t0 = time.perf_counter()
    fn()
    return time.perf_counter() - t0


def _interleaved(fns: list[Any], reps: int) -> list[list[float]]:
    """Times each function once per round, ``reps`` rounds after a warm-up round, so that load
    changes on a shared machine hit every side alike; returns the times per function."""
    for fn in fns:
        fn()
    times: list[list[float]] = [[] for _ in fns]
    for _ in range(reps):
        for k, fn in enumerate(fns):
            times[k].append(_time(fn))
    return times


def run(args: argparse.Namespace) -> dict[str, Any]:
    root = args.captures or default_captures_dir()
    files = sorted(p for p in root.glob("*/*.json") if p.name in ("ssl.json", "sst.json"))
    if not files:
        raise FileNotFoundError(f"no ssl.json / sst.json under {root}")
    inputs = [(p.read_bytes(), p.name.split(".")[0]) for p in files]
    total = sum(len(d) for d, _ in inputs)
    messages = sum(rust_parse(d, k) for d, k in inputs)
    py_messages = sum(len(python_parse(d)) for d, _ in inputs)
    if py_messages != messages:
        raise RuntimeError(f"message counts differ: compiled {messages}, python {py_messages}")
    rust, derive, py = _interleaved(
        [
            lambda: [rust_parse(d, k) for d, k in inputs],
            lambda: [rust_parse(d, k, derive=True) for d, k in inputs],
            lambda: [python_parse(d) for d, _ in inputs],
        ],
        args.reps,
    )
    t_rust, t_derive, t_py = statistics.median(rust), statistics.median(derive), statistics.median(py)
    ratio = statistics.median(p / r for p, r in zip(py, rust))
    ratio_derive = statistics.median(p / r for p, r in zip(py, derive))
    return {
        "mb_per_s": round(total / t_rust / 1e6, 1),
        "messages_per_s": round(messages / t_rust),
        "speedup_vs_python": round(ratio, 2),
        "mb_per_s_with_bearings": round(total / t_derive / 1e6, 1),
        "speedup_vs_python_with_bearings": round(ratio_derive, 2),
        "python_mb_per_s": round(total / t_py / 1e6, 1),
        "python_messages_per_s": round(messages / t_py),
        "bytes": total,
        "messages": messages,
        "files": len(files),
        "reps": args.reps,
        "machine": machine(),
    }
