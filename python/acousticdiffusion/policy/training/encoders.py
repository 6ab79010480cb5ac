"""Conditioning encoders: BEV CNN, DoA token encoder, ego-state MLP, and their fusion into c_t."""

from __future__ import annotations

import torch
from torch import nn


class BevEncoder(nn.Module):
    """Three stride-2 conv stages (GroupNorm, Mish), then spatial pooling (mean and max) and a linear."""

    def __init__(self, channels: int, width: int, groups: int, out_dim: int, size: int) -> None:
        super().__init__()
        layers: list[nn.Module] = []
        cin = channels
        for i in range(3):
            cout = width * 2**i
            layers += [nn.Conv2d(cin, cout, 3, stride=2, padding=1), nn.GroupNorm(groups, cout), nn.Mish(),
                       nn.Conv2d(cout, cout, 3, padding=1), nn.GroupNorm(groups, cout), nn.Mish()]
            cin = cout
        self.conv = nn.Sequential(*layers)
        side = size // 8  # after three stride-2 stages
        cells = 4 if side % 4 == 0 else side  # a fixed pooling (exportable), to a 4 x 4 layout
        self.pool = nn.AvgPool2d(side // cells)
        self.out = nn.Sequential(nn.Linear(cin * cells * cells + cin, out_dim), nn.Mish())

    def forward(self, bev: torch.Tensor) -> torch.Tensor:
        h = self.conv(bev)
        grid = self.pool(h).flatten(1)  # coarse spatial layout: where the belief is
        peak = h.amax(dim=(2, 3))  # strongest response anywhere
        return self.out(torch.cat([grid, peak], dim=1))


class DoaEncoder(nn.Module):
    """Per-token MLP, masked mean and max over slots, then a GRU over the history."""

    def __init__(self, features: int, width: int, out_dim: int) -> None:
        super().__init__()
        self.token = nn.Sequential(nn.Linear(features, width), nn.Mish(), nn.Linear(width, width), nn.Mish())
        self.gru = nn.GRU(2 * width, out_dim, batch_first=True)

    def forward(self, doa: torch.Tensor) -> torch.Tensor:
        """``doa``: (B, H, S, F) with the mask in the last feature (1 = observed)."""
        mask = doa[..., -1:].clamp(0.0, 1.0)
        h = self.token(doa) * mask
        count = mask.sum(dim=2)
        mean = h.sum(dim=2) / count.clamp(min=1.0)
        # masked max: unobserved tokens cannot win; an all-empty tick gives 0, not -inf
        neg = torch.finfo(h.dtype).min
        mx = torch.where(mask > 0, h, torch.full_like(h, neg)).amax(dim=2)
        mx = torch.where(count > 0, mx, torch.zeros_like(mx))
        out, _ = self.gru(torch.cat([mean, mx], dim=-1))
        return out[:, -1]


class EgoEncoder(nn.Module):
    def __init__(self, ego_dim: int, width: int) -> None:
        super().__init__()
        self.net = nn.Sequential(nn.Linear(ego_dim, width), nn.Mish(), nn.Linear(width, width), nn.Mish())

    def forward(self, ego: torch.Tensor) -> torch.Tensor:
        return self.net(ego)


class Conditioner(nn.Module):
    """c_t = f_fuse(f_BEV(B_t), f_DoA(D_t), f_ego(E_t), z_t)."""

    def __init__(self, cfg) -> None:  # cfg: PolicyConfig
        super().__init__()
        self.bev = BevEncoder(cfg.bev_channels, cfg.bev_width, cfg.n_groups, cfg.cond_dim, cfg.bev_size)
        self.doa = DoaEncoder(cfg.doa_features, cfg.doa_width, cfg.doa_width * 2)
        self.ego = EgoEncoder(cfg.ego_dim, cfg.ego_width)
        fused = cfg.cond_dim + cfg.doa_width * 2 + cfg.ego_width + cfg.latent_dim
        self.fuse = nn.Sequential(nn.Linear(fused, cfg.cond_dim), nn.Mish(), nn.Linear(cfg.cond_dim, cfg.cond_dim))

    def forward(self, bev: torch.Tensor, doa: torch.Tensor, ego: torch.Tensor, latent: torch.Tensor) -> torch.Tensor:
        return self.fuse(torch.cat([self.bev(bev), self.doa(doa), self.ego(ego), latent], dim=-1))
