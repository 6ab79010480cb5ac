"""``acousticdiffusion export``: ONNX graphs of a trained policy for the torch-free runtime."""

from __future__ import annotations

import argparse
import json
from pathlib import Path


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--run", type=Path, required=True, help="training run folder (or a checkpoint folder)")
    parser.add_argument("--out", type=Path, default=Path("models/policy"), help="output folder (default models/policy)")
    parser.add_argument("--weights", choices=("ema", "model"), default="ema")


def run(args: argparse.Namespace) -> int:
    from acousticdiffusion.policy.export import export_onnx
    from acousticdiffusion.policy.train import latest_checkpoint, load_weights

    ckpt = args.run if (args.run / "state.json").exists() else latest_checkpoint(args.run)
    if ckpt is None:
        raise SystemExit(f"no checkpoint in {args.run}")
    net, _cfg, stats, state = load_weights(ckpt, args.weights)
    meta = {k: state.get(k) for k in ("recognizer_backend", "layout_version", "train_data")}
    meta.update({"step": state["step"], "weights": args.weights, "history": state.get("history", [])[-1:]})
    report = export_onnx(net, stats.to_dict(), args.out, meta)
    print(json.dumps({"exported": str(args.out), "step": state["step"], "max_abs_diff_vs_torch": report}))
    return 0
