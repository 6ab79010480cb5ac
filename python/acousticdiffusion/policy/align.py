"""Post-sampling heading alignment (paper Sec. III-C, DESIGN.md section 7).

Among eligible tracks with attraction posterior >= 0.05, take the bearing nearest the path's heading
within a 30 deg gate, and rotate every waypoint about the robot by the difference.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from acousticdiffusion.angles import wrap


def path_heading(path: npt.NDArray[np.floating], min_distance: float = 0.05) -> float | None:
    """Bearing of the path's end point from the robot (None for a path that barely moves)."""
    end = np.asarray(path, dtype=np.float64)[-1]
    if math.hypot(end[0], end[1]) < min_distance:
        return None
    return math.atan2(end[1], end[0])


def align_heading(path: npt.NDArray[np.floating], bearings: npt.ArrayLike, attraction: npt.ArrayLike,
                  min_attraction: float = 0.05, gate_rad: float = math.radians(30.0)
                  ) -> tuple[npt.NDArray[np.float32], float]:
    """Rotate ``path`` (K, 2, robot frame) onto the nearest eligible bearing; returns (path, angle)."""
    p = np.asarray(path, dtype=np.float64)
    b = np.asarray(bearings, dtype=np.float64).reshape(-1)
    w = np.asarray(attraction, dtype=np.float64).reshape(-1)
    if b.shape != w.shape:
        raise ValueError(f"bearings ({b.shape}) and attraction ({w.shape}) must have the same length")
    heading = path_heading(p)
    eligible = w >= min_attraction
    if heading is None or not eligible.any():
        return p.astype(np.float32), 0.0
    diff = wrap(b[eligible] - heading)
    k = int(np.argmin(np.abs(diff)))
    if abs(diff[k]) > gate_rad:
        return p.astype(np.float32), 0.0
    d = float(diff[k])
    c, s = math.cos(d), math.sin(d)
    rot = np.array([[c, -s], [s, c]])
    return (p @ rot.T).astype(np.float32), d
