"""The exported policy run by onnxruntime only (no torch): what the robot runtime loads."""

from __future__ import annotations

import json
import logging
from pathlib import Path


from acousticdiffusion.errors import PolicyMismatchError
from acousticdiffusion.onnx_session import cpu_session
from acousticdiffusion.policy.config import PolicyConfig
from acousticdiffusion.policy.data import Stats
from acousticdiffusion.windows.layout import model_layout_ok

log = logging.getLogger(__name__)

MODEL_FORMAT = "acousticdiffusion-policy-onnx/1"
ENCODER_FILE, DENOISER_FILE, META_FILE = "encoder.onnx", "denoiser.onnx", "policy.json"
WEIGHTS_FILE = "weights.safetensors"
"""The exported weights for torch users (benchmarks, fine-tuning); the runtime never reads them."""


class OnnxPolicy:
    """Encoders + denoiser graphs; implements the ``sampler.Backend`` interface."""

    def __init__(self, folder: str | Path, threads: int = 2, expect: dict | None = None) -> None:
        folder = Path(folder)
        meta_path = folder / META_FILE
        if not meta_path.exists():
            raise FileNotFoundError(f"no exported policy in {folder} (missing {META_FILE}); run `acousticdiffusion export`")
        self.meta = json.loads(meta_path.read_text())
        if self.meta.get("format") != MODEL_FORMAT:
            raise PolicyMismatchError(f"{meta_path}: format {self.meta.get('format')!r}, expected {MODEL_FORMAT!r}")
        self.cfg = PolicyConfig.from_dict(self.meta["policy"])
        self.reads_occupancy = self.cfg.occupancy
        for key, want in (expect or {}).items():
            got = self.meta.get(key)
            if key == "layout_version" and model_layout_ok(got, want):
                continue
            if got != want:
                raise PolicyMismatchError(f"{meta_path}: the policy was trained with {key} = {got!r}, "
                                          f"but this runtime uses {want!r}")
        self.stats = Stats.from_dict(self.meta["stats"])
        self.encoder = cpu_session(folder / ENCODER_FILE, threads)
        self.denoiser = cpu_session(folder / DENOISER_FILE, threads)

    def condition(self, bev, doa, ego, latent):  # type: ignore[no-untyped-def]
        cond, source = self.encoder.run(None, {"bev": bev, "doa": doa, "ego": ego, "latent": latent})
        return cond, source

    def denoise(self, sample, timestep, cond):  # type: ignore[no-untyped-def]
        return self.denoiser.run(None, {"sample": sample, "timestep": timestep, "cond": cond})[0]
