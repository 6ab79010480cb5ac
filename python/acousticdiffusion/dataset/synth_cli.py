"""``acousticdiffusion synth``: make a train or val split of training windows (docs/dataset.md)."""

from __future__ import annotations

import argparse
import json
from pathlib import Path


def _shard(text: str) -> tuple[int, int]:
    try:
        i, n = (int(v) for v in text.split("/"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"--shard must look like i/n (e.g. 0/4), got {text!r}") from None
    return i, n


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--out", type=Path, required=True, help="output folder of the split")
    parser.add_argument("--windows", type=int, default=None, help="number of windows (val: exactly 414, the default)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--split", choices=("train", "val"), default="train")
    parser.add_argument("--shard", type=_shard, default=(0, 1), help="i/n: make only shards j with j %% n == i")
    parser.add_argument("--workers", type=int, default=1, help="worker processes")
    parser.add_argument("--config", type=Path, default=None, help="synthesis TOML (default configs/synth.toml)")
    parser.add_argument("--no-progress", action="store_true")


def run(args: argparse.Namespace) -> int:
    from acousticdiffusion.dataset.config import SynthConfig, default_config_path
    from acousticdiffusion.dataset.shards import generate

    path = args.config or default_config_path()
    cfg = SynthConfig.from_toml(path) if path.is_file() else SynthConfig()
    result = generate(cfg, args.out, args.split, args.seed, args.windows, args.shard, args.workers, not args.no_progress)
    print(json.dumps(result))
    return 0
