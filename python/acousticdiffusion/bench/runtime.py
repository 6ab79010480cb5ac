"""``bench runtime``: the live runtime's per-stage and end-to-end tick latency and its memory.

The runtime runs in this process on loopback (``runtime.loopback``): the ODAS emulator streams a
capture at real-time rate over TCP, odometry arrives at 50 Hz over UDP, the recognizer runs on its
worker thread and paths go out over UDP. ``tick`` is end to end per 10 Hz tick: from taking the input
that closes a tick to the path being published (ingest, field, window and, on replanning ticks, the
whole policy). Reference in the same run: the paper's Jetson P95 (12.67 ms), the goals (75 ms; 15 ms with
the one-step sampler, issue 15) and, with ``--reference-sampler ddim16``, the same session drawing with
the DDIM teacher (its tick P95 and the ratio).

``--foxglove``: the same session again with the Foxglove sink observing the core (its WebSocket
server on a free port with a client subscribed to every channel when the ``websockets`` package is
installed, and an MCAP recording), and the tick P95 of both sessions, their difference and ratio
(the bar: at most 2 ms more), and the baseline once more after it (the spread of two plain runs on
this machine, against which the difference is read). The sink's own time per tick on the loop
thread is measured too, as wall time and as the thread's CPU time (which excludes preemption by
other processes on a shared machine).
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import resource
from pathlib import Path
from typing import Any

GOAL_P95_MS = 75.0
GOAL_ONESTEP_P95_MS = 15.0
"""Issue 15: tick P95 with the one-step sampler (the default) on the developer machine."""
GOAL_RSS_MB = 500.0
GOAL_ONESTEP_RSS_MB = 300.0
PAPER_P95_MS = 12.67


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--capture", default="caller_vs_speaker", help="capture folder or scene name (default %(default)s)")
    parser.add_argument("--repeat", type=int, default=2, help="stream the capture this many times (default %(default)s)")
    parser.add_argument("--config", type=Path, default=None, help="runtime TOML (default: built-in defaults)")
    parser.add_argument("--sampler", default=None, help="override [runtime] sampler (onestep, ddim16, ...)")
    parser.add_argument("--reference-sampler", default=None,
                        help="also run the same session with this sampler (e.g. ddim16) and print the ratio")
    parser.add_argument("--foxglove", action="store_true",
                        help="also run with the Foxglove view on (server + client + MCAP) and compare the tick P95")


def _rss_mb() -> float:
    with open(f"/proc/{os.getpid()}/statm") as fh:
        pages = int(fh.read().split()[1])
    return pages * os.sysconf("SC_PAGE_SIZE") / 2**20


class _Client:
    """A Foxglove client in its own process (``bench/foxglove_client.py``), subscribed to every channel."""

    def __init__(self, port: int) -> None:
        import subprocess
        import sys

        self.proc = subprocess.Popen([sys.executable, "-m", "acousticdiffusion.bench.foxglove_client", str(port)],
                                     stdout=subprocess.PIPE, text=True)
        assert self.proc.stdout is not None
        if self.proc.stdout.readline().strip() != "connected":
            raise RuntimeError("bench runtime --foxglove: the Foxglove client could not connect")
        self.messages = 0

    def close(self) -> None:
        """After the server stopped: the client's count."""
        out, _ = self.proc.communicate(timeout=30)
        self.messages = int(out.split()[-1]) if out.strip() else 0


class _Timed:
    """The sink with the time of each call that carried a tick (its own cost on the loop thread)."""

    def __init__(self, sink: Any) -> None:
        import time

        from acousticdiffusion.runtime.latency import LatencyStats

        self.sink, self.stats = sink, LatencyStats()
        self._clock, self._cpu = time.perf_counter, time.thread_time

    def on_push(self, obs: Any, plans: Any, tick: Any) -> None:
        t0, c0 = self._clock(), self._cpu()
        self.sink.on_push(obs, plans, tick)
        if tick is not None:
            self.stats.add("wall", (self._clock() - t0) * 1e3)
            self.stats.add("cpu", (self._cpu() - c0) * 1e3)  # the thread's own CPU: not the time it was preempted

    def close(self) -> None:
        self.sink.close()


def _session(cfg: Any, folder: Path, repeat: int, observer: Any = None) -> tuple[dict[str, Any], Any]:
    from acousticdiffusion.odas.emulate import EmulatorSettings
    from acousticdiffusion.runtime.loopback import run_loopback

    res = run_loopback(cfg, [(folder, EmulatorSettings(speed=1.0))] * repeat, observer=observer)
    return res.summary["stages"], res


def _foxglove(cfg: Any, folder: Path, repeat: int, base_p95: float) -> dict[str, Any]:
    import importlib.util
    import tempfile

    from acousticdiffusion.runtime.viz.options import require_viz
    from acousticdiffusion.runtime.viz.sink import FoxgloveSink

    require_viz()
    with tempfile.TemporaryDirectory() as tmp:
        sink = FoxgloveSink(port=0)
        mcap = Path(tmp) / "bench.mcap"
        sink.record(mcap)
        client = _Client(int(sink.port or 0)) if importlib.util.find_spec("websockets") else None
        timed = _Timed(sink)
        try:
            st, _ = _session(cfg, folder, repeat, timed)  # the service closes the sink (MCAP finished)
        finally:
            sink.close()
            if client is not None:
                client.close()
        mcap_mb = mcap.stat().st_size / 2**20
    tick, between, replan = st["tick"], st.get("tick_between_plans", {}), st.get("replan", {})
    own = timed.stats.summary()
    work = sink.work.summary().get("cpu", {})
    return {"foxglove_tick_mean_ms": tick["mean_ms"], "foxglove_tick_p95_ms": tick["p95_ms"],
            "foxglove_tick_max_ms": tick["max_ms"], "foxglove_ticks": tick["count"],
            "foxglove_tick_between_plans_p95_ms": between.get("p95_ms"), "foxglove_replan_p95_ms": replan.get("p95_ms"),
            "foxglove_p95_increase_ms": tick["p95_ms"] - base_p95, "foxglove_p95_ratio": tick["p95_ms"] / base_p95,
            "foxglove_within_2ms": bool(tick["p95_ms"] - base_p95 <= 2.0),
            "foxglove_sink_per_tick_mean_ms": own["wall"]["mean_ms"], "foxglove_sink_per_tick_p95_ms": own["wall"]["p95_ms"],
            "foxglove_sink_per_tick_max_ms": own["wall"]["max_ms"],
            "foxglove_sink_per_tick_cpu_mean_ms": own["cpu"]["mean_ms"],
            "foxglove_sink_per_tick_cpu_p95_ms": own["cpu"]["p95_ms"],
            "foxglove_worker_per_tick_cpu_mean_ms": work.get("mean_ms"), "foxglove_worker_per_tick_cpu_p95_ms": work.get("p95_ms"),
            "foxglove_dropped": sink.dropped,
            "foxglove_client": client is not None, "foxglove_client_messages": client.messages if client else 0,
            "foxglove_mcap_mb": mcap_mb}


def run(args: argparse.Namespace) -> dict[str, Any]:
    from acousticdiffusion.odas.captures import resolve_capture
    from acousticdiffusion.runtime.config import RuntimeConfig

    cfg = RuntimeConfig.from_toml(args.config) if args.config else RuntimeConfig()
    cfg = dataclasses.replace(cfg, runtime=dataclasses.replace(cfg.runtime, log_dir="",
                                                               sampler=args.sampler or cfg.runtime.sampler))
    folder = resolve_capture(args.capture)
    st, res = _session(cfg, folder, args.repeat)
    tick = st["tick"]
    out: dict[str, Any] = {
        "sampler": cfg.runtime.sampler, "candidates_k": cfg.candidates.k if cfg.candidates.enabled else 1,
        "capture": folder.name, "seconds_streamed": sum(r.hops for r in res.streams) * 128 / 16000,
        "plans": res.summary["plans"], "holds": sum(1 for _, m in res.messages if m["type"] == "hold"),
        "tick_mean_ms": tick["mean_ms"], "tick_p95_ms": tick["p95_ms"], "tick_max_ms": tick["max_ms"],
        "ticks": tick["count"],
        "tick_between_plans_p95_ms": st.get("tick_between_plans", {}).get("p95_ms"),
        "replan_p95_ms": st.get("replan", {}).get("p95_ms"),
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
    if cfg.runtime.sampler == "onestep":
        out["goal_onestep_tick_p95_ms"] = GOAL_ONESTEP_P95_MS
        out["goal_onestep_rss_mb"] = GOAL_ONESTEP_RSS_MB
        out["meets_onestep_goals"] = bool(tick["p95_ms"] <= GOAL_ONESTEP_P95_MS and out["peak_rss_mb"] <= GOAL_ONESTEP_RSS_MB)
    if args.reference_sampler:
        ref_cfg = dataclasses.replace(cfg, runtime=dataclasses.replace(cfg.runtime, sampler=args.reference_sampler))
        ref, ref_res = _session(ref_cfg, folder, args.repeat)
        out["reference_sampler"] = args.reference_sampler
        out["reference_tick_p95_ms"] = ref["tick"]["p95_ms"]
        out["reference_plan_mean_ms"] = ref.get("plan", {}).get("mean_ms")
        out["reference_plans"] = ref_res.summary["plans"]
        out["tick_p95_reference_over_this"] = ref["tick"]["p95_ms"] / tick["p95_ms"]
    if args.foxglove:
        out.update(_foxglove(cfg, folder, args.repeat, tick["p95_ms"]))
        again, _ = _session(cfg, folder, args.repeat)  # the baseline once more: how far two plain runs differ here
        out["baseline_again_tick_p95_ms"] = again["tick"]["p95_ms"]
        out["baseline_again_tick_between_plans_p95_ms"] = again.get("tick_between_plans", {}).get("p95_ms")
        out["baseline_p95_spread_ms"] = abs(again["tick"]["p95_ms"] - tick["p95_ms"])
    return out
