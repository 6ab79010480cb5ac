"""Sampling trajectories from a policy backend (onnxruntime, or torch in training): the numpy DDIM
sampler of the diffusion teacher, or the distilled one-step student (docs/policy.md "Samplers").

A backend exposes ``condition(bev, doa, ego, latent) -> (cond, source)`` and
``denoise(sample, timestep, cond) -> output`` on float32 numpy arrays, and, where a one-step student is
attached, ``onestep(sample, cond) -> x0``; everything else (input normalization, DDIM, clipping,
unnormalization) is shared, so the torch and ONNX paths cannot drift apart. The torch backend is
``policy.training.torch_backend.TorchBackend``.
"""

from __future__ import annotations

import dataclasses
import re
from typing import Protocol

import numpy as np
import numpy.typing as npt

from acousticdiffusion.policy.config import PolicyConfig
from acousticdiffusion.policy.data import Stats
from acousticdiffusion.policy.schedule import alphas_cumprod, ddim_sample, ddim_step, ddim_timesteps

F32 = np.float32


ONESTEP = "onestep"
_DDIM = re.compile(r"ddim([0-9]+)")


@dataclasses.dataclass(frozen=True)
class SamplerSpec:
    """How trajectories are drawn: ``ddimN`` (N deterministic DDIM steps of the diffusion denoiser, the
    teacher; ``ddim16`` is the paper's) or ``onestep`` (one call of the distilled student, noise -> x0)."""

    name: str
    steps: int
    """Network evaluations per plan (the denoiser's, or the student's one)."""

    @property
    def onestep(self) -> bool:
        return self.name == ONESTEP

    @classmethod
    def parse(cls, name: object, key: str = "sampler", train_timesteps: int = 100) -> SamplerSpec:
        """``"ddim16"`` / ``"onestep"`` -> a spec; anything else is a ``ValueError`` naming ``key``."""
        if name == ONESTEP:
            return cls(ONESTEP, 1)
        m = _DDIM.fullmatch(name) if isinstance(name, str) else None
        if m is None or not 1 <= int(m.group(1)) <= train_timesteps:
            raise ValueError(f"`{key}` = {name!r}: must be 'onestep' (the distilled student) or 'ddimN' with "
                             f"N in 1..{train_timesteps} DDIM steps (the diffusion teacher, 'ddim16' as in the paper)")
        return cls(f"ddim{int(m.group(1))}", int(m.group(1)))

    @classmethod
    def ddim(cls, steps: int) -> SamplerSpec:
        return cls(f"ddim{steps}", steps)


class Backend(Protocol):
    def condition(self, bev: np.ndarray, doa: np.ndarray, ego: np.ndarray,
                  latent: np.ndarray) -> tuple[np.ndarray, np.ndarray]: ...

    def denoise(self, sample: np.ndarray, timestep: np.ndarray, cond: np.ndarray) -> np.ndarray: ...


def _onestep(backend: Backend, noise: np.ndarray, cond: np.ndarray) -> np.ndarray:
    run = getattr(backend, "onestep", None)
    if run is None:
        raise ValueError(f"{type(backend).__name__} has no one-step student: use a ddimN sampler, or attach one "
                         f"with `acousticdiffusion distill`")
    return np.clip(np.asarray(run(noise, cond), F32), -1.0, 1.0)  # as DDIM clips its x0


def sample_paths(backend: Backend, cfg: PolicyConfig, stats: Stats, bev: npt.ArrayLike, doa: npt.ArrayLike,
                 ego: npt.ArrayLike, latent: npt.ArrayLike, rng: np.random.Generator,
                 sampler: SamplerSpec | None = None) -> tuple[npt.NDArray[np.float32], npt.NDArray[np.float32]]:
    """Paths (B, horizon, 2) in metres (robot frame) and learned source positions (B, 2).

    ``sampler`` defaults to DDIM with the config's ``inference_steps``; the same noise is drawn from
    ``rng`` whichever sampler runs."""
    bev = np.asarray(bev, F32)
    cond, source = backend.condition(bev, np.asarray(doa, F32), stats.normalize_ego(ego), np.asarray(latent, F32))
    noise = rng.standard_normal((bev.shape[0], cfg.horizon, cfg.action_dim)).astype(F32)
    if sampler is not None and sampler.onestep:
        return stats.traj.unnormalize(_onestep(backend, noise, cond)), source.astype(F32)
    steps = sampler.steps if sampler is not None else cfg.inference_steps

    def denoise(x: np.ndarray, t: int) -> np.ndarray:
        return backend.denoise(x, np.asarray([t], dtype=np.int64), cond)

    x = ddim_sample(denoise, noise, cfg.train_timesteps, steps, cfg.prediction, cfg.clip_sample)
    return stats.traj.unnormalize(x), source.astype(F32)


def sample_candidates(backend: Backend, cfg: PolicyConfig, stats: Stats, bev: npt.ArrayLike, doa: npt.ArrayLike,
                      ego: npt.ArrayLike, latent: npt.ArrayLike, k: int, rng: np.random.Generator,
                      warm: npt.ArrayLike | None = None, warm_t: int = 50, prefix: npt.ArrayLike | None = None,
                      sampler: SamplerSpec | None = None, noise: npt.ArrayLike | None = None) -> tuple[npt.NDArray[np.float32], npt.NDArray[np.float32]]:
    """``k`` paths (k, horizon, 2) in metres for one window (inputs with a leading axis of 1): one encoder
    call, then one batched denoiser call per DDIM step (or one batched student call with the
    ``onestep`` sampler); and the learned source position (2,).

    ``warm`` (horizon, 2), metres: a warm start (SDEdit): every candidate starts from ``warm`` noised to
    timestep ``warm_t`` (its own noise) and runs the DDIM steps at or below it. ``prefix`` (P, 2),
    metres: inpainting: after every step the first P waypoints are replaced by ``prefix`` noised to the
    step's level (exactly ``prefix`` after the last step). Both need a diffusion sampler: the one-step
    student has no intermediate steps to warm-start or inpaint (a ``ValueError``). ``noise`` (k, horizon,
    2): the candidates' starting noise instead of drawing it from ``rng`` (``rng`` is then not used), so
    a caller can carry a chosen candidate's noise into the next plan."""
    onestep = sampler is not None and sampler.onestep
    if onestep and (warm is not None or prefix is not None):
        raise ValueError("warm start and inpainting need a ddimN sampler: the one-step student has no intermediate steps")
    if k < 1:
        raise ValueError(f"k = {k}: at least one candidate")
    bev = np.asarray(bev, F32)
    if bev.shape[0] != 1:
        raise ValueError(f"sample_candidates takes one window, got a batch of {bev.shape[0]}")
    cond, source = backend.condition(bev, np.asarray(doa, F32), stats.normalize_ego(ego), np.asarray(latent, F32))
    condk = np.repeat(cond, k, axis=0)
    shape = (k, cfg.horizon, cfg.action_dim)
    if noise is None:
        noise = rng.standard_normal(shape).astype(F32)
    else:
        noise = np.asarray(noise, F32)
        if noise.shape != shape or not np.isfinite(noise).all():
            raise ValueError(f"noise: expected finite values of shape {shape}, got {noise.shape}")
    if onestep:
        return stats.traj.unnormalize(_onestep(backend, noise, condk)), source[0].astype(F32)
    n_steps = sampler.steps if sampler is not None else cfg.inference_steps
    acp = alphas_cumprod(cfg.train_timesteps)
    ts = ddim_timesteps(cfg.train_timesteps, n_steps)
    x = noise
    if warm is not None:
        if not 0 <= warm_t < cfg.train_timesteps:
            raise ValueError(f"warm_t = {warm_t} must be in 0..{cfg.train_timesteps - 1}")
        ts = ts[ts <= warm_t]
        x0 = stats.traj.normalize(np.asarray(warm, F32).reshape(1, cfg.horizon, cfg.action_dim))
        a = acp[ts[0]]
        x = (np.sqrt(a) * x0 + np.sqrt(F32(1.0) - a) * noise).astype(F32)
    pre = None
    if prefix is not None:
        p = np.asarray(prefix, F32).reshape(-1, cfg.action_dim)
        if 0 < p.shape[0] < cfg.horizon:
            full = np.zeros((1, cfg.horizon, cfg.action_dim), F32)
            full[0, :p.shape[0]] = p
            pre = (stats.traj.normalize(full)[:, :p.shape[0]], p.shape[0])
    ratio = cfg.train_timesteps // n_steps
    for t in ts:
        out = backend.denoise(x, np.asarray([int(t)], dtype=np.int64), condk)
        x = ddim_step(out, int(t), x, acp, cfg.train_timesteps, n_steps, cfg.prediction, cfg.clip_sample)
        if pre is not None:
            prev_t = int(t) - ratio
            a_prev = acp[prev_t] if prev_t >= 0 else F32(1.0)
            x[:, :pre[1]] = np.sqrt(a_prev) * pre[0] + np.sqrt(F32(1.0) - a_prev) * noise[:, :pre[1]]
    return stats.traj.unnormalize(x), source[0].astype(F32)
