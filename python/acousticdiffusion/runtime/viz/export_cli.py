"""``acousticdiffusion export-mcap RUN_DIR``: an existing run log as MCAP, for Foxglove.

The run log holds every input the core consumed, so the export replays it through a fresh core built
from the run's own config with the Foxglove sink as its observer (``replay_run_log``): the MCAP has
every channel of a live ``--mcap`` recording (belief grids included, which the run log does not
store), on the run's ODAS time base, and the export checks that every recorded path came out again
bit for bit (exit 1 and a warning in the MCAP's metadata if not). The plan channel's ``stages_ms`` are
the latencies the live run measured (from ``plans.jsonl``), not the replay's. Written atomically: a
``.partial`` file renamed when complete; an existing MCAP is kept unless ``--force``.
"""

from __future__ import annotations

import argparse
import json
import logging
import os
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

log = logging.getLogger(__name__)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("run_dir", type=Path, help="run log folder (inputs.jsonl, plans.jsonl, meta.json: `acousticdiffusion run`)")
    parser.add_argument("--out", type=Path, default=None, help="MCAP file (default RUN_DIR/run.mcap)")
    parser.add_argument("--force", action="store_true", help="replace an existing MCAP file")


def export_run_log(run_dir: Path, out: Path, truth: Callable[[float], float | None] | None = None,
                   force: bool = False, replay_out: Path | None = None) -> dict[str, Any]:
    """Replay ``run_dir`` into the MCAP file ``out``; ``truth``: t -> the caller's true bearing
    (robot frame) where known (the demo's simulated scene); ``replay_out``: keep the replay's own
    outputs (plans, last belief) there. Returns the replay's summary."""
    from acousticdiffusion.runtime.replay_cli import replay_run_log
    from acousticdiffusion.runtime.runlog import is_run_log, read_plans
    from acousticdiffusion.runtime.viz.options import require_viz

    if not is_run_log(run_dir):
        raise FileNotFoundError(f"{run_dir} is not a run log (no inputs.jsonl)")
    if out.exists() and not force:
        raise FileExistsError(f"{out} exists (give --force to replace it, or --out another file)")
    require_viz()
    from acousticdiffusion.runtime.viz.sink import FoxgloveSink

    partial = out.with_name(out.name + ".partial")
    partial.unlink(missing_ok=True)
    sink = FoxgloveSink(truth=truth)
    sink.recorded = read_plans(run_dir)  # the plan channel carries the latency measured live
    try:
        meta = json.loads((run_dir / "meta.json").read_text()) if (run_dir / "meta.json").is_file() else {}
        sink.record(partial, {"source": "export-mcap", "run_log": str(run_dir), "started": str(meta.get("started", "")),
                              "policy": str(meta.get("policy", "")), "format": str(meta.get("format", ""))})
        with tempfile.TemporaryDirectory() as tmp:
            summary = replay_run_log(run_dir, replay_out or Path(tmp), observer=sink)
        if not summary["identical"]:
            sink.writer.write_metadata("warning", {"replay": "the replayed plans differ from the recorded ones: "
                                                             f"first mismatch at plan {summary['first_mismatch']}"})
    finally:
        sink.close()
    os.replace(partial, out)
    return {**summary, "mcap": str(out)}


def run(args: argparse.Namespace) -> int:
    out = args.out or args.run_dir / "run.mcap"
    try:
        summary = export_run_log(args.run_dir, out, force=args.force)
    except (FileNotFoundError, FileExistsError, ValueError) as exc:
        log.error("%s", exc)
        return 2
    print(json.dumps(summary, indent=1))
    if not summary["identical"]:
        log.warning("%s: the replay did not reproduce the recorded plans (first mismatch: plan %s); the MCAP shows the "
                    "replay", args.run_dir, summary["first_mismatch"])
        return 1
    return 0
