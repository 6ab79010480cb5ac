"""The classical baselines of the paper's Table V as runtime planners: A* and RRT* to the ODAS track.

As on the paper's robot: the goal is the preferred ODAS track (the same track id AcousticDiffusion's
window prefers, no separate source selection) at its reported robot-frame Cartesian coordinates,
i.e. the unit direction (``goal_distance_m`` = 1); start is the robot; the costmap is a 10 m x 10 m,
0.10 m grid centred on the robot, from the known obstacles inflated by the robot's radius. With no
preferred track (or no path) the planner publishes a zero-length path and the robot waits.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence

import numpy as np
import numpy.typing as npt

from acousticdiffusion import _core
from acousticdiffusion.expert.potential import to_robot_frame
from acousticdiffusion.runtime.planner import PlannerResult
from acousticdiffusion.scenes.scene import Obstacle
from acousticdiffusion.windows.builder import WindowInputs

Obstacles = Callable[[], Sequence[Obstacle]]
LETHAL = 255


def robot_costmap(pose: tuple[float, float, float], obstacles: Sequence[Obstacle], size_m: float = 10.0,
                  resolution: float = 0.1, inflation_m: float = 0.3) -> npt.NDArray[np.uint8]:
    """[row = y, col = x] costmap in the robot frame, cell (0, 0) at (-size/2, -size/2)."""
    n = int(round(size_m / resolution))
    c = (np.arange(n) + 0.5) * resolution - size_m / 2
    gx, gy = np.meshgrid(c, c)
    grid = np.zeros((n, n), dtype=np.uint8)
    for o in obstacles:
        ox, oy = to_robot_frame(pose, np.array([o.x, o.y]))
        grid[np.hypot(gx - ox, gy - oy) <= o.radius + inflation_m] = LETHAL
    grid[np.hypot(gx, gy) <= 1.5 * resolution] = 0  # the robot's own cells: it is where it is
    return grid


class GridBaseline:
    def __init__(self, kind: str, obstacles: Obstacles, goal_distance_m: float = 1.0, size_m: float = 10.0,
                 resolution: float = 0.1, inflation_m: float = 0.3, seed: int = 0) -> None:
        if kind not in ("astar", "rrtstar"):
            raise ValueError(f"baseline kind must be 'astar' or 'rrtstar', got {kind!r}")
        self.name = kind
        self.obstacles = obstacles
        self.goal_distance_m = goal_distance_m
        self.size_m, self.resolution, self.inflation_m = size_m, resolution, inflation_m
        origin = (-size_m / 2, -size_m / 2)
        self.planner = (_core.AStarPlanner(resolution=resolution, origin=origin) if kind == "astar"
                        else _core.RrtStarPlanner(resolution=resolution, origin=origin, seed=seed))
        self._last_bearing: dict[int, float] = {}

    def goal(self, window: WindowInputs) -> tuple[float, float] | None:
        for t in window.tracks:
            self._last_bearing[t.track_id] = t.bearing
        tid = window.preferred_track
        if tid is None or tid not in self._last_bearing:
            return None
        b = self._last_bearing[tid]
        return self.goal_distance_m * math.cos(b), self.goal_distance_m * math.sin(b)

    def plan(self, window: WindowInputs, rng: np.random.Generator) -> PlannerResult:
        t0 = time.perf_counter()
        goal = self.goal(window)
        empty = np.zeros((0, 2), np.float32)
        if goal is None:
            return PlannerResult(empty, None, 0.0, {"planner": (time.perf_counter() - t0) * 1e3})
        cm = robot_costmap(window.pose, self.obstacles(), self.size_m, self.resolution, self.inflation_m)
        t1 = time.perf_counter()
        gx, gy = goal
        n = cm.shape[0]
        for _ in range(int(self.goal_distance_m / self.resolution)):  # a goal inside an obstacle: back off along the ray
            col, row = int((gx + self.size_m / 2) / self.resolution), int((gy + self.size_m / 2) / self.resolution)
            if 0 <= row < n and 0 <= col < n and cm[row, col] != LETHAL:
                break
            gx, gy = gx * 0.9, gy * 0.9
        else:  # the whole ray is blocked: wait for the next plan
            return PlannerResult(empty, goal, 0.0, {"costmap": (t1 - t0) * 1e3, "planner": 0.0})
        if self.name == "astar":
            res = self.planner.plan(cm, (0.0, 0.0), (gx, gy))
        else:
            res = self.planner.plan(cm, (0.0, 0.0), (gx, gy), seed=int(rng.integers(0, 2**31)))
        t2 = time.perf_counter()
        path = np.asarray(res.points, np.float32) if res.found else empty
        return PlannerResult(path, goal, 0.0, {"costmap": (t1 - t0) * 1e3, "planner": (t2 - t1) * 1e3})
