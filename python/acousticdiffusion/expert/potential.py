"""Potential-field expert with unicycle limits (TOML table ``[expert]``).

Attraction to the preferred caller (the HELP-designated, distressed caller first, a calm speaker
second, nothing when no speech source exists), repulsion from circular obstacles, and a unicycle
controller capped at 0.35 m/s and 0.50 rad/s (the paper's robot). ``rollout`` integrates it for 80
steps of 0.1 s (8 s of supervision); with no target the robot does not move.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import numpy.typing as npt

from acousticdiffusion.angles import wrap
from acousticdiffusion.scenes.scene import Obstacle, Scene, SceneSource
from acousticdiffusion.tomlconfig import load

F64 = npt.NDArray[np.float64]


@dataclasses.dataclass(frozen=True)
class ExpertConfig:
    v_max: float = 0.35
    """m/s (paper robot)."""
    w_max: float = 0.50
    """rad/s (paper robot)."""
    dt: float = 0.1
    steps: int = 80
    k_heading: float = 1.5
    """Angular gain on the heading error of the total force."""
    stop_radius_m: float = 0.6
    """Stop this close to the caller (the robot does not drive into people)."""
    slow_radius_m: float = 1.2
    k_rep: float = 0.35
    rep_radius_m: float = 0.9
    """Obstacles repel within this distance of their surface."""
    substeps: int = 5

    @classmethod
    def from_toml(cls, path: str | Path, section: str = "expert") -> ExpertConfig:
        return load(cls, path, section)

    def __post_init__(self) -> None:
        for name in ("v_max", "w_max", "dt", "k_heading", "rep_radius_m"):
            if not getattr(self, name) > 0:
                raise ValueError(f"ExpertConfig.{name} = {getattr(self, name)!r}: must be > 0")
        if self.steps < 1 or self.substeps < 1:
            raise ValueError(f"ExpertConfig.steps/substeps = {self.steps}/{self.substeps}: must be >= 1")


def preferred_target(sources: Sequence[SceneSource]) -> SceneSource | None:
    """Distress first (the caller), neutral speech second, nothing when no speech."""
    for role in ("caller", "competing"):
        for s in sources:
            if s.role == role:
                return s
    return None


def command(cfg: ExpertConfig, pose: tuple[float, float, float], target: tuple[float, float] | None,
            obstacles: Sequence[Obstacle]) -> tuple[float, float]:
    """(v, w) of the expert at ``pose`` (odom frame)."""
    if target is None:
        return 0.0, 0.0
    x, y, yaw = pose
    dx, dy = target[0] - x, target[1] - y
    d = math.hypot(dx, dy)
    if d <= cfg.stop_radius_m:
        return 0.0, 0.0
    fx, fy = dx / d, dy / d
    for ob in obstacles:
        ox, oy = x - ob.x, y - ob.y
        dc = max(math.hypot(ox, oy), 1e-6)
        ds = max(dc - ob.radius, 0.05)
        if ds < cfg.rep_radius_m:
            mag = cfg.k_rep * (1.0 / ds - 1.0 / cfg.rep_radius_m) / ds
            fx += mag * ox / dc
            fy += mag * oy / dc
    err = wrap(math.atan2(fy, fx) - yaw)
    w = max(-cfg.w_max, min(cfg.w_max, cfg.k_heading * err))
    speed = cfg.v_max * min(1.0, (d - cfg.stop_radius_m) / max(cfg.slow_radius_m - cfg.stop_radius_m, 1e-6))
    v = max(0.0, speed * math.cos(err)) if abs(err) < math.pi / 2 else 0.0
    return min(v, cfg.v_max), w


def step(pose: tuple[float, float, float], v: float, w: float, dt: float, substeps: int) -> tuple[float, float, float]:
    x, y, yaw = pose
    h = dt / substeps
    for _ in range(substeps):
        x += v * math.cos(yaw) * h
        y += v * math.sin(yaw) * h
        yaw += w * h
    return x, y, wrap(yaw)


def rollout(cfg: ExpertConfig, pose: tuple[float, float, float], target: tuple[float, float] | None,
            obstacles: Sequence[Obstacle], steps: int | None = None) -> tuple[F64, F64]:
    """Poses (steps, 3) after each 0.1 s step, and the commands (steps, 2) that produced them."""
    n = cfg.steps if steps is None else steps
    poses = np.zeros((n, 3))
    cmds = np.zeros((n, 2))
    p = pose
    for i in range(n):
        v, w = command(cfg, p, target, obstacles)
        p = step(p, v, w, cfg.dt, cfg.substeps)
        poses[i] = p
        cmds[i] = (v, w)
    return poses, cmds


def to_robot_frame(pose: tuple[float, float, float], xy: F64) -> F64:
    """Odom-frame points (..., 2) in the robot frame of ``pose``."""
    x, y, yaw = pose
    c, s = math.cos(yaw), math.sin(yaw)
    d = np.asarray(xy, dtype=np.float64)[..., :2] - (x, y)
    return np.stack([c * d[..., 0] + s * d[..., 1], -s * d[..., 0] + c * d[..., 1]], axis=-1)


def scene_expert(cfg: ExpertConfig, scene: Scene, pose: tuple[float, float, float]) -> F64:
    """The 80 expert waypoints (robot frame at ``pose``) for a scene."""
    tgt = preferred_target(scene.sources)
    poses, _ = rollout(cfg, pose, None if tgt is None else (tgt.x, tgt.y), scene.obstacles)
    return to_robot_frame(pose, poses[:, :2])
