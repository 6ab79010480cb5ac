"""The one occupancy grid type: a validated local map, its robot-centric BEV channel and clearances.

``OccupancyGrid`` follows ROS 2 ``nav_msgs/OccupancyGrid``: ``data`` is row-major ``(height, width)``
int8, -1 unknown, 0..100 the occupancy probability in percent; cell (row r, col c) spans
``[c, c + 1) x [r, r + 1)`` times ``resolution`` in the grid frame, whose pose in ``frame`` is
``origin`` (x, y, yaw). ``frame`` is ``"odom"`` or ``"base_link"``; the runtime anchors a
``base_link`` grid in odom with the pose at its stamp (``in_odom``). Unknown cells count as free
(a lidar sees no further than the first hit: what is hidden is not known to be occupied). Every
value is checked when the grid is built; a bad one raises ``OccupancyError`` naming the field.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import numpy.typing as npt

from acousticdiffusion.angles import wrap
from acousticdiffusion.errors import OccupancyError

FRAMES = ("odom", "base_link")
MAX_SIDE = 2048
"""Cells per side at most (a 2048 x 2048 grid is 4 MiB)."""
OCCUPIED_THRESHOLD = 50
"""A cell with occupancy >= this (percent) is an obstacle."""
F64 = npt.NDArray[np.float64]


def _finite(name: str, v: object) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float, np.floating, np.integer)):
        raise OccupancyError(f"occupancy grid: `{name}` = {v!r} is not a number")
    f = float(v)
    if not math.isfinite(f):
        raise OccupancyError(f"occupancy grid: `{name}` = {v!r} is not finite")
    return f


@dataclasses.dataclass(frozen=True, eq=False)
class OccupancyGrid:
    stamp: float
    """Seconds on the runtime's time base (ODAS time); the age of the grid is measured from it."""
    frame: str
    resolution: float
    """Metres per cell, in (0, 10]."""
    origin: tuple[float, float, float]
    """Pose (x, y, yaw) of cell (0, 0)'s outer corner in ``frame``."""
    data: npt.NDArray[np.int8]
    """(height, width) int8: -1 unknown, 0..100 occupancy percent."""

    def __post_init__(self) -> None:
        _finite("stamp", self.stamp)
        if self.frame not in FRAMES:
            raise OccupancyError(f"occupancy grid: `frame` = {self.frame!r} must be one of {list(FRAMES)}")
        res = _finite("resolution", self.resolution)
        if not 0.0 < res <= 10.0:
            raise OccupancyError(f"occupancy grid: `resolution` = {self.resolution!r} must be in (0, 10] m")
        if not isinstance(self.origin, tuple) or len(self.origin) != 3:
            raise OccupancyError(f"occupancy grid: `origin` = {self.origin!r} must be (x, y, yaw)")
        for i, v in enumerate(self.origin):
            _finite(f"origin[{i}]", v)
        d = self.data
        if not isinstance(d, np.ndarray) or d.dtype != np.int8 or d.ndim != 2:
            raise OccupancyError(f"occupancy grid: `data` must be a 2-D int8 array, got "
                                 f"{getattr(d, 'dtype', type(d).__name__)} of shape {getattr(d, 'shape', '?')}")
        h, w = d.shape
        if not (1 <= h <= MAX_SIDE and 1 <= w <= MAX_SIDE):
            raise OccupancyError(f"occupancy grid: size {w} x {h} must be 1..{MAX_SIDE} cells per side")
        if d.size and (int(d.min()) < -1 or int(d.max()) > 100):
            bad = int(d[(d < -1) | (d > 100)][0])
            raise OccupancyError(f"occupancy grid: `data` value {bad} is outside -1..100")

    @property
    def width(self) -> int:
        return int(self.data.shape[1])

    @property
    def height(self) -> int:
        return int(self.data.shape[0])

    def in_odom(self, pose: tuple[float, float, float]) -> OccupancyGrid:
        """This grid in the odom frame; ``pose`` is base_link's odom pose at the grid's stamp (ignored for
        an odom grid)."""
        if self.frame == "odom":
            return self
        x, y, yaw = pose
        ox, oy, oyaw = self.origin
        c, s = math.cos(yaw), math.sin(yaw)
        return OccupancyGrid(self.stamp, "odom", self.resolution,
                             (x + c * ox - s * oy, y + s * ox + c * oy, wrap(yaw + oyaw)), self.data)

    def occupied_points(self, threshold: int = OCCUPIED_THRESHOLD) -> F64:
        """Centres (N, 2) of the occupied cells, in ``frame``."""
        rows, cols = np.nonzero(self.data >= threshold)
        gx = (cols + 0.5) * self.resolution
        gy = (rows + 0.5) * self.resolution
        ox, oy, oyaw = self.origin
        c, s = math.cos(oyaw), math.sin(oyaw)
        return np.stack([ox + c * gx - s * gy, oy + s * gx + c * gy], axis=1).astype(np.float64)


def to_robot(pose: tuple[float, float, float], xy: F64) -> F64:
    """Odom-frame points (N, 2) in the robot frame at ``pose``."""
    x, y, yaw = pose
    c, s = math.cos(yaw), math.sin(yaw)
    d = np.asarray(xy, dtype=np.float64).reshape(-1, 2) - (x, y)
    return np.stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]], axis=1)


def robot_centric(grid: OccupancyGrid | None, pose: tuple[float, float, float], size: int,
                  resolution: float) -> npt.NDArray[np.float32]:
    """The BEV occupancy channel ``[iy][ix]`` (cell centred at ``((ix - size/2 + 0.5) r, (iy - size/2 + 0.5) r)``
    in the robot frame at ``pose``, the field's layout): 1 where an occupied grid cell's centre falls,
    else 0. ``grid`` must be in the odom frame; ``None`` (no grid) is all free."""
    out = np.zeros((size, size), dtype=np.float32)
    if grid is None:
        return out
    if grid.frame != "odom":
        raise OccupancyError(f"robot_centric needs an odom-frame grid, got frame {grid.frame!r}")
    p = to_robot(pose, grid.occupied_points())
    ix = np.floor(p[:, 0] / resolution + size / 2).astype(np.int64)
    iy = np.floor(p[:, 1] / resolution + size / 2).astype(np.int64)
    ok = (ix >= 0) & (ix < size) & (iy >= 0) & (iy < size)
    out[iy[ok], ix[ok]] = 1.0
    return out


def clearance(points: npt.ArrayLike, obstacles: F64, reach: float = math.inf) -> F64:
    """Distance of each point (..., 2) to the nearest obstacle point (N, 2); ``inf`` with none.
    Obstacle points farther than ``reach`` from every query point are ignored (they cannot be nearest
    within ``reach``)."""
    q = np.asarray(points, dtype=np.float64)
    flat = q.reshape(-1, 2)
    if obstacles.shape[0] == 0 or flat.shape[0] == 0:
        return np.full(q.shape[:-1], np.inf)
    if math.isfinite(reach):
        lo, hi = flat.min(axis=0) - reach, flat.max(axis=0) + reach
        near = np.all((obstacles >= lo) & (obstacles <= hi), axis=1)
        obstacles = obstacles[near]
        if obstacles.shape[0] == 0:
            return np.full(q.shape[:-1], np.inf)
    d2 = ((flat[:, None, :] - obstacles[None, :, :]) ** 2).sum(axis=2)
    return np.sqrt(d2.min(axis=1)).reshape(q.shape[:-1])
