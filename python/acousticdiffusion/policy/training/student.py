"""The one-step student: (noise, condition) -> the trajectory the DDIM teacher draws from that noise.

An MLP over the flattened noise and the teacher's condition c_t (the student keeps the teacher's
encoders, so it only replaces the 16 denoiser calls). A U-Net of the teacher's shape costs 13 ms for
four candidates on one core of the development VM, the (16, 32, 64) U-Net 5 ms, this MLP 0.1 ms
(docs/policy.md "Samplers"). It predicts each coordinate's first ``basis`` cosine (DCT-II)
coefficients over the horizon: the teacher's own paths project onto 16 of them with a mean squared
error of 4e-6 (normalized units) while their roughness falls from 276x to 1.9x the expert's, so the
student learns the shape of the teacher's paths and not the teacher's waypoint jitter. Its output is in
the normalized trajectory space, clipped at sampling as DDIM clips its x0.
"""

from __future__ import annotations

import math

import torch
from torch import nn


def cosine_basis(horizon: int, terms: int) -> torch.Tensor:
    """(terms, horizon): row k is cos(pi (t + 1/2) k / horizon), the DCT-II basis (row 0 constant)."""
    t = torch.arange(horizon, dtype=torch.float64) + 0.5
    k = torch.arange(terms, dtype=torch.float64)[:, None]
    return torch.cos(math.pi * t[None] * k / horizon).float()


class OneStepStudent(nn.Module):
    def __init__(self, horizon: int, action_dim: int, cond_dim: int, hidden: tuple[int, ...], basis: int = 16) -> None:
        super().__init__()
        if not hidden or any(h <= 0 for h in hidden):
            raise ValueError(f"`hidden` = {hidden!r}: give one or more positive layer widths")
        if not 1 <= basis <= horizon:
            raise ValueError(f"`basis` = {basis!r}: must be in 1..{horizon} cosine terms")
        self.horizon, self.action_dim, self.terms = horizon, action_dim, basis
        dims = [horizon * action_dim + cond_dim, *hidden]
        layers: list[nn.Module] = []
        for a, b in zip(dims[:-1], dims[1:]):
            layers += [nn.Linear(a, b), nn.Mish()]
        self.body = nn.Sequential(*layers)
        self.out = nn.Linear(dims[-1], basis * action_dim)
        self.register_buffer("basis", cosine_basis(horizon, basis), persistent=False)

    def forward(self, sample: torch.Tensor, cond: torch.Tensor) -> torch.Tensor:
        """(B, horizon, action_dim) noise and (B, cond_dim) -> (B, horizon, action_dim) normalized x0."""
        h = self.body(torch.cat([sample.reshape(sample.shape[0], -1), cond], dim=-1))
        coef = self.out(h).reshape(-1, self.terms, self.action_dim)
        return torch.einsum("kt,bkd->btd", self.basis, coef)
