"""A simulated planar 2-D lidar: what the robot sees of circular obstacles within its sensor radius.

``scan`` casts ``beams`` rays from the robot (its base_link origin) and returns the range of the first
circle each ray hits (``inf`` when none within ``max_range_m``); ``scan_grid`` turns a scan into the
``OccupancyGrid`` a lidar driver would publish: odom frame, centred on the robot, cells along each ray
before its hit free (0), the hit cell occupied (100), everything else unknown (-1). Nothing behind a
hit or beyond the radius is known: no map of what is hidden.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import numpy.typing as npt

from acousticdiffusion.occupancy.grid import OccupancyGrid
from acousticdiffusion.tomlconfig import ConfigError, load

F64 = npt.NDArray[np.float64]


@dataclasses.dataclass(frozen=True)
class LidarConfig:
    """TOML table ``[lidar]``: the simulated sensor."""

    max_range_m: float = 4.0
    """Sensor radius."""
    beams: int = 360
    resolution_m: float = 0.1
    """Cell size of the published grid."""

    def __post_init__(self) -> None:
        for name in ("max_range_m", "resolution_m"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ConfigError(f"[lidar] `{name}` = {v!r}: must be finite and > 0")
        if not isinstance(self.beams, int) or self.beams < 8:
            raise ConfigError(f"[lidar] `beams` = {self.beams!r}: must be an integer >= 8")

    @classmethod
    def from_toml(cls, path: str | Path, section: str = "lidar") -> LidarConfig:
        return load(cls, path, section)


def scan(cfg: LidarConfig, pose: tuple[float, float, float], circles: npt.ArrayLike) -> tuple[F64, F64]:
    """(angles (beams,) robot frame, ranges (beams,)) against circles (N, 3) = x, y, radius (odom frame)."""
    ang = np.arange(cfg.beams) * (2.0 * math.pi / cfg.beams)
    rng = np.full(cfg.beams, np.inf)
    c = np.asarray(circles, dtype=np.float64).reshape(-1, 3)
    if c.shape[0]:
        x, y, yaw = pose
        dx, dy = np.cos(ang + yaw), np.sin(ang + yaw)
        fx, fy = x - c[:, 0], y - c[:, 1]  # (N,)
        b = dx[:, None] * fx[None] + dy[:, None] * fy[None]  # (beams, N)
        cc = fx ** 2 + fy ** 2 - c[:, 2] ** 2
        disc = b ** 2 - cc[None]
        t = -b - np.sqrt(np.maximum(disc, 0.0))
        hit = (disc >= 0) & (t > 0) & (cc[None] > 0)  # a robot inside a circle sees nothing of it
        t = np.where(hit, t, np.inf).min(axis=1)
        rng = np.where(t <= cfg.max_range_m, t, np.inf)
    return ang, rng


def scan_grid(cfg: LidarConfig, pose: tuple[float, float, float], circles: npt.ArrayLike, stamp: float) -> OccupancyGrid:
    ang, rng = scan(cfg, pose, circles)
    res = cfg.resolution_m
    n = int(math.ceil(2 * cfg.max_range_m / res)) + 2
    x, y, yaw = pose
    ox, oy = x - n * res / 2, y - n * res / 2
    data = np.full((n, n), -1, dtype=np.int8)
    steps = np.arange(0.0, cfg.max_range_m, res / 2)
    reach = np.minimum(rng, cfg.max_range_m)
    wx, wy = np.cos(ang + yaw), np.sin(ang + yaw)
    free = steps[None, :] < reach[:, None] - res / 2
    px = (x + wx[:, None] * steps[None, :])[free]
    py = (y + wy[:, None] * steps[None, :])[free]
    data[((py - oy) / res).astype(np.int64), ((px - ox) / res).astype(np.int64)] = 0
    h = np.isfinite(rng)
    hx, hy = x + wx[h] * rng[h], y + wy[h] * rng[h]
    data[((hy - oy) / res).astype(np.int64), ((hx - ox) / res).astype(np.int64)] = 100
    return OccupancyGrid(float(stamp), "odom", res, (ox, oy, 0.0), data)
