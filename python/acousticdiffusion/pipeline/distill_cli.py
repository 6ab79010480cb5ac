"""``acousticdiffusion distill``: the one-step student of an exported policy (resumable).

    acousticdiffusion distill --teacher policy --data runs/data/train12k --val runs/data/val \
        --out runs/distill --into python/acousticdiffusion/models/policy

``--into`` attaches the finished student to that copy of the teacher (``onestep.onnx``, listed in its
``policy.json``); without it, run the command again with ``--into`` (the finished run is reused).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import logging
from pathlib import Path

from acousticdiffusion.pipeline.run_args import add_run_arguments

log = logging.getLogger(__name__)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--teacher", default="policy", help="exported policy folder or shipped model name (default: policy)")
    add_run_arguments(parser, config_help="TOML with a [distill] table (acousticdiffusion config distill)",
                      table="distill", val_help="validation split folder (student-vs-teacher metrics)",
                      out_help="run folder: teacher draws, checkpoints")
    parser.add_argument("--into", type=Path, help="attach the finished student to this teacher folder")


def run(args: argparse.Namespace) -> int:
    from acousticdiffusion.pipeline import attach_onestep, distill_policy
    from acousticdiffusion.policy.training.distill import DistillConfig
    from acousticdiffusion.tomlconfig import ConfigError

    try:
        dcfg = DistillConfig.from_toml(args.config) if args.config else DistillConfig()
        if args.steps is not None:
            dcfg = dataclasses.replace(dcfg, steps=args.steps)
        res = distill_policy(args.teacher, args.data, args.out, val=args.val, config=dcfg,
                             progress=not args.no_progress)
        if res.history:
            log.info("final: %s", res.history[-1])
        report = {"step": res.step, "checkpoint": str(res.checkpoint)}
        if args.into is not None:
            report["attached"] = attach_onestep(args.out, args.into)
    except (ConfigError, FileNotFoundError, ValueError) as exc:
        log.error("%s", exc)
        return 2
    print(json.dumps(report))
    return 0
