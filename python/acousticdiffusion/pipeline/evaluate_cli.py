"""``acousticdiffusion evaluate-policy``: the paper's offline Tables II and III for exported policies.

Samples every validation window with three seeds through the ONNX runtime path (no ODAS steering,
as in the paper's ablations) and writes ``results.json`` and a markdown report with the paper's
values beside ours.
"""

from __future__ import annotations

import argparse
import json
import logging
from pathlib import Path

from acousticdiffusion.policy.report import report

log = logging.getLogger(__name__)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--model", type=Path, action="append", required=True,
                        help="exported policy folder; give it twice to compare epsilon and x0 models")
    parser.add_argument("--val", type=Path, required=True, help="validation split (acousticdiffusion synth --split val)")
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2], help="sampling seeds (default 0 1 2)")
    parser.add_argument("--out", type=Path, required=True, help="folder for results.json and results.md")
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--sampler", default=None, help="ddimN or onestep (default: each model's own DDIM)")


def run(args: argparse.Namespace) -> int:
    from acousticdiffusion import atomic
    from acousticdiffusion.pipeline import evaluate_policy

    try:
        results = evaluate_policy(args.model, args.val, args.seeds, args.threads, sampler=args.sampler)
    except ValueError as exc:  # a bad --sampler, or a model without that sampler
        log.error("%s", exc)
        return 2
    atomic.write_json(args.out / "results.json", results)
    command = "acousticdiffusion evaluate-policy " + " ".join(
        [f"--model {m}" for m in args.model] + [f"--val {args.val}", "--seeds " + " ".join(map(str, args.seeds)),
                                                f"--out {args.out}"] + ([f"--sampler {args.sampler}"] if args.sampler else []))
    atomic.write_text(args.out / "results.md", report(results, args.val, args.seeds, command))
    print(json.dumps({name: {k: m["table3"][k] for k in ("bearing_error_deg", "within_30deg_pct")}
                      for name, m in results["models"].items()}))
    return 0
