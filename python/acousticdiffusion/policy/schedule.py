"""Noise schedule and the 16-step DDIM sampler in numpy (the runtime path, no torch).

It reproduces diffusers' ``DDPMScheduler`` / ``DDIMScheduler`` with ``beta_schedule =
"squaredcos_cap_v2"``, ``timestep_spacing = "leading"``, ``steps_offset = 0``,
``set_alpha_to_one = True``, ``eta = 0``: the predicted x0 is clipped to [-1, 1] but the direction
term keeps the raw predicted epsilon (as diffusers does; re-deriving epsilon from the clipped x0
changes the result by order 1). ``tests/policy/test_schedule.py`` checks both against diffusers.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import numpy.typing as npt

F32 = np.float32


def squaredcos_betas(timesteps: int, max_beta: float = 0.999) -> npt.NDArray[np.float32]:
    """Betas of the cosine schedule (Nichol & Dhariwal), as diffusers' ``betas_for_alpha_bar``."""

    def alpha_bar(t: float) -> float:
        return math.cos((t + 0.008) / 1.008 * math.pi / 2) ** 2

    betas = [min(1 - alpha_bar((i + 1) / timesteps) / alpha_bar(i / timesteps), max_beta) for i in range(timesteps)]
    return np.asarray(betas, dtype=F32)


def alphas_cumprod(timesteps: int) -> npt.NDArray[np.float32]:
    alphas = (F32(1.0) - squaredcos_betas(timesteps)).astype(F32)
    out = np.empty_like(alphas)
    acc = F32(1.0)
    for i, a in enumerate(alphas):  # sequential float32 product, as torch.cumprod
        acc = F32(acc * a)
        out[i] = acc
    return out


def ddim_timesteps(train_timesteps: int, steps: int) -> npt.NDArray[np.int64]:
    """'leading' spacing: [(steps-1) r, ..., r, 0] with r = train_timesteps // steps."""
    ratio = train_timesteps // steps
    return (np.arange(steps) * ratio)[::-1].astype(np.int64)


def ddim_step(model_output: npt.NDArray[np.float32], t: int, sample: npt.NDArray[np.float32],
              acp: npt.NDArray[np.float32], train_timesteps: int, steps: int,
              prediction: str = "epsilon", clip_sample: bool = True) -> npt.NDArray[np.float32]:
    """One deterministic DDIM update x_t -> x_{t-ratio}."""
    prev_t = t - train_timesteps // steps
    a_t = acp[t]
    a_prev = acp[prev_t] if prev_t >= 0 else F32(1.0)
    b_t = F32(1.0) - a_t
    if prediction == "epsilon":
        x0 = (sample - np.sqrt(b_t) * model_output) / np.sqrt(a_t)
        eps = model_output
    elif prediction == "sample":
        x0 = model_output
        eps = (sample - np.sqrt(a_t) * x0) / np.sqrt(b_t)
    else:
        raise ValueError(f"`prediction` = {prediction!r} must be 'epsilon' or 'sample'")
    if clip_sample:
        x0 = np.clip(x0, -1.0, 1.0)
    direction = np.sqrt(F32(1.0) - a_prev) * eps
    return (np.sqrt(a_prev) * x0 + direction).astype(F32)


def ddim_sample(denoise: Callable[[npt.NDArray[np.float32], int], npt.NDArray[np.float32]],
                noise: npt.NDArray[np.float32], train_timesteps: int = 100, steps: int = 16,
                prediction: str = "epsilon", clip_sample: bool = True) -> npt.NDArray[np.float32]:
    """Run the sampler from ``noise``; ``denoise(x, t)`` returns the model output at timestep t."""
    acp = alphas_cumprod(train_timesteps)
    x = noise.astype(F32)
    for t in ddim_timesteps(train_timesteps, steps):
        x = ddim_step(denoise(x, int(t)), int(t), x, acp, train_timesteps, steps, prediction, clip_sample)
    return x
