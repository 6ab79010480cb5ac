"""Where each source appears to the microphone array, from the robot's poses (the ODAS array frame).

The array sits at the configured extrinsic (``OdasConfig``: 0.25 m behind, 0.30 m above base_link,
rotated 180 deg in yaw on the paper's robot); azimuth is counted in the array frame as ODAS reports it.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from acousticdiffusion.angles import wrap
from acousticdiffusion.odas.link_config import OdasConfig
from acousticdiffusion.scenes.scene import SceneSource

F64 = npt.NDArray[np.float64]


def array_directions(sources: Sequence[SceneSource], poses: npt.ArrayLike, odas: OdasConfig) -> tuple[F64, F64]:
    """Azimuth and elevation (K sources, N poses) in the array frame; ``poses`` (N, 3) odom x, y, yaw."""
    p = np.asarray(poses, dtype=np.float64).reshape(-1, 3)
    px, py, pyaw = p[:, 0], p[:, 1], p[:, 2]
    tx, ty, tz = odas.array_translation
    ax = px + np.cos(pyaw) * tx - np.sin(pyaw) * ty
    ay = py + np.sin(pyaw) * tx + np.cos(pyaw) * ty
    a_yaw = pyaw + odas.array_yaw
    az = np.zeros((len(sources), p.shape[0]))
    el = np.zeros_like(az)
    for i, s in enumerate(sources):
        dx, dy = s.x - ax, s.y - ay
        a = np.arctan2(dy, dx) - a_yaw
        az[i] = wrap(a)
        el[i] = np.arctan2(s.height - tz, np.hypot(dx, dy))
    return az, el
