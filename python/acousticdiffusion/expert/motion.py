"""The robot's motion before a window: what odometry and the simulated ODAS see while it observes.

``expert``: the expert's own controller toward the preferred source with a random turn-rate
perturbation (a policy that is roughly right); ``turn``: turning in place (ODAS tracks lag and coast);
``wander``: a random smooth unicycle; ``still``. Speeds respect the expert's caps.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from acousticdiffusion.expert.potential import ExpertConfig, command, preferred_target, step
from acousticdiffusion.scenes.scene import Scene

ODOM_HZ = 100.0


def robot_motion(scene: Scene, expert: ExpertConfig, rng: np.random.Generator) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """Times (M,) from 0 and poses (M, 3) in the odom frame at ODOM_HZ over the scene's duration."""
    dt = 1.0 / ODOM_HZ
    m = int(math.floor(scene.duration_s * ODOM_HZ)) + 1
    poses = np.zeros((m, 3))
    p = scene.start
    tgt = preferred_target(scene.sources)
    target = None if tgt is None else (tgt.x, tgt.y)
    w_noise = 0.0
    turn_rate = float(rng.uniform(0.2, expert.w_max)) * (1 if rng.random() < 0.5 else -1)
    v_w = (float(rng.uniform(0.0, expert.v_max)), 0.0)
    for i in range(m):
        poses[i] = p
        w_noise += -w_noise * dt / 1.5 + 0.25 * math.sqrt(dt) * float(rng.normal())
        if scene.motion == "expert" and target is not None:
            v, w = command(expert, p, target, scene.obstacles)
            w += w_noise
        elif scene.motion == "turn":
            if rng.random() < dt / 3.0:
                turn_rate = -turn_rate
            v, w = 0.0, turn_rate
        elif scene.motion in ("wander", "expert"):
            if rng.random() < dt / 2.0:
                v_w = (float(rng.uniform(0.0, expert.v_max)), 0.0)
            v, w = v_w[0], 2.0 * w_noise
        else:
            v, w = 0.0, 0.0
        v = min(max(v, 0.0), expert.v_max)
        w = min(max(w, -expert.w_max), expert.w_max)
        p = step(p, v, w, dt, 1)
    return np.arange(m) * dt, poses
