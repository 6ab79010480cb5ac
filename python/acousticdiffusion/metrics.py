"""Trajectory metrics of the paper (Sec. IV-V, DESIGN.md section 9), in numpy.

All positions are robot-frame metres (x forward, y left); angles in radians unless named ``_deg``.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt


def wrap(angle: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """Wrap to (-pi, pi]."""
    a = np.asarray(angle, dtype=np.float64)
    return -np.remainder(-a + math.pi, 2 * math.pi) + math.pi


def endpoint_bearing_error(paths: npt.ArrayLike, targets: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """|bearing(end point) - bearing(target)| per window, radians in [0, pi]. paths (N, K, 2), targets (N, 2)."""
    p = np.asarray(paths, np.float64)[:, -1]
    t = np.asarray(targets, np.float64)
    return np.abs(wrap(np.arctan2(p[:, 1], p[:, 0]) - np.arctan2(t[:, 1], t[:, 0])))


def ade(paths: npt.ArrayLike, expert: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """Mean waypoint distance to the expert, per window."""
    return np.linalg.norm(np.asarray(paths, np.float64) - np.asarray(expert, np.float64), axis=-1).mean(-1)


def fde(paths: npt.ArrayLike, expert: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """Final waypoint distance to the expert, per window."""
    return np.linalg.norm(np.asarray(paths, np.float64)[:, -1] - np.asarray(expert, np.float64)[:, -1], axis=-1)


def roughness(paths: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """Mean squared second difference of the waypoints (m^2 per step^2), per window."""
    p = np.asarray(paths, np.float64)
    return (np.diff(p, n=2, axis=1) ** 2).sum(-1).mean(-1)


def displacement(paths: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """Distance of the end point from the robot, per window."""
    return np.linalg.norm(np.asarray(paths, np.float64)[:, -1], axis=-1)
