"""The exported policy run by onnxruntime only (no torch): what the robot runtime loads."""

from __future__ import annotations

import copy
import json
import logging
from pathlib import Path


from acousticdiffusion.errors import PolicyMismatchError
from acousticdiffusion.onnx_session import cpu_session
from acousticdiffusion.policy.config import PolicyConfig
from acousticdiffusion.policy.data import Stats
from acousticdiffusion.policy.sampler import ONESTEP, SamplerSpec
from acousticdiffusion.windows.layout import model_layout_ok

log = logging.getLogger(__name__)

MODEL_FORMAT = "acousticdiffusion-policy-onnx/1"
ENCODER_FILE, DENOISER_FILE, META_FILE = "encoder.onnx", "denoiser.onnx", "policy.json"
WEIGHTS_FILE = "weights.safetensors"
"""The exported weights for torch users (benchmarks, fine-tuning); the runtime never reads them."""
ONESTEP_FILE, ONESTEP_WEIGHTS_FILE = "onestep.onnx", "onestep.safetensors"
"""The distilled one-step student attached to a teacher (``acousticdiffusion distill``): its graph
(sample, cond) -> x0 and its torch weights; ``policy.json`` lists it under ``samplers``."""


class OnnxPolicy:
    """Encoders + denoiser graphs (+ the one-step student where one is attached); implements the
    ``sampler.Backend`` interface. ``sampler`` (``ddimN`` or ``onestep``; default the model's own DDIM
    steps) is how the planners and ``evaluate`` draw from it."""

    def __init__(self, folder: str | Path, threads: int = 2, expect: dict | None = None,
                 sampler: str | None = None) -> None:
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
        self.folder = folder
        self.threads = threads
        self.encoder = cpu_session(folder / ENCODER_FILE, threads)
        self.denoiser = cpu_session(folder / DENOISER_FILE, threads)
        self._use(sampler)

    def _use(self, sampler: str | None) -> None:
        self.sampler = SamplerSpec.parse(sampler, "sampler", self.cfg.train_timesteps) if sampler is not None \
            else SamplerSpec.ddim(self.cfg.inference_steps)
        self.student = None
        if self.sampler.onestep:
            entry = self.samplers().get(ONESTEP)
            if entry is None:
                raise PolicyMismatchError(f"{self.folder}: sampler = 'onestep', but no one-step student is attached to "
                                          f"this policy (its samplers: {sorted(self.samplers())}); use sampler = "
                                          f"'ddim{self.cfg.inference_steps}', or distill one: acousticdiffusion distill "
                                          f"--teacher {self.folder} ...")
            self.student = cpu_session(self.folder / entry.get("file", ONESTEP_FILE), self.threads)

    def with_sampler(self, sampler: str | None) -> OnnxPolicy:
        """The same policy drawing with another sampler, sharing this one's encoder and denoiser sessions
        (one copy of the graphs in memory; ``None``: the model's own DDIM)."""
        other = copy.copy(self)
        other._use(sampler)
        return other

    def samplers(self) -> dict[str, dict]:
        """The samplers this folder can run: its DDIM (always) and the attached students by name."""
        out: dict[str, dict] = {f"ddim{self.cfg.inference_steps}": {}}
        out.update(self.meta.get("samplers") or {})
        return out

    def onestep(self, sample, cond):  # type: ignore[no-untyped-def]
        if self.student is None:
            raise PolicyMismatchError(f"{self.folder}: loaded with sampler = {self.sampler.name!r}, not 'onestep'")
        return self.student.run(None, {"sample": sample, "cond": cond})[0]

    def condition(self, bev, doa, ego, latent):  # type: ignore[no-untyped-def]
        cond, source = self.encoder.run(None, {"bev": bev, "doa": doa, "ego": ego, "latent": latent})
        return cond, source

    def denoise(self, sample, timestep, cond):  # type: ignore[no-untyped-def]
        return self.denoiser.run(None, {"sample": sample, "timestep": timestep, "cond": cond})[0]
