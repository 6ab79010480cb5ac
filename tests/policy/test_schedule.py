"""The numpy noise schedule and DDIM sampler match diffusers exactly enough (1e-5)."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from diffusers import DDIMScheduler, DDPMScheduler

from acousticdiffusion.policy import schedule


def test_alphas_cumprod_match_diffusers() -> None:
    ref = DDPMScheduler(num_train_timesteps=100, beta_schedule="squaredcos_cap_v2").alphas_cumprod.numpy()
    assert np.max(np.abs(schedule.alphas_cumprod(100) - ref)) < 1e-6  # float32 cumprod rounding


def test_ddim_timesteps_match_diffusers() -> None:
    ref = DDIMScheduler(num_train_timesteps=100, beta_schedule="squaredcos_cap_v2")
    ref.set_timesteps(16)
    assert schedule.ddim_timesteps(100, 16).tolist() == ref.timesteps.tolist()


def fake_model(x: np.ndarray, t: int) -> np.ndarray:
    """A fixed nonlinear 'network' (large enough outputs that clipping matters)."""
    return (np.tanh(3.0 * x + 0.05 * t) * 1.7 + 0.3 * np.sin(x * t / 10.0)).astype(np.float32)


@pytest.mark.parametrize("prediction", ["epsilon", "sample"])
def test_numpy_ddim_matches_diffusers(prediction: str) -> None:
    rng = np.random.default_rng(0)
    noise = rng.standard_normal((3, 80, 2)).astype(np.float32)
    ours = schedule.ddim_sample(fake_model, noise, 100, 16, prediction, True)
    ref = DDIMScheduler(num_train_timesteps=100, beta_schedule="squaredcos_cap_v2", clip_sample=True,
                        set_alpha_to_one=True, steps_offset=0, prediction_type=prediction)
    ref.set_timesteps(16)
    x = torch.from_numpy(noise.copy())
    for t in ref.timesteps:
        out = torch.from_numpy(fake_model(x.numpy(), int(t)))
        x = ref.step(out, t, x).prev_sample
    assert np.max(np.abs(ours - x.numpy())) < 1e-5


def test_rederiving_epsilon_from_the_clipped_x0_would_be_detected() -> None:
    """diffusers keeps the raw epsilon; the Glide-style variant differs by order 1 here."""
    rng = np.random.default_rng(1)
    noise = rng.standard_normal((2, 80, 2)).astype(np.float32)
    ref = DDIMScheduler(num_train_timesteps=100, beta_schedule="squaredcos_cap_v2", clip_sample=True)
    ref.set_timesteps(16)
    x = torch.from_numpy(noise.copy())
    for t in ref.timesteps:
        x = ref.step(torch.from_numpy(fake_model(x.numpy(), int(t))), t, x, use_clipped_model_output=True).prev_sample
    ours = schedule.ddim_sample(fake_model, noise, 100, 16, "epsilon", True)
    assert np.max(np.abs(ours - x.numpy())) > 0.1


def test_bad_prediction_type_is_an_error() -> None:
    acp = schedule.alphas_cumprod(100)
    with pytest.raises(ValueError, match="`prediction` = 'v'"):
        schedule.ddim_step(np.zeros(2, np.float32), 10, np.zeros(2, np.float32), acp, 100, 16, "v")
