"""A simulated robot's path tracking: pure pursuit on the latest published path, under speed caps.

The runtime publishes each path in the robot frame of the tick it planned at, together with the
odometry pose of that tick; the follower anchors it in the odom frame with that pose, so a path keeps
meaning the same place while the robot moves. An empty path (a hold, a stay) stops the robot; a
rotate turns it in place.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import numpy.typing as npt

from acousticdiffusion.angles import wrap

F64 = npt.NDArray[np.float64]


@dataclasses.dataclass(frozen=True)
class FollowerConfig:
    v_max: float = 0.35
    """m/s (the paper's robot)."""
    w_max: float = 0.5
    """rad/s."""
    lookahead_m: float = 0.4
    k_heading: float = 1.5
    goal_tolerance_m: float = 0.05
    """Stop this close to the path's end."""

    def __post_init__(self) -> None:
        for name in ("v_max", "w_max", "lookahead_m", "k_heading", "goal_tolerance_m"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"FollowerConfig.{name} must be finite and > 0, got {v}")


def to_odom(pose: tuple[float, float, float], path_robot: npt.ArrayLike) -> F64:
    """Robot-frame points (K, 2) at ``pose`` -> odom frame."""
    x, y, yaw = pose
    p = np.asarray(path_robot, dtype=np.float64).reshape(-1, 2)
    c, s = math.cos(yaw), math.sin(yaw)
    return np.stack([x + c * p[:, 0] - s * p[:, 1], y + s * p[:, 0] + c * p[:, 1]], axis=1)


class PathFollower:
    def __init__(self, config: FollowerConfig | None = None) -> None:
        self.config = config or FollowerConfig()
        self.path: F64 = np.zeros((0, 2))
        self._progress = 0
        self._turn_to: float | None = None

    def set_path(self, path_robot: npt.ArrayLike, pose: tuple[float, float, float]) -> None:
        """A new path (robot frame at ``pose``); an empty one holds the robot still."""
        self.path = to_odom(pose, path_robot)
        self._progress = 0
        self._turn_to = None

    def set_rotate(self, rotate_rad: float, pose: tuple[float, float, float]) -> None:
        """Turn in place to ``rotate_rad`` (robot frame at ``pose``), then stand still."""
        self.path = np.zeros((0, 2))
        self._progress = 0
        self._turn_to = wrap(pose[2] + rotate_rad)

    def command(self, pose: tuple[float, float, float]) -> tuple[float, float]:
        """(v, w) toward the lookahead point; (0, 0) on a hold or at the end of the path."""
        cfg = self.config
        if self._turn_to is not None:
            err = wrap(self._turn_to - pose[2])
            if abs(err) < math.radians(3.0):
                return 0.0, 0.0
            return 0.0, max(-cfg.w_max, min(cfg.w_max, cfg.k_heading * err))
        if self.path.shape[0] == 0:
            return 0.0, 0.0
        x, y, yaw = pose
        d = np.hypot(self.path[:, 0] - x, self.path[:, 1] - y)
        # progress only moves forward: the nearest point from the last progress on
        self._progress += int(np.argmin(d[self._progress:]))
        end = self.path[-1]
        to_end = math.hypot(end[0] - x, end[1] - y)
        if to_end < cfg.goal_tolerance_m:
            return 0.0, 0.0
        ahead = np.nonzero(d[self._progress:] >= cfg.lookahead_m)[0]
        tx, ty = self.path[self._progress + ahead[0]] if ahead.size else end
        err = wrap(math.atan2(ty - y, tx - x) - yaw)
        w = max(-cfg.w_max, min(cfg.w_max, cfg.k_heading * err))
        v = cfg.v_max * max(0.0, math.cos(err)) * min(1.0, to_end / cfg.lookahead_m)
        return (v if abs(err) < math.pi / 2 else 0.0), w
