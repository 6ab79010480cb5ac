"""Policy network: masks, shift consistency, EMA, alignment, normalization, overfitting, resume, ONNX."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from acousticdiffusion.policy.align import align_heading
from acousticdiffusion.policy.config import PolicyConfig
from acousticdiffusion.policy.training.ema import Ema, ema_decay
from acousticdiffusion.policy.training.encoders import DoaEncoder
from acousticdiffusion.policy.training.network import PolicyNet
from acousticdiffusion.policy.normalize import RangeNormalizer
from acousticdiffusion.tomlconfig import ConfigError
from policy_helpers import SMALL, random_split

def test_fully_masked_doa_history_gives_finite_features() -> None:
    enc = DoaEncoder(8, 16, 32)
    doa = torch.randn(2, 5, 4, 8)
    doa[..., -1] = 0.0
    out = enc(doa)
    assert torch.isfinite(out).all()
    # and masked tokens do not influence the result
    doa2 = doa.clone()
    doa2[..., :-1] = 1e6
    assert torch.allclose(enc(doa2), out)


def test_unet_is_shift_consistent_within_its_receptive_field() -> None:
    torch.manual_seed(0)
    net = PolicyNet(SMALL).eval()
    cond = torch.randn(1, SMALL.cond_dim)
    x = torch.zeros(1, 80, 2)
    x[0, 30:40] = torch.randn(10, 2)  # a local bump, zeros elsewhere
    shift = 8  # a multiple of the total stride (2)
    with torch.no_grad():
        y = net.denoise(x, torch.tensor(10), cond)
        ys = net.denoise(torch.roll(x, shift, dims=1), torch.tensor(10), cond)
    interior = slice(24, 56)
    moved = torch.roll(y, shift, dims=1)[0, interior]
    err = (ys[0, interior] - moved).abs().max() / y.abs().max()
    # GroupNorm statistics are global over time, so equality is close but not exact
    assert err < 0.05, float(err)
    far = (ys[0, interior] - y[0, interior]).abs().max() / y.abs().max()
    assert far > 10 * err  # the output really moved with the input


def test_ema_update_matches_its_formula() -> None:
    lin = torch.nn.Linear(3, 2)
    ema = Ema(lin, power=0.75)
    shadow = [p.detach().clone() for p in lin.parameters()]
    for step in range(5):
        with torch.no_grad():
            for p in lin.parameters():
                p.add_(torch.randn_like(p))
        d = ema.update(lin)
        assert math.isclose(d, min(max(1 - (1 + step) ** -0.75, 0.0), 0.9999))
        shadow = [d * s + (1 - d) * p.detach() for s, p in zip(shadow, lin.parameters())]
    for s, e in zip(shadow, ema.model.parameters()):
        assert torch.allclose(s, e, atol=1e-6)
    assert ema_decay(10**9) == 0.9999 and ema_decay(0) == 0.0


def test_heading_alignment_rotates_onto_the_nearest_eligible_bearing() -> None:
    s = np.linspace(0, 2, 80)
    path = np.stack([s * math.cos(0.3), s * math.sin(0.3)], -1)
    out, d = align_heading(path, [0.5, -1.0, 0.35], [0.9, 0.9, 0.01])
    assert math.isclose(d, 0.2, abs_tol=1e-9)  # 0.35 is nearer but not eligible
    assert np.allclose(np.arctan2(out[-1, 1], out[-1, 0]), 0.5, atol=1e-6)
    assert np.allclose(np.linalg.norm(out, axis=1), np.linalg.norm(path, axis=1), atol=1e-5)
    same, d2 = align_heading(path, [1.2], [0.9])  # outside the 30 deg gate
    assert d2 == 0.0 and np.allclose(same, path, atol=1e-6)


def test_range_normalizer_round_trips() -> None:
    t = np.random.default_rng(0).normal(0, 2, (20, 80, 2))
    n = RangeNormalizer.fit(t)
    x = n.normalize(t)
    assert x.min() >= -1 and x.max() <= 1
    assert np.allclose(n.unnormalize(x), t, atol=1e-5)
    assert RangeNormalizer.from_dict(n.to_dict()) == n


def test_config_validation_names_the_field() -> None:
    with pytest.raises(ConfigError, match="`prediction` = 'v'"):
        PolicyConfig(prediction="v")
    with pytest.raises(ConfigError, match="`horizon` = 81"):
        PolicyConfig(horizon=81)
    assert PolicyConfig.from_dict(PolicyConfig().to_dict()) == PolicyConfig()
    from acousticdiffusion.policy.training.train import TrainConfig

    with pytest.raises(ConfigError, match="`batch_size` = 0"):
        TrainConfig(batch_size=0)
    with pytest.raises(ConfigError, match="`device` = 'tpu'"):
        TrainConfig(device="tpu")
