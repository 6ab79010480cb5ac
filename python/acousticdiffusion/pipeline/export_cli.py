"""``acousticdiffusion export``: ONNX graphs of a trained policy for the torch-free runtime."""

from __future__ import annotations

import argparse
import json
import logging
from pathlib import Path

log = logging.getLogger(__name__)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--run", type=Path, required=True, help="training run folder (or a checkpoint folder)")
    parser.add_argument("--out", type=Path, required=True,
                        help="output folder (python/acousticdiffusion/models/policy in a checkout replaces the shipped model)")
    parser.add_argument("--weights", choices=("ema", "model"), default="ema")


def run(args: argparse.Namespace) -> int:
    from acousticdiffusion.pipeline import export_policy

    try:
        exp = export_policy(args.run, args.out, args.weights)
    except FileNotFoundError as exc:
        log.error("%s", exc)
        return 2
    print(json.dumps({"exported": str(exp.folder), "step": exp.step, "max_abs_diff_vs_torch": exp.parity}))
    return 0
