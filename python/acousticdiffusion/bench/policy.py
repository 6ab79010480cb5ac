"""Policy replan latency, both samplers in the same run: encoders + sampling + heading alignment of K
candidates, as the runtime's candidate planner draws them, with DDIM-16 (the teacher) and with the
distilled one-step student; their ratio, and the paper's Jetson figures beside them. Also DDIM-16 with
one draw on onnxruntime against torch eager.

Uses the exported model ``--model`` (a folder or a shipped model name, default the shipped ``policy``,
which carries its one-step student); ``--model random`` times a random-weight policy and student of the
default sizes exported to a temporary folder: the cost of a replan does not depend on the weights.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from acousticdiffusion.bench.timing import machine, summary_ms, time_calls

PAPER_JETSON_MS = {"mean_ms": 6.07, "p95_ms": 12.67}
"""The paper's replan latency on a Jetson GPU (issue 15's bars for the one-step sampler on a CPU)."""
SPEEDUP_BAR = 12.0


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--model", default="policy", help="exported policy folder, shipped model name, or `random`")
    parser.add_argument("--replans", type=int, default=50, help="timed replans per backend")
    parser.add_argument("--threads", type=int, default=None,
                        help="intra-op threads (onnxruntime and torch; default: the runtime's [runtime] policy_threads)")
    parser.add_argument("--k", type=int, default=None, help="candidates per replan (default: the runtime's [candidates] k)")


def run(args: argparse.Namespace) -> dict[str, Any]:
    import torch

    from acousticdiffusion.policy.align import align_heading
    from acousticdiffusion.policy.config import PolicyConfig
    from acousticdiffusion.policy.data import Stats
    from acousticdiffusion.policy.normalize import RangeNormalizer
    from acousticdiffusion.policy.onnx_runtime import WEIGHTS_FILE, OnnxPolicy
    from acousticdiffusion.policy.sampler import ONESTEP, sample_candidates, sample_paths
    from acousticdiffusion.policy.training.distill import build_student, write_student
    from acousticdiffusion.policy.training.export import example_inputs, export_onnx
    from acousticdiffusion.policy.training.network import PolicyNet
    from acousticdiffusion.policy.training.torch_backend import TorchBackend
    from acousticdiffusion.resources import resolve_model
    from acousticdiffusion.runtime.config import RuntimeConfig
    from acousticdiffusion.runtime.planner import TimedBackend

    defaults = RuntimeConfig()
    threads = args.threads or defaults.runtime.policy_threads
    k = args.k or defaults.candidates.k
    torch.set_num_threads(threads)
    tmp = None
    if args.model != "random":
        from safetensors.torch import load_file

        folder, weights = resolve_model(args.model, "--model"), "shipped"
        if not (folder / WEIGHTS_FILE).exists():
            raise FileNotFoundError(f"`--model` = {args.model!r}: {folder} has no torch weights ({WEIGHTS_FILE}; only the "
                                    f"shipped `policy` carries them), and this benchmark times torch beside onnxruntime: "
                                    f"give `policy` or a run's export folder (acousticdiffusion export)")
        teacher = OnnxPolicy(folder, threads=threads)
        cfg, stats = teacher.cfg, teacher.stats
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
        from acousticdiffusion.policy.training.distill import DistillConfig

        write_student(build_student(cfg, DistillConfig()), cfg, folder, {"method": "random weights"})
        teacher = OnnxPolicy(folder, threads=threads)
    if ONESTEP not in teacher.samplers():
        raise ValueError(f"`--model` = {args.model!r} has no one-step student (samplers: {sorted(teacher.samplers())}); "
                         f"attach one with `acousticdiffusion distill --into`")
    ins = {k_: v.numpy() for k_, v in example_inputs(net, batch=1).items()}
    bearings, attraction = np.array([0.4, -1.2]), np.array([0.9, 0.3])
    ddim = f"ddim{cfg.inference_steps}"
    out: dict[str, Any] = {"weights": weights, "threads": threads, "k": k, "replans": args.replans,
                           "cpu": machine(), "samplers": {}}
    for name in (ddim, ONESTEP):
        pol = OnnxPolicy(folder, threads=threads, sampler=name)
        timed = TimedBackend(pol)

        def replan(_: int, pol: Any = pol, timed: Any = timed, rng: Any = np.random.default_rng(0)) -> None:
            paths, _src = sample_candidates(timed, cfg, stats, ins["bev"], ins["doa"], ins["ego"], ins["latent"], k, rng,
                                            sampler=pol.sampler)
            for i in range(k):
                align_heading(paths[i], bearings, attraction)

        samples = time_calls(replan, args.replans, warmup=3)
        timed.encoder_s = timed.denoiser_s = 0.0
        n = max(5, args.replans // 5)
        for i in range(n):
            replan(i)
        out["samplers"][name] = {**summary_ms(samples), "network_calls": pol.sampler.steps,
                                 "encoder_ms": round(timed.encoder_s / n * 1e3, 3),
                                 "network_ms": round(timed.denoiser_s / n * 1e3, 3)}
    fast, slow = out["samplers"][ONESTEP], out["samplers"][ddim]
    out["speedup_onestep_vs_ddim"] = round(slow["mean_ms"] / max(fast["mean_ms"], 1e-9), 2)
    out["paper_jetson"] = PAPER_JETSON_MS
    out["bars"] = {f"speedup >= {SPEEDUP_BAR:g}x": out["speedup_onestep_vs_ddim"] >= SPEEDUP_BAR,
                   f"mean <= {PAPER_JETSON_MS['mean_ms']} ms": fast["mean_ms"] <= PAPER_JETSON_MS["mean_ms"],
                   f"p95 <= {PAPER_JETSON_MS['p95_ms']} ms": fast["p95_ms"] <= PAPER_JETSON_MS["p95_ms"]}
    # one draw, DDIM: onnxruntime against torch eager (the shared numpy sampler on both)
    pol = OnnxPolicy(folder, threads=threads)

    def one_draw(backend: Any) -> Any:
        rng = np.random.default_rng(0)

        def once(_: int) -> None:
            paths, _src = sample_paths(backend, cfg, stats, ins["bev"], ins["doa"], ins["ego"], ins["latent"], rng)
            align_heading(paths[0], bearings, attraction)

        return once

    onnx_s = time_calls(one_draw(pol), max(5, args.replans // 2), warmup=2)
    torch_s = time_calls(one_draw(TorchBackend(net)), max(5, args.replans // 4), warmup=2)
    t0 = time.perf_counter()
    cond, _ = pol.condition(ins["bev"], ins["doa"], ins["ego"], ins["latent"])
    x = np.zeros((1, cfg.horizon, cfg.action_dim), np.float32)
    for _ in range(20):
        pol.denoise(x, np.array([10], np.int64), cond)
    out[f"{ddim}_k1"] = {**summary_ms(onnx_s), **summary_ms(torch_s, "torch_"),
                         "speedup_vs_torch": round(float(np.median(torch_s) / np.median(onnx_s)), 2),
                         "denoiser_call_ms": round((time.perf_counter() - t0) / 20 * 1e3, 3)}
    if tmp is not None:
        tmp.cleanup()
    return out
