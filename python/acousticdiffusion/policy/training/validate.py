"""Validation metrics during training: sample with the EMA weights and score end-point bearings."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from acousticdiffusion.metrics import ade, endpoint_bearing_error
from acousticdiffusion.policy.config import PolicyConfig
from acousticdiffusion.policy.data import Stats
from acousticdiffusion.policy.sampler import sample_paths
from acousticdiffusion.policy.training.torch_backend import TorchBackend


def sampling_validator(val: dict[str, np.ndarray], has_caller: np.ndarray, limit: int,
                       seed: int = 0) -> Callable[[object, Stats, PolicyConfig], dict[str, float]]:
    """A callback for ``train(validate=...)`` over the first ``limit`` validation windows."""
    idx = np.arange(min(limit, val["bev"].shape[0]))
    caller = has_caller[idx] > 0

    def validate(net: object, stats: Stats, cfg: PolicyConfig) -> dict[str, float]:
        paths, _ = sample_paths(TorchBackend(net), cfg, stats, val["bev"][idx], val["doa"][idx], val["ego"][idx],
                                val["latent"][idx], np.random.default_rng(seed))
        out = {"val_ade_m": float(ade(paths, val["traj"][idx]).mean())}
        if caller.any():
            err = endpoint_bearing_error(paths[caller], val["source"][idx][caller])
            out["val_bearing_err_deg"] = float(np.degrees(err).mean())
            out["val_within_30deg"] = float((err <= math.radians(30.0)).mean())
        return out

    return validate
