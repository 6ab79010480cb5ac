"""Policy replan latency: encoders + 16 DDIM steps + heading alignment, onnxruntime vs torch eager.

Uses the exported model ``--model`` (a folder or a shipped model name, default the shipped ``policy``);
``--model random`` times a random-weight policy of the default size exported to a temporary folder:
the cost of a replan does not depend on the weights.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from acousticdiffusion.bench.timing import machine, summary_ms, time_calls


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--model", default="policy", help="exported policy folder, shipped model name, or `random`")
    parser.add_argument("--replans", type=int, default=50, help="timed replans per backend")
    parser.add_argument("--threads", type=int, default=2, help="intra-op threads (onnxruntime and torch)")


def run(args: argparse.Namespace) -> dict[str, Any]:
    import torch

    from acousticdiffusion.policy.align import align_heading
    from acousticdiffusion.policy.config import PolicyConfig
    from acousticdiffusion.policy.data import Stats
    from acousticdiffusion.policy.training.export import example_inputs, export_onnx
    from acousticdiffusion.policy.training.network import PolicyNet
    from acousticdiffusion.policy.normalize import RangeNormalizer
    from acousticdiffusion.policy.onnx_runtime import WEIGHTS_FILE, OnnxPolicy
    from acousticdiffusion.policy.sampler import sample_paths
    from acousticdiffusion.policy.training.torch_backend import TorchBackend
    from acousticdiffusion.resources import resolve_model

    torch.set_num_threads(args.threads)
    tmp = None
    if args.model != "random":
        from safetensors.torch import load_file

        folder, weights = resolve_model(args.model, "--model"), "shipped"
        pol = OnnxPolicy(folder, threads=args.threads)
        cfg, stats = pol.cfg, pol.stats
        net = PolicyNet(cfg).eval()
        net.load_state_dict(load_file(str(folder / WEIGHTS_FILE)))
    else:
        tmp = tempfile.TemporaryDirectory()
        folder, weights = Path(tmp.name), "random"
        cfg = PolicyConfig()
        torch.manual_seed(0)
        net = PolicyNet(cfg).eval()
        stats = Stats(RangeNormalizer((-1.0, -3.0), (3.0, 3.0)), (0.0,) * cfg.ego_dim, (1.0,) * cfg.ego_dim)
        export_onnx(net, stats.to_dict(), folder, {"recognizer_backend": "embedded", "layout_version": "bench"})
        pol = OnnxPolicy(folder, threads=args.threads)
    ins = {k: v.numpy() for k, v in example_inputs(net, batch=1).items()}
    bearings, attraction = np.array([0.4, -1.2]), np.array([0.9, 0.3])

    def replan(backend: Any) -> Any:
        rng = np.random.default_rng(0)

        def once(_: int) -> None:
            paths, _src = sample_paths(backend, cfg, stats, ins["bev"], ins["doa"], ins["ego"], ins["latent"], rng)
            align_heading(paths[0], bearings, attraction)

        return once

    onnx_s = time_calls(replan(pol), args.replans, warmup=3)
    # where the time goes (onnxruntime)
    t0 = time.perf_counter()
    for _ in range(20):
        cond, _ = pol.condition(ins["bev"], ins["doa"], ins["ego"], ins["latent"])
    enc_ms = (time.perf_counter() - t0) / 20 * 1e3
    x = np.zeros((1, cfg.horizon, cfg.action_dim), np.float32)
    t0 = time.perf_counter()
    for _ in range(50):
        pol.denoise(x, np.array([10], np.int64), cond)
    den_ms = (time.perf_counter() - t0) / 50 * 1e3
    out: dict[str, Any] = {"weights": weights, "threads": args.threads, "ddim_steps": cfg.inference_steps,
                           "replans": args.replans}
    out.update(summary_ms(onnx_s))
    torch_s = time_calls(replan(TorchBackend(net)), max(5, args.replans // 2), warmup=2)
    out.update(summary_ms(torch_s, "torch_"))
    out["speedup_vs_torch"] = round(float(np.median(torch_s) / np.median(onnx_s)), 2)
    out["encoder_ms"] = round(enc_ms, 3)
    out["denoiser_call_ms"] = round(den_ms, 3)
    out["denoiser_share"] = round(cfg.inference_steps * den_ms / max(out["mean_ms"], 1e-9), 3)
    out["cpu"] = machine()
    if tmp is not None:
        tmp.cleanup()
    return out
