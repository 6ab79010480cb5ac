"""Closed-loop trials (paper Table V): a planner drives the simulated robot through a scene.

Per trial: the scene's ODAS output is simulated hop by hop from the robot's actual poses
(``closedloop.world``), serialized as ODAS bytes and parsed back by the runtime's parser, pushed with
odometry and the (cached) recognitions into the runtime core, which replans at ``replan_period_s``
with the given planner; the robot follows each published path (pure pursuit under the speed caps).
Every planner sees the same scenes, start poses and simulator seeds; what ODAS reports then depends
on where each planner drives, as on a real robot.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from typing import Any

import numpy as np

from acousticdiffusion import _core
from acousticdiffusion.angles import wrap
from acousticdiffusion.dataset.config import SynthConfig
from acousticdiffusion.metrics import windowed_error
from acousticdiffusion.occupancy.lidar import scan_grid
from acousticdiffusion.runtime.config import LoopConfig
from acousticdiffusion.runtime.core import Plan, RuntimeCore
from acousticdiffusion.runtime.planner import Planner
from acousticdiffusion.scenes.library import Library
from acousticdiffusion.scenes.scene import Scene
from acousticdiffusion.closedloop.follower import FollowerConfig, PathFollower
from acousticdiffusion.closedloop.world import ClosedLoopWorld
from acousticdiffusion.odas.observations import SslObs, SstObs
from acousticdiffusion.windows.observations import OdomObs


@dataclasses.dataclass(frozen=True)
class TrialConfig:
    duration_s: float = 30.0
    replan_period_s: float = 0.65
    chunk_hops: int = 5
    seed: int = 0
    lidar_period_s: float = 0.1
    """The simulated lidar publishes its grid this often (0: no grid: the robot is blind)."""


@dataclasses.dataclass
class TrialResult:
    planner: str
    scene: int
    times: np.ndarray  # (P,) ODAS time of each plan
    errors_deg: np.ndarray  # (P,) bearing error of each plan to the caller
    compute_ms: np.ndarray  # (P,) planner compute of each plan
    poses: np.ndarray  # (M, 4) t, x, y, yaw of the robot
    final_distance_m: float
    start_distance_m: float
    blocked_hops: int
    plans: list[Plan]
    duration_s: float = 0.0
    hop_s: float = 0.008
    time_to_1m_s: float = math.nan
    last_bev: np.ndarray | None = None  # the last planning window's BEV stack (robot frame at last_pose)
    last_pose: tuple[float, float, float] | None = None

    def summary(self) -> dict[str, Any]:
        w = windowed_error(self.times, np.radians(self.errors_deg)) if self.times.size else np.zeros(0)
        return {"planner": self.planner, "scene": self.scene, "plans": int(self.times.size),
                "mean_error_deg": float(self.errors_deg.mean()) if self.errors_deg.size else float("nan"),
                "windowed_error_deg": float(np.degrees(w).mean()) if w.size else float("nan"),
                "windows": int(w.size), "windows_within_15deg": int((np.degrees(w) <= 15.0).sum()),
                "compute_mean_ms": float(self.compute_ms.mean()) if self.compute_ms.size else float("nan"),
                "final_distance_m": self.final_distance_m, "start_distance_m": self.start_distance_m,
                "blocked_hops": self.blocked_hops, "pressed_pct": self.pressed_pct,
                "bearing_change_median_deg": float(np.median(self.bearing_changes)) if self.bearing_changes.size else float("nan"),
                "time_to_1m_s": self.time_to_1m_s,
                "actions": {a: sum(p.action == a and not p.hold for p in self.plans) for a in ("path", "stay", "rotate")}}

    @property
    def pressed_pct(self) -> float:
        """Share of the trial's time spent pushing into an obstacle (refused hops), percent."""
        return 100.0 * self.blocked_hops * self.hop_s / self.duration_s if self.duration_s > 0 else float("nan")

    @property
    def bearing_changes(self) -> np.ndarray:
        return bearing_changes_deg(self.plans)


def end_bearing_odom(plan: Plan) -> float | None:
    """Odom-frame bearing of a path's end point from the plan's pose (None: no path, or under 5 cm)."""
    if plan.pose is None or plan.hold or plan.heading is None:
        return None
    return wrap(plan.pose[2] + plan.heading)


def bearing_changes_deg(plans: list[Plan]) -> np.ndarray:
    """|change| of the end-point bearing (odom frame) between successive plans that both hold a path."""
    b = [end_bearing_odom(p) for p in plans]
    return np.array([abs(math.degrees(wrap(b1 - b0))) for b0, b1 in zip(b, b[1:]) if b0 is not None and b1 is not None])


def plan_error_deg(plan: Plan, caller_xy: tuple[float, float]) -> float:
    """End-point bearing error of a plan to the caller, seen from the plan's pose; a plan that does
    not move (a hold, or under 5 cm) points where the robot faces."""
    assert plan.pose is not None
    x, y, yaw = plan.pose
    target = math.atan2(caller_xy[1] - y, caller_xy[0] - x) - yaw
    h = plan.heading
    return abs(math.degrees(wrap((0.0 if h is None else h) - target)))


def compute_ms(plan: Plan) -> float:
    s = plan.stages_ms
    return s["planner"] if "planner" in s else s.get("plan", float("nan"))


def run_trial(scene: Scene, library: Library, cfg: SynthConfig, planner: Planner, trial: TrialConfig,
              on_chunk: Callable[[ClosedLoopWorld], None] | None = None) -> TrialResult:
    callers = scene.by_role("caller")
    if not callers:
        raise ValueError(f"scene {scene.index} has no caller: closed-loop trials need one")
    caller = (callers[0].x, callers[0].y)
    world = ClosedLoopWorld(scene, library, cfg, with_audio=False)
    # the paper's fixed replanning period: no early replan on a new target (docs/runtime.md, Table V)
    loop = LoopConfig(replan_period_s=trial.replan_period_s, seed=trial.seed, replan_on_new_target=False,
                      min_replan_s=min(LoopConfig().min_replan_s, trial.replan_period_s))
    core = RuntimeCore(planner, loop=loop, windows=cfg.windows, odas=cfg.odas,
                       speech_threshold=library.speech_threshold, beta=library.beta,
                       max_age_s=1.0, obstacles_required=trial.lidar_period_s > 0)
    circles = np.array([(o.x, o.y, o.radius) for o in scene.obstacles], dtype=np.float64).reshape(-1, 3)
    next_scan = 0.0
    ex = cfg.expert
    follower = PathFollower(FollowerConfig(v_max=ex.v_max, w_max=ex.w_max))
    conf = cfg.odas.core_dict()
    parsers = {"ssl": _core.OdasStreamParser("ssl", config=conf), "sst": _core.OdasStreamParser("sst", config=conf)}
    plans: list[Plan] = []
    poses = [(0.0, *world.pose)]
    hop_s = world.hop_s
    while world.t < trial.duration_s:
        chunk = world.advance(trial.chunk_hops, follower.command)
        new: list[Plan] = []
        for ts, pose, ssl, sst in zip(chunk.timestamps.tolist(), chunk.poses, chunk.ssl, chunk.sst):
            new += core.push(OdomObs(ts * hop_s, float(pose[0]), float(pose[1]), float(pose[2])))
            for ev in parsers["ssl"].feed(ssl):
                if ev["type"] == "ssl":
                    new += core.push(SslObs.from_event(ev))
            for ev in parsers["sst"].feed(sst):
                if ev["type"] == "sst":
                    new += core.push(SstObs.from_event(ev))
        for r in chunk.recognitions:
            core.push(r)
        t_odas = float(chunk.timestamps[-1]) * hop_s
        if trial.lidar_period_s > 0 and t_odas >= next_scan:
            core.push(scan_grid(cfg.lidar, world.pose, circles, t_odas))
            next_scan = t_odas + trial.lidar_period_s
        for p in new:
            plans.append(p)
            if p.action == "rotate" and p.pose is not None:
                follower.set_rotate(p.rotate_rad, p.pose)
            else:
                follower.set_path(p.path, p.pose if p.pose is not None else world.pose)
        poses.append((world.t, *world.pose))
        if on_chunk is not None:
            on_chunk(world)
    live = [p for p in plans if p.pose is not None]
    pa = np.asarray(poses)
    d = np.hypot(pa[:, 1] - caller[0], pa[:, 2] - caller[1])
    lw = core.last_window
    near = np.nonzero(d <= 1.0)[0]
    return TrialResult(planner.name, scene.index, np.array([p.t for p in live], dtype=float),
                       np.array([plan_error_deg(p, caller) for p in live]), np.array([compute_ms(p) for p in live]),
                       pa, float(d[-1]), float(d[0]), world.blocked_hops, plans, world.t, hop_s,
                       float(pa[near[0], 0]) if near.size else math.nan,
                       None if lw is None else lw.arrays["bev"], None if lw is None else lw.pose)


def table5(results: dict[str, list[TrialResult]]) -> dict[str, Any]:
    """Per planner over its trials: mean error over all plans, mean windowed error, share of windows
    <= 15 deg, compute mean and P95 over all plans, final distance mean and median, median period."""
    out: dict[str, Any] = {}
    for name, trials in results.items():
        errs = np.concatenate([t.errors_deg for t in trials])
        comp = np.concatenate([t.compute_ms for t in trials])
        wins = [np.degrees(windowed_error(t.times, np.radians(t.errors_deg))) for t in trials if t.times.size]
        w = np.concatenate(wins) if wins else np.zeros(0)
        periods = np.concatenate([np.diff(t.times) for t in trials if t.times.size > 1])
        fd = np.array([t.final_distance_m for t in trials])
        out[name] = {"trials": len(trials), "plans": int(errs.size), "mean_error_deg": float(errs.mean()),
                     "windowed_error_deg": float(w.mean()) if w.size else float("nan"),
                     "windows_within_15deg_pct": float(100.0 * np.mean(w <= 15.0)) if w.size else float("nan"),
                     "compute_mean_ms": float(comp.mean()), "compute_p95_ms": float(np.percentile(comp, 95)),
                     "median_replan_period_ms": float(np.median(periods) * 1e3) if periods.size else float("nan"),
                     "final_distance_mean_m": float(fd.mean()), "final_distance_median_m": float(np.median(fd)),
                     "start_distance_mean_m": float(np.mean([t.start_distance_m for t in trials])),
                     "blocked_hops": int(sum(t.blocked_hops for t in trials)),
                     "pressed_pct": float(np.mean([t.pressed_pct for t in trials])),
                     "bearing_change_median_deg": float(np.median(np.concatenate([t.bearing_changes for t in trials])))
                     if any(t.bearing_changes.size for t in trials) else float("nan"),
                     "final_distance_per_trial": [float(x) for x in fd]}
    return out


PAPER_T5 = {"acousticdiffusion": {"mean_error_deg": 64.9, "windowed_error_deg": 47.2, "windows_within_15deg_pct": 32,
                                  "compute_mean_ms": 6.07, "compute_p95_ms": 12.67, "median_replan_period_ms": 645.7,
                                  "final_distance_mean_m": 2.48, "final_distance_median_m": 2.48},
            "astar": {"mean_error_deg": 98.2, "windowed_error_deg": 72.8, "windows_within_15deg_pct": 18,
                      "compute_mean_ms": 0.15, "compute_p95_ms": 0.23, "median_replan_period_ms": 682.1,
                      "final_distance_mean_m": 3.96, "final_distance_median_m": 3.42},
            "rrtstar": {"mean_error_deg": 90.4, "windowed_error_deg": 59.8, "windows_within_15deg_pct": 25,
                        "compute_mean_ms": 23.6, "compute_p95_ms": 25.2, "median_replan_period_ms": 682.1,
                        "final_distance_mean_m": 3.96, "final_distance_median_m": 3.42}}
