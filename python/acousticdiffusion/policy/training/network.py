"""The policy network: conditioner + conditional U-Net + auxiliary source-position head."""

from __future__ import annotations

import torch
from torch import nn

from acousticdiffusion.policy.config import PolicyConfig
from acousticdiffusion.policy.training.encoders import Conditioner
from acousticdiffusion.policy.training.unet1d import ConditionalUnet1D


SOURCE_SCALE_M = 4.0
"""The source head predicts positions in units of 4 m, so its loss is comparable to the diffusion loss."""


class PolicyNet(nn.Module):
    def __init__(self, cfg: PolicyConfig) -> None:
        super().__init__()
        self.cfg = cfg
        self.conditioner = Conditioner(cfg)
        self.denoiser = ConditionalUnet1D(cfg.action_dim, cfg.cond_dim, tuple(cfg.down_dims), cfg.kernel_size,
                                          cfg.n_groups, cfg.time_embed_dim)
        self.source_head = nn.Sequential(nn.Linear(cfg.cond_dim, 128), nn.Mish(), nn.Linear(128, 2))

    def condition(self, bev: torch.Tensor, doa: torch.Tensor, ego: torch.Tensor, latent: torch.Tensor) -> torch.Tensor:
        return self.conditioner(bev, doa, ego, latent)

    def denoise(self, sample: torch.Tensor, timestep: torch.Tensor, cond: torch.Tensor) -> torch.Tensor:
        """(B, horizon, action_dim) -> model output of the same shape."""
        return self.denoiser(sample.transpose(1, 2), timestep, cond).transpose(1, 2)

    def source(self, cond: torch.Tensor) -> torch.Tensor:
        """Learned source position (x, y) in the robot frame, metres."""
        return self.source_head(cond) * SOURCE_SCALE_M


class EncoderGraph(nn.Module):
    """Export wrapper: window inputs -> (cond, source)."""

    def __init__(self, net: PolicyNet) -> None:
        super().__init__()
        self.net = net

    def forward(self, bev, doa, ego, latent):  # type: ignore[no-untyped-def]
        cond = self.net.condition(bev, doa, ego, latent)
        return cond, self.net.source(cond)


class DenoiserGraph(nn.Module):
    """Export wrapper: (sample, timestep, cond) -> model output."""

    def __init__(self, net: PolicyNet) -> None:
        super().__init__()
        self.net = net

    def forward(self, sample, timestep, cond):  # type: ignore[no-untyped-def]
        return self.net.denoise(sample, timestep, cond)
