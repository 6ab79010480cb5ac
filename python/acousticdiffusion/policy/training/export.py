"""Export a trained policy to ONNX (encoders graph + denoiser graph) and check parity with torch."""

from __future__ import annotations

import logging
import os
import warnings
from pathlib import Path

import numpy as np
import torch

from acousticdiffusion import atomic
from acousticdiffusion.policy.training.network import DenoiserGraph, EncoderGraph, PolicyNet
from acousticdiffusion.policy.onnx_runtime import (
    DENOISER_FILE,
    ENCODER_FILE,
    META_FILE,
    MODEL_FORMAT,
    WEIGHTS_FILE,
    OnnxPolicy,
)

log = logging.getLogger(__name__)


def example_inputs(net: PolicyNet, batch: int = 1, seed: int = 0) -> dict[str, torch.Tensor]:
    c = net.cfg
    g = torch.Generator().manual_seed(seed)
    doa = torch.randn(batch, c.doa_history, c.doa_slots, c.doa_features, generator=g)
    doa[..., -1] = (doa[..., -1] > 0).float()
    return {
        "bev": torch.randn(batch, c.bev_channels, c.bev_size, c.bev_size, generator=g),
        "doa": doa,
        "ego": torch.randn(batch, c.ego_dim, generator=g),
        "latent": torch.randn(batch, c.latent_dim, generator=g),
    }


def export_onnx(net: PolicyNet, stats_dict: dict, out: str | Path, meta: dict, opset: int = 17) -> dict:
    """Write encoder.onnx, denoiser.onnx and policy.json into ``out``; returns the parity report."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    net = net.eval()
    ins = example_inputs(net, batch=2)
    enc, den = EncoderGraph(net), DenoiserGraph(net)
    with torch.no_grad():
        cond, _ = enc(**ins)
    sample = torch.randn(2, net.cfg.horizon, net.cfg.action_dim)
    timestep = torch.tensor([7], dtype=torch.int64)
    # The TorchScript exporter (dynamo=False) handles these networks without onnxscript and keeps the
    # weights inside the .onnx file (DESIGN.md section 10); silence its deprecation notice.
    warnings.filterwarnings("ignore", category=DeprecationWarning, module=r"torch\.onnx.*")
    warnings.filterwarnings("ignore", message=".*legacy TorchScript-based ONNX export.*")
    warnings.filterwarnings("ignore", message=".*batch_size other than 1.*GRU.*")  # h0 is zeros: any batch works
    with atomic.atomic_path(out / ENCODER_FILE) as tmp:
        torch.onnx.export(enc, tuple(ins.values()), str(tmp), input_names=list(ins), output_names=["cond", "source"],
                          dynamic_axes={k: {0: "batch"} for k in (*ins, "cond", "source")}, opset_version=opset,
                          dynamo=False)
    with atomic.atomic_path(out / DENOISER_FILE) as tmp:
        torch.onnx.export(den, (sample, timestep, cond), str(tmp), input_names=["sample", "timestep", "cond"],
                          output_names=["output"], dynamic_axes={k: {0: "batch"} for k in ("sample", "cond", "output")},
                          opset_version=opset, dynamo=False)
    from safetensors.torch import save_file

    with atomic.atomic_path(out / WEIGHTS_FILE) as tmp:
        save_file({k: v.detach().cpu().contiguous() for k, v in net.state_dict().items()}, str(tmp))
        os.chmod(tmp, 0o644)  # save_file recreates the file with the temp file's private mode
    full_meta = {"format": MODEL_FORMAT, "policy": net.cfg.to_dict(), "stats": stats_dict, **meta}
    atomic.write_json(out / META_FILE, full_meta)
    report = parity(net, out)
    log.info("exported policy to %s (max |onnx - torch|: %s)", out, report)
    return report


def parity(net: PolicyNet, folder: str | Path, seed: int = 1) -> dict[str, float]:
    """Max absolute difference between torch and onnxruntime on random inputs."""
    pol = OnnxPolicy(folder)
    ins = example_inputs(net, batch=3, seed=seed)
    with torch.no_grad():
        cond_t, src_t = EncoderGraph(net)(**ins)
        sample = torch.randn(3, net.cfg.horizon, net.cfg.action_dim, generator=torch.Generator().manual_seed(seed))
        out_t = DenoiserGraph(net)(sample, torch.tensor([42]), cond_t)
    cond_o, src_o = pol.condition(*(v.numpy() for v in ins.values()))
    out_o = pol.denoise(sample.numpy(), np.array([42], dtype=np.int64), cond_t.numpy())
    return {
        "cond": float(np.abs(cond_o - cond_t.numpy()).max()),
        "source": float(np.abs(src_o - src_t.numpy()).max()),
        "denoiser": float(np.abs(out_o - out_t.numpy()).max()),
    }
