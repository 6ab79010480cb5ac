"""Sampling trajectories from a policy backend (onnxruntime, or torch in training) with the numpy DDIM sampler.

A backend exposes ``condition(bev, doa, ego, latent) -> (cond, source)`` and
``denoise(sample, timestep, cond) -> output`` on float32 numpy arrays; everything else (input
normalization, DDIM, unnormalization) is shared, so the torch and ONNX paths cannot drift apart. The
torch backend is ``policy.training.torch_backend.TorchBackend``.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np
import numpy.typing as npt

from acousticdiffusion.policy.config import PolicyConfig
from acousticdiffusion.policy.data import Stats
from acousticdiffusion.policy.schedule import ddim_sample

F32 = np.float32


class Backend(Protocol):
    def condition(self, bev: np.ndarray, doa: np.ndarray, ego: np.ndarray,
                  latent: np.ndarray) -> tuple[np.ndarray, np.ndarray]: ...

    def denoise(self, sample: np.ndarray, timestep: np.ndarray, cond: np.ndarray) -> np.ndarray: ...


def sample_paths(backend: Backend, cfg: PolicyConfig, stats: Stats, bev: npt.ArrayLike, doa: npt.ArrayLike,
                 ego: npt.ArrayLike, latent: npt.ArrayLike, rng: np.random.Generator,
                 steps: int | None = None) -> tuple[npt.NDArray[np.float32], npt.NDArray[np.float32]]:
    """Paths (B, horizon, 2) in metres (robot frame) and learned source positions (B, 2)."""
    bev = np.asarray(bev, F32)
    cond, source = backend.condition(bev, np.asarray(doa, F32), stats.normalize_ego(ego), np.asarray(latent, F32))
    noise = rng.standard_normal((bev.shape[0], cfg.horizon, cfg.action_dim)).astype(F32)

    def denoise(x: np.ndarray, t: int) -> np.ndarray:
        return backend.denoise(x, np.asarray([t], dtype=np.int64), cond)

    x = ddim_sample(denoise, noise, cfg.train_timesteps, steps or cfg.inference_steps, cfg.prediction, cfg.clip_sample)
    return stats.traj.unnormalize(x), source.astype(F32)
