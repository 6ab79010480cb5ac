"""``bench runtime``: the live runtime's per-stage and end-to-end tick latency and its memory.

The runtime runs in this process on loopback (``runtime.loopback``): the ODAS emulator streams a
capture at real-time rate over TCP, odometry arrives at 50 Hz over UDP, the recognizer runs on its
worker thread and paths go out over UDP. ``tick`` is end to end per 10 Hz tick: from taking the input
that closes a tick to the path being published (ingest, field, window and, on replanning ticks, the
whole policy). Reference in the same run: the paper's Jetson P95 (12.67 ms) and the goal (75 ms).
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import resource
from pathlib import Path
from typing import Any

GOAL_P95_MS = 75.0
GOAL_RSS_MB = 500.0
PAPER_P95_MS = 12.67


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--capture", default="caller_vs_speaker", help="capture folder or scene name (default %(default)s)")
    parser.add_argument("--repeat", type=int, default=2, help="stream the capture this many times (default %(default)s)")
    parser.add_argument("--config", type=Path, default=None, help="runtime TOML (default: built-in defaults)")


def _rss_mb() -> float:
    with open(f"/proc/{os.getpid()}/statm") as fh:
        pages = int(fh.read().split()[1])
    return pages * os.sysconf("SC_PAGE_SIZE") / 2**20


def run(args: argparse.Namespace) -> dict[str, Any]:
    from acousticdiffusion.odas.captures import resolve_capture
    from acousticdiffusion.odas.emulate import EmulatorSettings
    from acousticdiffusion.runtime.config import RuntimeConfig
    from acousticdiffusion.runtime.loopback import run_loopback

    cfg = RuntimeConfig.from_toml(args.config) if args.config else RuntimeConfig()
    cfg = dataclasses.replace(cfg, runtime=dataclasses.replace(cfg.runtime, log_dir=""))
    folder = resolve_capture(args.capture)
    res = run_loopback(cfg, [(folder, EmulatorSettings(speed=1.0))] * args.repeat)
    st = res.summary["stages"]
    tick = st["tick"]
    out: dict[str, Any] = {
        "capture": folder.name, "seconds_streamed": sum(r.hops for r in res.streams) * 128 / 16000,
        "plans": res.summary["plans"], "holds": sum(1 for _, m in res.messages if m["type"] == "hold"),
        "tick_mean_ms": tick["mean_ms"], "tick_p95_ms": tick["p95_ms"], "tick_max_ms": tick["max_ms"],
        "ticks": tick["count"],
    }
    for name in ("apply", "window", "encoder", "denoiser", "ddim", "align", "plan"):
        if name in st:
            out[f"{name}_mean_ms"] = st[name]["mean_ms"]
            out[f"{name}_p95_ms"] = st[name]["p95_ms"]
    rec = res.summary["recognizer"].get("recognizer")
    if rec:
        out["recognizer_batch_mean_ms"] = rec["mean_ms"]
        out["recognizer_batch_p95_ms"] = rec["p95_ms"]
    out["recognizer_dropped"] = res.summary["recognizer_dropped"]
    out["rss_mb"] = _rss_mb()
    out["peak_rss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    out["goal_tick_p95_ms"] = GOAL_P95_MS
    out["tick_p95_vs_goal"] = tick["p95_ms"] / GOAL_P95_MS
    out["tick_p95_vs_paper_jetson"] = tick["p95_ms"] / PAPER_P95_MS
    out["goal_rss_mb"] = GOAL_RSS_MB
    out["meets_goals"] = bool(tick["p95_ms"] < GOAL_P95_MS and out["peak_rss_mb"] < GOAL_RSS_MB)
    return out
