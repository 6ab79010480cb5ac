"""The window builder: ticks in, field updated, windows out (one implementation for dataset and robot).

Per tick (``apply``): the odometry increment since the previous tick (in the previous robot frame)
drives ``BevField.predict``; roles of the tick's tracks come from their latest recognitions through
the recognizer's ``assign_roles`` (tracks not yet recognized are NEUTRAL with no speech evidence);
accepted SSL potentials go to the agnostic channel, accepted SST tracks to ATTRACT or NEUTRAL, with
``kappa_for_strength`` of energy / activity; the tick's tokens, pose and preferred latent enter the
history. ``window()`` renders the field and returns the arrays of ``layout`` for the current tick.
"""

from __future__ import annotations

import dataclasses
import math
from collections import deque
from collections.abc import Iterable
from pathlib import Path

import numpy as np
import numpy.typing as npt

from acousticdiffusion.angles import wrap
from acousticdiffusion.field import ATTRACT, NEUTRAL, FieldConfig
from acousticdiffusion.occupancy.grid import OccupancyGrid, robot_centric
from acousticdiffusion.recognizer.roles import Role, assign_roles
from acousticdiffusion.tomlconfig import load
from acousticdiffusion.windows import layout as L
from acousticdiffusion.windows.assembler import TickObs

F32 = npt.NDArray[np.float32]


_FIELD = FieldConfig()  # the window field's defaults are the field's own, not copies of them


@dataclasses.dataclass(frozen=True)
class WindowConfig:
    """TOML table ``[windows]``: the window field. Every default is ``FieldConfig``'s; the grid is the
    layout's (``BEV_SIZE`` x ``BEV_RESOLUTION``) and other field settings keep ``FieldConfig`` defaults."""

    half_life_s: float = _FIELD.half_life_s
    kappa_min: float = _FIELD.kappa_min
    kappa_max: float = _FIELD.kappa_max
    strength_floor: float = _FIELD.strength_floor
    effective_sample_factor: float = _FIELD.effective_sample_factor
    min_range: float = _FIELD.min_range
    max_range: float = _FIELD.max_range

    @classmethod
    def from_toml(cls, path: str | Path, section: str = "windows") -> WindowConfig:
        return load(cls, path, section)

    def field_config(self) -> FieldConfig:
        return dataclasses.replace(_FIELD, size=L.BEV_SIZE, resolution=L.BEV_RESOLUTION, **dataclasses.asdict(self))


@dataclasses.dataclass(frozen=True)
class TrackView:
    """An accepted SST track of the last tick, with its navigation role (for heading alignment and baselines)."""

    track_id: int
    bearing: float  # robot frame, radians
    activity: float
    attract: bool
    preference: float  # 0 for NEUTRAL


@dataclasses.dataclass(frozen=True)
class TargetView:
    """Where the preferred ATTRACT track was last heard: ODAS's activity flickers between ticks, so the
    caller is often missing from the newest tick's accepted tracks while the recognizer still prefers it."""

    track_id: int
    bearing: float  # robot frame of the window's tick, radians (its odom-frame bearing when last accepted)
    age_s: float  # since the tick it was last accepted at


@dataclasses.dataclass(frozen=True)
class WindowInputs:
    """One window's policy inputs (layout.INPUT_ARRAYS) at tick ``k``."""

    k: int
    t: float
    pose: tuple[float, float, float]  # odom pose at the tick
    arrays: dict[str, np.ndarray]
    preferred_track: int | None
    tracks: tuple[TrackView, ...] = ()
    grid: OccupancyGrid | None = None
    """The odom-frame occupancy grid the ``occupancy`` array was rendered from (None: no grid, free)."""
    target: TargetView | None = None
    """The preferred track's last accepted bearing (None: no preferred track, or never accepted yet)."""


_HEARD_MAX = 64  # tracks whose last accepted bearing is remembered


def _rel(p0: tuple[float, float, float], p1: tuple[float, float, float]) -> tuple[float, float, float]:
    """p1 in the frame of p0."""
    c, s = math.cos(p0[2]), math.sin(p0[2])
    dx, dy = p1[0] - p0[0], p1[1] - p0[1]
    return c * dx + s * dy, -s * dx + c * dy, wrap(p1[2] - p0[2])


class WindowBuilder:
    def __init__(self, config: WindowConfig, speech_threshold: float, beta: float) -> None:
        self.config = config
        self.speech_threshold = speech_threshold
        self.beta = beta
        self.field = config.field_config().build()
        self._pose: tuple[float, float, float] | None = None
        self._k: int | None = None
        self._t = 0.0
        self._tokens: deque[F32] = deque(maxlen=L.DOA_HISTORY)
        self._poses: deque[tuple[float, float, float]] = deque(maxlen=L.EGO_HISTORY)
        self._rays: tuple[list[float], list[float], list[int]] = ([], [], [])
        self._latent: F32 | None = None
        self._preferred: int | None = None
        self._views: tuple[TrackView, ...] = ()
        self._heard: dict[int, tuple[float, float]] = {}  # track -> (time, odom-frame bearing) last accepted
        self._grid: OccupancyGrid | None = None

    @property
    def ticks(self) -> int:
        return len(self._poses)

    @property
    def tracks(self) -> tuple[TrackView, ...]:
        """The accepted tracks of the newest applied tick, with their roles."""
        return self._views

    @property
    def tick_time(self) -> float | None:
        """ODAS time of the newest applied tick (None before the first)."""
        return self._t if self._k is not None else None

    @property
    def pose(self) -> tuple[float, float, float] | None:
        """Odom pose of the newest applied tick (None before the first)."""
        return self._pose

    def set_occupancy(self, grid: OccupancyGrid | None) -> None:
        """The local occupancy grid the next windows render (odom frame; None: no grid, space is free)."""
        if grid is not None and grid.frame != "odom":
            raise ValueError(f"the window builder takes odom-frame grids, got frame {grid.frame!r}")
        self._grid = grid

    @property
    def preferred_track(self) -> int | None:
        """The ATTRACT track ranked first at the newest applied tick (None when no track attracts)."""
        return self._preferred

    def apply(self, tick: TickObs) -> None:
        if tick.pose is None:
            raise ValueError(f"tick {tick.k}: no odometry at or before t = {tick.t:.3f} s")
        if self._k is not None and tick.k <= self._k:
            raise ValueError(f"tick {tick.k} applied after tick {self._k}")
        if self._pose is not None and self._k is not None:
            dx, dy, dyaw = _rel(self._pose, tick.pose)
            self.field.predict(dx, dy, dyaw, (tick.k - self._k) * L.TICK_S)
        self._pose, self._k, self._t = tick.pose, tick.k, tick.t

        evidence = {tid: (r.speech_logit, r.distress_prob) for tid, r in tick.recognitions.items()}
        roles = assign_roles(evidence, self.speech_threshold, self.beta) if evidence else {}
        theta: list[float] = []
        kappa: list[float] = []
        chan: list[int] = []
        if tick.ssl is not None:
            for az, e, ok in zip(tick.ssl.azimuth.tolist(), tick.ssl.energy.tolist(), tick.ssl.accepted.tolist()):
                if ok:
                    theta.append(az)
                    kappa.append(self.field.kappa_for_strength(e))
                    chan.append(0)
        tokens = np.zeros((L.DOA_SLOTS, L.DOA_FEATURES), dtype=np.float32)
        slot_ts = [-1] * L.DOA_SLOTS
        views: list[TrackView] = []
        for tr in tick.tracks:
            if not tr.accepted:
                continue
            role = roles.get(tr.track_id)
            attract = role is not None and role.role is Role.ATTRACT
            views.append(TrackView(tr.track_id, tr.azimuth, tr.activity, attract, role.preference if role else 0.0))
            theta.append(tr.azimuth)
            kappa.append(self.field.kappa_for_strength(tr.activity))
            chan.append(ATTRACT if attract else NEUTRAL)
            if 0 <= tr.slot < L.DOA_SLOTS and tr.timestamp > slot_ts[tr.slot]:
                slot_ts[tr.slot] = tr.timestamp
                rec = tick.recognitions.get(tr.track_id)
                logit = 0.0 if rec is None else max(-L.SPEECH_LOGIT_CLIP, min(L.SPEECH_LOGIT_CLIP, rec.speech_logit))
                tokens[tr.slot] = (math.cos(tr.azimuth), math.sin(tr.azimuth), tr.elevation, tr.activity,
                                   1.0 if attract else 0.0, logit, role.preference if role else 0.0, 1.0)
        if theta:
            self.field.observe(np.asarray(theta), np.asarray(kappa), np.asarray(chan, dtype=np.int64))
        self._rays = (theta, kappa, chan)
        self._views = tuple(views)
        for v in views:
            self._heard[v.track_id] = (tick.t, wrap(tick.pose[2] + v.bearing))
        if len(self._heard) > _HEARD_MAX:  # ODAS numbers tracks without end: keep the most recent ones
            for tid in sorted(self._heard, key=lambda i: self._heard[i][0])[:len(self._heard) - _HEARD_MAX]:
                del self._heard[tid]
        self._tokens.append(tokens)
        self._poses.append(tick.pose)
        best = [r for r in roles.values() if r.rank == 0 and r.role is Role.ATTRACT]
        if best:
            self._preferred = best[0].track_id
            self._latent = np.asarray(tick.recognitions[self._preferred].latent, dtype=np.float32)
        else:
            self._preferred, self._latent = None, None

    def run(self, ticks: Iterable[TickObs]) -> None:
        for t in ticks:
            self.apply(t)

    def window(self) -> WindowInputs:
        """The policy inputs at the last applied tick."""
        if self._pose is None or self._k is None:
            raise ValueError("no tick applied yet")
        f = self.field
        f.render()
        view = np.array(f.view(), dtype=np.float32, copy=True)
        mx = view.reshape(3, -1).max(axis=1)[:, None, None]
        norm = np.clip((view - mx) / L.BEV_LOGODDS_SCALE, -1.0, 0.0)
        theta, kappa, chan = self._rays
        if theta:
            rays = np.asarray(f.ray_maps(np.asarray(theta), np.asarray(kappa), np.asarray(chan, dtype=np.int64)), dtype=np.float32)
            rays = np.clip(rays, 0.0, 1.0)  # the core's fast exp can exceed 1 by a few ulp-scale 1e-6
        else:
            rays = np.zeros((3, L.BEV_SIZE, L.BEV_SIZE), dtype=np.float32)
        bev = np.concatenate([norm, rays]).astype(np.float32)
        doa = np.zeros((L.DOA_HISTORY, L.DOA_SLOTS, L.DOA_FEATURES), dtype=np.float32)
        toks = list(self._tokens)
        doa[L.DOA_HISTORY - len(toks):] = np.stack(toks)
        ego = np.zeros((L.EGO_HISTORY, 3), dtype=np.float32)
        poses = list(self._poses)
        poses = [poses[0]] * (L.EGO_HISTORY - len(poses)) + poses  # before the first tick: held still
        for i, p in enumerate(poses):
            ego[i] = _rel(self._pose, p)
        arrays = {
            "bev": bev,
            "doa": doa,
            "ego_pose": ego,
            "readout": np.asarray(f.readout_array(), dtype=np.float32),
            "latent": self._latent.copy() if self._latent is not None else np.zeros(L.LATENT_DIM, dtype=np.float32),
            "latent_mask": np.float32(1.0 if self._latent is not None else 0.0),
            "occupancy": robot_centric(self._grid, self._pose, L.BEV_SIZE, L.BEV_RESOLUTION),
        }
        for name, arr in arrays.items():
            shape, dtype = L.ARRAYS[name]
            if np.shape(arr) != shape:
                raise AssertionError(f"window array {name} has shape {np.shape(arr)}, layout says {shape}")
        return WindowInputs(self._k, self._t, self._pose, arrays, self._preferred, self._views, self._grid,
                            self.target())

    def target(self) -> TargetView | None:
        """The preferred ATTRACT track's bearing when it was last accepted, in the newest tick's robot frame
        (None without a preferred track, or before it was first accepted)."""
        if self._preferred is None or self._pose is None or self._preferred not in self._heard:
            return None
        t, odom_bearing = self._heard[self._preferred]
        return TargetView(self._preferred, wrap(odom_bearing - self._pose[2]), self._t - t)
