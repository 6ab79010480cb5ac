"""Choosing the path to drive among K sampled candidates (docs/runtime.md "Candidate selection").

``CandidatePlanner`` draws ``k`` trajectories for a window in one batched ONNX call per DDIM step
(``policy.sampler.sample_candidates``), aligns each one's heading as the paper does, rejects those
that pass closer than ``robot_radius_m`` to an occupied cell of the window's occupancy grid, and
scores the rest by the share of the caller belief (the ATTRACT field) they reach, by how far they
leave the path being driven (the previous plan, shifted by the time since it was made; forgotten when
the preferred track changes, so a newly recognized caller is not held back by the old target) and by
the angle between their end point and the recognizer's preferred caller (``target_weight``; its
bearing where ODAS last accepted it, ``WindowInputs.target``). Then:

* every candidate collides: a ``rotate`` (turn in place toward the belief's bearing; turning cannot
  hit anything for a round robot), with the reason;
* the chosen path barely moves (``stay_below_m``: the policy's "no caller" answer) and no track
  attracts: the rest of the last plan while it is at most ``silent_keep_s`` old (a caller who fell
  silent is still there), else an explicit ``stay``, instead of a few centimetres pointing anywhere;
* the belief is confident (ATTRACT confidence >= ``confident_min``): the path is re-timed so it is
  driven at ``v_max`` (its shape unchanged; it ends earlier and the robot waits at its end);
* ``keep_previous``: the rest of the path being driven, from its waypoint nearest the robot, competes
  with the K draws (refused when the caller changed, it collides or ended, or the robot is off it or
  held up), so a steady caller gets agreeing plans;
* opt-in ``turn_first_deg``: with no path being driven, a caller more than that off the heading gets a
  ``rotate`` toward its bearing before anything is sampled.

Optional, measured in docs/results.md: ``warm_start`` (SDEdit from the shifted previous plan) and
``inpaint_prefix`` (the first waypoints, what the robot drives until the next plan, are fixed to the
previous plan's). The planner keeps the previous plan, so it is deterministic given the same inputs.
"""

from __future__ import annotations

import dataclasses
import math
import time
from pathlib import Path

import numpy as np
import numpy.typing as npt

from acousticdiffusion.angles import wrap
from acousticdiffusion.field import ATTRACT, READOUT_FIELDS
from acousticdiffusion.occupancy.grid import clearance
from acousticdiffusion.policy.align import align_heading
from acousticdiffusion.policy.data import policy_inputs
from acousticdiffusion.policy.onnx_runtime import OnnxPolicy
from acousticdiffusion.policy.sampler import sample_candidates
from acousticdiffusion.runtime.planner import PlannerResult, TimedBackend, attraction_posterior
from acousticdiffusion.tomlconfig import ConfigError, check_int, check_numbers, load
from acousticdiffusion.windows import layout as L
from acousticdiffusion.windows.builder import WindowInputs

F64 = npt.NDArray[np.float64]
F32 = npt.NDArray[np.float32]
_CONF = READOUT_FIELDS.index("confidence")
_BEARING = READOUT_FIELDS.index("bearing")


@dataclasses.dataclass(frozen=True)
class CandidateConfig:
    """TOML ``[candidates]``; ``enabled = false`` is the paper's planner (one draw, aligned, no checks)."""

    enabled: bool = True
    k: int = 8
    """Candidates drawn per plan (one batched call per DDIM step)."""
    robot_radius_m: float = 0.25
    """Clearance a candidate must keep from every occupied cell (the runtime's ``[obstacles]`` value wins)."""
    mass_radius_m: float = 1.0
    """Belief mass reached: the ATTRACT belief within this distance of the candidate's end point."""
    mass_weight: float = 1.0
    consistency_weight: float = 0.25
    """Score penalty per metre of mean distance from the path being driven."""
    target_weight: float = 2.0
    """Score penalty per radian by which a candidate's end-point bearing is more than ``target_tolerance_deg``
    off the preferred ATTRACT track's bearing (the recognizer's choice of caller; 0: off, the belief mass
    alone decides)."""
    target_tolerance_deg: float = 30.0
    """Within this of the preferred track's bearing the target term is 0: it rejects candidates that head
    for another voice, and leaves the choice among those toward the caller to the belief and consistency
    (one tick's ODAS bearing is noisier than the belief)."""
    target_max_age_s: float = 2.0
    """How long after it was last accepted (ODAS's activity flickers) the preferred track's bearing counts."""
    silent_keep_s: float = 8.0
    """When no track attracts any more (the caller fell silent and ODAS ended its track), keep driving the
    previous plan toward the caller for up to this long after it was made, instead of a ``stay`` (0: off)."""
    turn_first_deg: float = 0.0
    """When the preferred caller's bearing (fresh as for the target term) is more than this off the robot's
    heading, turn in place toward it (a ``rotate``) instead of driving a wide arc around (0: off)."""
    warm_start: bool = False
    warm_t: int = 50
    """Warm start: the previous plan is noised to this timestep (of 100) and denoised from there."""
    inpaint_prefix: int = 0
    """Waypoints (0.1 s each) fixed to the previous plan while sampling (0: off)."""
    carry_noise: bool = False
    """Candidate 0 of each plan starts from the noise of the previous plan's chosen candidate (same
    target); the others draw fresh noise. Works with every sampler (the one-step student included)."""
    keep_previous: bool = True
    """The rest of the path being driven (same target, still moving, collision-free, the robot on it and
    keeping up) joins the K drawn candidates and is scored like them (its consistency penalty is only
    the follower's lag): a fresh draw replaces it only when it reaches more belief by more than the
    consistency term."""
    stay_below_m: float = 0.1
    """A chosen path whose farthest point is closer than this is an explicit ``stay``."""
    confident_min: float = 0.35
    """ATTRACT readout confidence from which the path is driven at ``v_max``."""
    v_max: float = 0.35
    align: bool = True
    min_attraction: float = 0.05
    gate_deg: float = 30.0

    def __post_init__(self) -> None:
        check_int("candidates", self, "k", 1, 64)
        check_int("candidates", self, "inpaint_prefix", 0, L.TRAJ_STEPS - 1)
        check_int("candidates", self, "warm_t", 1, 99)
        check_numbers("candidates", self, "robot_radius_m", "mass_radius_m", "v_max", "gate_deg")
        check_numbers("candidates", self, "mass_weight", "consistency_weight", "stay_below_m", "confident_min",
                      "min_attraction", "target_weight", "target_tolerance_deg", "target_max_age_s", "silent_keep_s",
                      "turn_first_deg", strict=False)
        if self.turn_first_deg > 180.0:
            raise ConfigError(f"[candidates] `turn_first_deg` = {self.turn_first_deg!r}: must be in [0, 180] (0: off)")

    @classmethod
    def from_toml(cls, path: str | Path, section: str = "candidates") -> CandidateConfig:
        return load(cls, path, section)


def _cell_centres() -> F64:
    c = (np.arange(L.BEV_SIZE) - L.BEV_SIZE / 2 + 0.5) * L.BEV_RESOLUTION
    xs, ys = np.meshgrid(c, c)  # [iy][ix]
    return np.stack([xs, ys], axis=-1)


_CENTRES = _cell_centres()


def belief(bev: npt.ArrayLike) -> F64:
    """The ATTRACT belief (cells sum to 1) from the window's normalized field channel."""
    v = np.exp(L.BEV_LOGODDS_SCALE * np.asarray(bev, dtype=np.float64)[ATTRACT])
    return v / v.sum()


def mass_reached(ends: F64, p: F64, radius: float) -> F64:
    """Per end point (K, 2): the belief within ``radius`` of it."""
    d2 = ((_CENTRES[None] - ends[:, None, None, :]) ** 2).sum(axis=-1)
    return (p[None] * (d2 <= radius * radius)).sum(axis=(1, 2))


def preferred_bearing(window: WindowInputs, max_age_s: float) -> float | None:
    """Robot-frame bearing of the window's preferred ATTRACT track where it was last accepted (the newest
    tick's, age 0, when it is among its tracks), if that is at most ``max_age_s`` old; else None."""
    tg = window.target
    return tg.bearing if tg is not None and tg.age_s <= max_age_s else None


def bearing_off(ends: F64, bearing: float, min_distance: float = 0.05) -> F64:
    """Per end point (K, 2): |angle| (radians) between its bearing from the robot and ``bearing``; pi for
    an end point closer than ``min_distance`` (a path that barely moves points nowhere)."""
    ends = np.asarray(ends, dtype=np.float64)
    off = np.abs(wrap(np.arctan2(ends[:, 1], ends[:, 0]) - bearing))
    return np.where(np.hypot(ends[:, 0], ends[:, 1]) < min_distance, math.pi, off)


def to_odom(pose: tuple[float, float, float], pts: F64) -> F64:
    x, y, yaw = pose
    c, s = math.cos(yaw), math.sin(yaw)
    return np.stack([x + c * pts[..., 0] - s * pts[..., 1], y + s * pts[..., 0] + c * pts[..., 1]], axis=-1)


def to_robot(pose: tuple[float, float, float], pts: F64) -> F64:
    x, y, yaw = pose
    c, s = math.cos(yaw), math.sin(yaw)
    d = pts - np.array([x, y])
    return np.stack([c * d[..., 0] + s * d[..., 1], -s * d[..., 0] + c * d[..., 1]], axis=-1)


def retime(path: F64, speed: float, dt: float = 0.1) -> F64:
    """The same polyline (from the robot at the origin) re-sampled at ``speed`` x ``dt`` per waypoint; once
    its length is used up the waypoints stay at its end."""
    pts = np.vstack([np.zeros((1, 2)), np.asarray(path, dtype=np.float64)])
    seg = np.hypot(*np.diff(pts, axis=0).T)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    want = np.minimum(speed * dt * np.arange(1, path.shape[0] + 1), s[-1])
    return np.stack([np.interp(want, s, pts[:, 0]), np.interp(want, s, pts[:, 1])], axis=1)


def _tail_here(path_odom: F64, start: int, pose: tuple[float, float, float]) -> F64:
    """An odom-frame path from waypoint ``start`` on, padded with its end point to its length, in the
    robot frame at ``pose``."""
    rest = path_odom[start:]
    rest = np.vstack([rest, np.repeat(rest[-1:], path_odom.shape[0] - rest.shape[0], axis=0)])
    return to_robot(pose, rest)


@dataclasses.dataclass
class _Previous:
    t: float
    path_odom: F64  # (horizon, 2) the chosen path, odom frame
    target: int | None  # the preferred track it was planned for
    noise: F32  # (horizon, 2) the starting noise of the chosen candidate


class CandidatePlanner:
    """The exported policy with K candidates, collision rejection and selection (``Planner`` interface)."""

    name = "acousticdiffusion"

    def __init__(self, policy: OnnxPolicy, cfg: CandidateConfig, robot_radius_m: float | None = None) -> None:
        if policy.sampler.onestep and (cfg.warm_start or cfg.inpaint_prefix):
            raise ConfigError("[candidates] `warm_start` / `inpaint_prefix` need a diffusion sampler: set "
                              "[runtime] sampler = \"ddim16\" (the one-step student has no intermediate steps)")
        self.policy = policy
        self.cfg = cfg
        self.radius = cfg.robot_radius_m if robot_radius_m is None else robot_radius_m
        self._prev: _Previous | None = None
        self._turning = False  # the last plan was a turn-first rotate

    def _rest_of_previous(self, window: WindowInputs) -> F64 | None:
        """The previous plan from the current tick on, in the current robot frame (horizon, 2), padded with
        its end point; None without one or when it is over."""
        p = self._prev
        if p is None:
            return None
        shift = int(round((window.t - p.t) / L.TICK_S))
        if shift < 0 or shift >= p.path_odom.shape[0]:
            return None
        return _tail_here(p.path_odom, shift, window.pose)

    def _rest_from_here(self, window: WindowInputs, tolerance_m: float = 0.15, max_lag_s: float = 0.5) -> F64 | None:
        """The previous plan from its point nearest the robot on (the follower may lag the plan's clock a
        little), in the current robot frame (horizon, 2), padded with its end point; None when there is
        none, the robot is more than ``tolerance_m`` off it, or it lags the plan's clock by more than
        ``max_lag_s`` (held up: an obstacle the grid does not show, a wheel stuck)."""
        p = self._prev
        if p is None:
            return None
        d = np.hypot(p.path_odom[:, 0] - window.pose[0], p.path_odom[:, 1] - window.pose[1])
        j = int(np.argmin(d))
        clock = int(round((window.t - p.t) / L.TICK_S))
        if d[j] > tolerance_m or j < min(clock, p.path_odom.shape[0] - 1) - int(round(max_lag_s / L.TICK_S)):
            return None
        return _tail_here(p.path_odom, j, window.pose)

    def _previous_here(self, window: WindowInputs) -> F64 | None:
        """The rest of the previous plan while the preferred track is the one it was planned for."""
        if self._prev is None or self._prev.target != window.preferred_track:
            return None  # a new target (or none any more): nothing to stay consistent with
        return self._rest_of_previous(window)

    def _collision_free(self, window: WindowInputs, paths: F64) -> npt.NDArray[np.bool_]:
        """Per robot-frame path (K, horizon, 2): it keeps ``robot_radius_m`` from every occupied cell of the
        window's grid (a robot already closer may leave along a path that gets no closer); all free
        without a grid."""
        if window.grid is None:
            return np.ones(paths.shape[0], dtype=bool)
        occ = window.grid.occupied_points()
        here = float(clearance(np.array([window.pose[:2]]), occ)[0])
        need = min(self.radius, here - 0.02)
        return clearance(to_odom(window.pose, paths), occ, reach=self.radius + 0.5).min(axis=1) >= need

    def _silent_keep(self, window: WindowInputs) -> tuple[F64, float] | None:
        """The rest of the previous plan and its age while it is at most ``silent_keep_s`` old, still moves
        and keeps clear of the window's grid; else None."""
        cfg = self.cfg
        if self._prev is None or cfg.silent_keep_s <= 0 or window.t - self._prev.t > cfg.silent_keep_s:
            return None
        rest = self._rest_of_previous(window)
        if rest is None or float(np.hypot(rest[:, 0], rest[:, 1]).max()) < cfg.stay_below_m:
            return None  # over, or already at its end
        if not self._collision_free(window, rest[None])[0]:
            return None
        return rest, window.t - self._prev.t

    def plan(self, window: WindowInputs, rng: np.random.Generator) -> PlannerResult:
        cfg = self.cfg
        target = preferred_bearing(window, cfg.target_max_age_s)
        if (cfg.turn_first_deg > 0 and target is not None and abs(target) > math.radians(cfg.turn_first_deg)
                and (self._prev is None or self._turning)):
            self._prev, self._turning = None, True
            return PlannerResult(np.zeros((0, 2), np.float32), None, 0.0, {"select": 0.0}, action="rotate",
                                 rotate_rad=float(target),
                                 reason=f"the caller (track {window.preferred_track}) is {math.degrees(target):.0f} deg "
                                        f"off the heading: turning in place first")
        self._turning = False
        timed = TimedBackend(self.policy)
        t0 = time.perf_counter()
        ins = policy_inputs({k: np.asarray(v)[None] for k, v in window.arrays.items()}, self.policy.cfg.occupancy)
        prev = self._previous_here(window)
        warm = prev if (cfg.warm_start and prev is not None) else None
        prefix = prev[:cfg.inpaint_prefix] if (cfg.inpaint_prefix and prev is not None) else None
        pcfg = self.policy.cfg
        noise = rng.standard_normal((cfg.k, pcfg.horizon, pcfg.action_dim)).astype(np.float32)
        if cfg.carry_noise and prev is not None and self._prev is not None:  # prev: self._prev still applies
            noise[0] = self._prev.noise
        paths, source = sample_candidates(timed, pcfg, self.policy.stats, ins["bev"], ins["doa"], ins["ego"],
                                          ins["latent"], cfg.k, rng, warm=warm, warm_t=cfg.warm_t, prefix=prefix,
                                          sampler=self.policy.sampler, noise=noise)
        t1 = time.perf_counter()
        cands = paths.astype(np.float64)
        angles = np.zeros(cfg.k)
        if cfg.align and window.tracks:
            bearings = np.array([t.bearing for t in window.tracks])
            post = attraction_posterior(window.tracks)
            for i in range(cfg.k):
                a, angles[i] = align_heading(cands[i], bearings, post, cfg.min_attraction, math.radians(cfg.gate_deg))
                cands[i] = a
        kept_i = -1  # index of the rest of the driven path among the candidates, -1: none
        rest = self._rest_from_here(window) if (cfg.keep_previous and prev is not None) else None
        if rest is not None and float(np.hypot(rest[:, 0], rest[:, 1]).max()) >= cfg.stay_below_m:
            kept_i = cands.shape[0]
            cands = np.concatenate([cands, rest[None]])
            angles = np.append(angles, 0.0)
        free = self._collision_free(window, cands)
        readout = np.asarray(window.arrays["readout"], dtype=np.float64)[ATTRACT]
        t2 = time.perf_counter()
        stages = {"encoder": timed.encoder_s * 1e3, "denoiser": timed.denoiser_s * 1e3,
                  "ddim": ((t1 - t0) - timed.encoder_s - timed.denoiser_s) * 1e3}
        src = (float(source[0]), float(source[1]))
        if not free.any():
            self._prev = None
            stages["select"] = (time.perf_counter() - t1) * 1e3
            bearing = float(readout[_BEARING])
            return PlannerResult(np.zeros((0, 2), np.float32), src, 0.0, stages, action="rotate", rotate_rad=bearing,
                                 reason=f"every one of {cfg.k} candidates passes within {self.radius:.2f} m of an "
                                        f"obstacle: turning toward the belief ({math.degrees(bearing):.0f} deg)")
        score = cfg.mass_weight * mass_reached(cands[:, -1], belief(window.arrays["bev"]), cfg.mass_radius_m)
        if prev is not None and cfg.consistency_weight > 0:
            score = score - cfg.consistency_weight * np.hypot(*(cands - prev[None]).transpose(2, 0, 1)).mean(axis=1)
        if target is not None and cfg.target_weight > 0:
            excess = np.maximum(bearing_off(cands[:, -1], target) - math.radians(cfg.target_tolerance_deg), 0.0)
            score = score - cfg.target_weight * excess
        score = np.where(free, score, -np.inf)
        best = int(np.argmax(score))
        path = cands[best]
        stages["select"] = (time.perf_counter() - t2) * 1e3
        reach = float(np.hypot(path[:, 0], path[:, 1]).max())
        if reach < cfg.stay_below_m and not any(t.attract for t in window.tracks):
            kept = self._silent_keep(window)
            if kept is not None:
                rest, age = kept
                return PlannerResult(rest.astype(np.float32), src, 0.0, stages, candidates=int(cfg.k),
                                     rejected=int((~free[: cfg.k]).sum()),
                                     reason=f"no caller heard: driving on the plan of {age:.1f} s ago toward its "
                                            f"last bearing")
            self._prev = None
            return PlannerResult(np.zeros((0, 2), np.float32), src, 0.0, stages, action="stay",
                                 reason=f"stay: no caller (the policy's path reaches {reach:.2f} m)")
        if best == kept_i:  # timed when it was chosen; it is now the plan being driven, from here
            assert self._prev is not None
            self._prev = _Previous(window.t, to_odom(window.pose, path), self._prev.target, self._prev.noise)
            return PlannerResult(path.astype(np.float32), src, 0.0, stages, candidates=int(cfg.k),
                                 rejected=int((~free[: cfg.k]).sum()),
                                 reason=f"kept the path being driven: none of {cfg.k} fresh draws scores higher")
        if readout[_CONF] >= cfg.confident_min:
            path = retime(path, cfg.v_max)
        self._prev = _Previous(window.t, to_odom(window.pose, path), window.preferred_track, noise[best].copy())
        return PlannerResult(path.astype(np.float32), src, float(angles[best]), stages,
                             candidates=int(cfg.k), rejected=int((~free[: cfg.k]).sum()))
