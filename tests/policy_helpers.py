"""A small policy config and random windows in its shapes, shared by the policy tests."""

from __future__ import annotations

import math

import numpy as np
from acousticdiffusion.policy.config import PolicyConfig

SMALL = PolicyConfig(bev_size=16, bev_width=8, down_dims=(16, 32), cond_dim=32, doa_width=16, ego_width=16,
                     latent_dim=8, ego_dim=6, doa_history=3, doa_features=8, time_embed_dim=16, horizon=80)


def random_split(cfg: PolicyConfig, n: int, seed: int = 0) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(seed)
    doa = rng.standard_normal((n, cfg.doa_history, cfg.doa_slots, cfg.doa_features)).astype(np.float32)
    doa[..., -1] = (rng.random(doa.shape[:-1]) > 0.3)
    # trajectories: straight lines toward a random heading, so they are learnable from the inputs
    heading = rng.uniform(-math.pi, math.pi, n)
    s = np.linspace(0.0, 2.5, cfg.horizon)
    traj = np.stack([np.cos(heading)[:, None] * s, np.sin(heading)[:, None] * s], -1).astype(np.float32)
    ego = rng.standard_normal((n, cfg.ego_dim)).astype(np.float32)
    ego[:, 0], ego[:, 1] = np.cos(heading), np.sin(heading)
    return {
        "bev": rng.standard_normal((n, cfg.bev_channels, cfg.bev_size, cfg.bev_size)).astype(np.float32),
        "doa": doa, "ego": ego,
        "latent": rng.standard_normal((n, cfg.latent_dim)).astype(np.float32),
        "traj": traj,
        "source": (3.0 * np.stack([np.cos(heading), np.sin(heading)], -1)).astype(np.float32),
        "source_mask": np.ones(n, np.float32),
    }
