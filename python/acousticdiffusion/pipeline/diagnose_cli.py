"""``acousticdiffusion diagnose-policy``: where an exported policy's end-point bearing error comes from
(``policy.diagnose``), printed as JSON and optionally written to a file."""

from __future__ import annotations

import argparse
import json
import logging
from pathlib import Path

log = logging.getLogger(__name__)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--model", default="policy", help="exported policy folder or shipped model name (default `policy`)")
    parser.add_argument("--val", type=Path, required=True, help="a split with caller windows (e.g. runs/data/val)")
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2, 3], help="sampling seeds (at least two)")
    parser.add_argument("--out", type=Path, default=None, help="also write the JSON here")
    parser.add_argument("--threads", type=int, default=2)


def run(args: argparse.Namespace) -> int:
    from acousticdiffusion import atomic
    from acousticdiffusion.dataset.shards import load_dataset
    from acousticdiffusion.policy.diagnose import diagnose
    from acousticdiffusion.policy.onnx_runtime import OnnxPolicy
    from acousticdiffusion.resources import resolve_model

    try:
        manifest, windows = load_dataset(args.val)
        pol = OnnxPolicy(resolve_model(args.model, "--model"), threads=args.threads, expect={"layout_version": manifest["layout_version"]})
        out = {"model": str(args.model), "val": str(args.val), **diagnose(pol, pol.cfg, pol.stats, windows, args.seeds)}
    except (FileNotFoundError, ValueError) as exc:
        log.error("%s", exc)
        return 2
    if args.out is not None:
        atomic.write_json(args.out, out)
    print(json.dumps(out, indent=1))
    return 0
