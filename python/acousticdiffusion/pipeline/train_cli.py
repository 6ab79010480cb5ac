"""``acousticdiffusion train``: train the policy on a synthesized dataset (resumable, torchrun-able).

Single process:  acousticdiffusion train --data data/train --val data/val --out runs/policy
Data parallel:   torchrun --nproc_per_node=2 -m acousticdiffusion.cli train ...   (gloo on CPU)
"""

from __future__ import annotations

import argparse
import dataclasses
import logging

from acousticdiffusion.pipeline.run_args import add_run_arguments

log = logging.getLogger(__name__)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_run_arguments(parser, config_help="TOML with [policy] and [train] tables",
                      table="train", val_help="validation split folder (periodic metrics)",
                      out_help="run folder: checkpoints/, exported model")
    parser.add_argument("--batch-size", type=int, help="override train.batch_size")
    parser.add_argument("--prediction", choices=("epsilon", "sample"), help="override policy.prediction")
    parser.add_argument("--seed", type=int, help="override train.seed")
    parser.add_argument("--resume", action="store_true", help="continue from the latest checkpoint in --out")


def run(args: argparse.Namespace) -> int:
    from acousticdiffusion.pipeline import train_policy
    from acousticdiffusion.policy.config import PolicyConfig
    from acousticdiffusion.policy.training.train import TrainConfig

    pcfg = PolicyConfig.from_toml(args.config) if args.config else PolicyConfig()
    tcfg = TrainConfig.from_toml(args.config) if args.config else TrainConfig()
    if args.prediction:
        pcfg = dataclasses.replace(pcfg, prediction=args.prediction)
    overrides = {k: v for k, v in (("steps", args.steps), ("batch_size", args.batch_size), ("seed", args.seed)) if v is not None}
    tcfg = dataclasses.replace(tcfg, **overrides)
    res = train_policy(args.data, args.out, val=args.val, policy=pcfg, train=tcfg, resume=args.resume,
                       progress=not args.no_progress)
    if res.history:
        log.info("final: %s", res.history[-1])
    print(f"trained to step {res.step}; checkpoint {res.checkpoint}")
    return 0
