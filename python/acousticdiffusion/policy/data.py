"""Training windows as arrays, and the input statistics stored with the model.

A split is a dict of numpy arrays with a leading window axis:
``bev (N, C, S, S)``, ``doa (N, H, slots, F)`` (mask last), ``ego (N, E)``, ``latent (N, Z)``,
``traj (N, K, 2)`` (expert trajectory, robot frame, metres), ``source (N, 2)`` and
``source_mask (N,)`` (1 where a caller position supervises the auxiliary head).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import numpy.typing as npt

from acousticdiffusion.policy.config import PolicyConfig
from acousticdiffusion.policy.normalize import RangeNormalizer

INPUT_KEYS = ("bev", "doa", "ego", "latent")


def policy_inputs(windows: dict[str, np.ndarray], occupancy: bool = False) -> dict[str, np.ndarray]:
    """Window-layout arrays (docs/windows.md) -> the policy's inputs and targets.

    ``ego`` = flattened pose history followed by the flattened field readouts; the latent is
    zeroed where ``latent_mask`` is 0; with ``occupancy`` the window's occupancy channel is appended
    to the BEV stack (a policy that reads it: ``PolicyConfig.occupancy``).
    """
    n = windows["bev"].shape[0]
    bev = windows["bev"].astype(np.float32, copy=False)
    if occupancy:
        if "occupancy" not in windows:
            raise ValueError("the policy reads the occupancy channel but the windows have no `occupancy` array "
                             "(data made before layout ad-windows-2: regenerate it with acousticdiffusion synth)")
        bev = np.concatenate([bev, windows["occupancy"].astype(np.float32, copy=False)[:, None]], axis=1)
    out = {
        "bev": bev,
        "doa": windows["doa"].astype(np.float32, copy=False),
        "ego": np.concatenate([windows["ego_pose"].reshape(n, -1), windows["readout"].reshape(n, -1)], axis=1)
        .astype(np.float32),
        "latent": (windows["latent"] * windows["latent_mask"].reshape(n, 1)).astype(np.float32),
    }
    for key, src in (("traj", "target"), ("source", "source"), ("source_mask", "source_mask")):
        if src in windows:
            out[key] = windows[src].astype(np.float32, copy=False)
    return out
TARGET_KEYS = ("traj", "source", "source_mask")


def check_split(arrays: dict[str, np.ndarray], cfg: PolicyConfig, name: str = "split") -> int:
    """Validate shapes against the policy config; returns the number of windows."""
    want = {
        "bev": (cfg.bev_channels, cfg.bev_size, cfg.bev_size),
        "doa": (cfg.doa_history, cfg.doa_slots, cfg.doa_features),
        "ego": (cfg.ego_dim,),
        "latent": (cfg.latent_dim,),
        "traj": (cfg.horizon, cfg.action_dim),
        "source": (2,),
        "source_mask": (),
    }
    n = None
    for key, shape in want.items():
        if key not in arrays:
            raise ValueError(f"{name}: missing array `{key}`")
        a = arrays[key]
        if tuple(a.shape[1:]) != shape:
            raise ValueError(f"{name}: `{key}` has shape {a.shape}, expected (N, {', '.join(map(str, shape))})")
        if n is None:
            n = a.shape[0]
        elif a.shape[0] != n:
            raise ValueError(f"{name}: `{key}` has {a.shape[0]} windows, others {n}")
        if not np.all(np.isfinite(a)):
            raise ValueError(f"{name}: `{key}` contains NaN or inf")
    assert n is not None
    if n == 0:
        raise ValueError(f"{name}: no windows")
    return n


@dataclasses.dataclass(frozen=True)
class Stats:
    """What the model needs to normalize inputs and trajectories; saved in its metadata."""

    traj: RangeNormalizer
    ego_mean: tuple[float, ...]
    ego_std: tuple[float, ...]

    @classmethod
    def fit(cls, arrays: dict[str, np.ndarray]) -> Stats:
        ego = arrays["ego"].astype(np.float64)
        return cls(RangeNormalizer.fit(arrays["traj"]), tuple(map(float, ego.mean(0))),
                   tuple(map(float, np.maximum(ego.std(0), 1e-3))))

    def normalize_ego(self, ego: npt.ArrayLike) -> npt.NDArray[np.float32]:
        m, s = np.asarray(self.ego_mean, np.float32), np.asarray(self.ego_std, np.float32)
        return ((np.asarray(ego, np.float32) - m) / s).astype(np.float32)

    def to_dict(self) -> dict:
        return {"traj": self.traj.to_dict(), "ego_mean": list(self.ego_mean), "ego_std": list(self.ego_std)}

    @classmethod
    def from_dict(cls, d: dict) -> Stats:
        return cls(RangeNormalizer.from_dict(d["traj"]), tuple(d["ego_mean"]), tuple(d["ego_std"]))
