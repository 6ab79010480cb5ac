"""The deterministic runtime loop: observations in (ODAS time base), plans out.

``RuntimeCore.push(obs)`` takes one input (``SslObs``, ``SstObs``, ``OdomObs``, ``RecognitionObs``,
``Health``, ``TrackReset`` or ``OccupancyGrid``), feeds it to the shared window builder (10 Hz ticks, at most the latest observation per
track per tick) and, when the newest tick is at least ``replan_period_s`` after the last plan (or
``min_replan_s`` after it when the preferred ATTRACT track has changed to another one), builds the
window, asks the planner for a path and returns the ``Plan``. ``Health(ok=False)`` returns a hold
(zero-length path, with the reason) at once and suppresses planning until ``Health(ok=True)``.

Nothing here reads a clock to decide anything (wall time is only measured for the latency report), so
the same inputs in the same order give the same plans: the live service logs exactly these inputs and
``replay`` feeds them back.
"""

from __future__ import annotations

import dataclasses
import math
import time
from typing import Any, Union

import numpy as np
import numpy.typing as npt

from acousticdiffusion.field import ATTRACT, READOUT_FIELDS
from acousticdiffusion.odas.link_config import OdasConfig
from acousticdiffusion.policy.align import path_heading
from acousticdiffusion.runtime.config import LoopConfig
from acousticdiffusion.occupancy.grid import OccupancyGrid
from acousticdiffusion.runtime.continuity import TrackContinuity
from acousticdiffusion.runtime.observer import TickObserver, TickView
from acousticdiffusion.runtime.obstacles import ObstacleState
from acousticdiffusion.runtime.planner import Planner
from acousticdiffusion.windows.builder import WindowConfig, WindowInputs
from acousticdiffusion.odas.observations import SslObs, SstObs
from acousticdiffusion.windows.observations import OdomObs, RecognitionObs
from acousticdiffusion.windows.online import OnlineWindows

F32 = npt.NDArray[np.float32]


@dataclasses.dataclass(frozen=True)
class Health:
    """The service's verdict on its inputs: ``ok=False`` holds the robot, with ``reason``."""

    ok: bool
    reason: str = ""


@dataclasses.dataclass(frozen=True)
class TrackReset:
    """ODAS restarted: its track ids start again, so recognitions of the old ids must not carry over."""

    reason: str = "ODAS restarted"


Input = Union[SslObs, SstObs, OdomObs, RecognitionObs, Health, TrackReset, OccupancyGrid]


@dataclasses.dataclass(frozen=True)
class FieldEstimate:
    """The belief field's caller estimate (ATTRACT channel readout, robot frame)."""

    x: float
    y: float
    bearing: float
    range: float
    confidence: float


@dataclasses.dataclass(frozen=True)
class Plan:
    seq: int
    k: int | None  # tick of the window (None for a hold before any tick)
    t: float | None  # ODAS time of that tick
    pose: tuple[float, float, float] | None  # odom pose at the tick; the path is in this robot frame
    path: F32  # (K, 2); (0, 2) for a hold
    hold: bool
    reason: str
    planner: str
    preferred_track: int | None = None
    field: FieldEstimate | None = None
    source: tuple[float, float] | None = None
    aligned_rad: float = 0.0
    stages_ms: dict[str, float] = dataclasses.field(default_factory=dict)
    action: str = "path"
    """``path``, or with an empty path: ``stay`` (no caller) or ``rotate`` (turn in place to ``rotate_rad``)."""
    rotate_rad: float = 0.0

    @property
    def heading(self) -> float | None:
        """Bearing of the path's end point (robot frame), None for a hold or a path that barely moves."""
        return path_heading(self.path) if self.path.shape[0] else None

    def to_json(self) -> dict[str, Any]:
        return {
            "type": "hold" if self.hold else self.action, "seq": self.seq, "k": self.k, "t": self.t,
            "pose": list(self.pose) if self.pose else None, "planner": self.planner, "reason": self.reason,
            "dt": 0.1, "path": self.path.astype(np.float64).tolist(), "preferred_track": self.preferred_track,
            "field": dataclasses.asdict(self.field) if self.field else None,
            "source": list(self.source) if self.source else None, "aligned_rad": self.aligned_rad,
            "stages_ms": self.stages_ms, **({"rotate_rad": self.rotate_rad} if self.action == "rotate" else {}),
        }


_READOUT = {name: i for i, name in enumerate(READOUT_FIELDS)}


def field_estimate(window: WindowInputs) -> FieldEstimate:
    r = np.asarray(window.arrays["readout"], dtype=np.float64)[ATTRACT]
    return FieldEstimate(*(float(r[_READOUT[n]]) for n in ("cx", "cy", "bearing", "range", "confidence")))


class RuntimeCore:
    """The loop: ``loop`` (TOML ``[runtime]``) sets replanning, track continuity and the sampling seed;
    ``windows`` / ``odas`` the window field and the ODAS time base; the recognizer's speech threshold
    and ``beta`` turn recognitions into roles; ``observer`` (optional, ``runtime/observer.py``) is told
    of every input, its plans and the newest tick."""

    def __init__(self, planner: Planner, *, loop: LoopConfig, windows: WindowConfig, odas: OdasConfig,
                 speech_threshold: float, beta: float, max_age_s: float = 1.0, obstacles_required: bool = False,
                 observer: TickObserver | None = None) -> None:
        self.observer = observer
        self.loop = loop
        self.planner = planner
        self.min_replan_s = loop.min_replan_s if loop.replan_on_new_target else None
        self.replan_period_s = loop.replan_period_s
        self.seed = loop.seed
        self.online = OnlineWindows(windows, odas, speech_threshold, beta)
        self.seq = 0
        self.held: str | None = None  # the reason while held
        self._last_plan_t: float | None = None
        self._applied_before = 0
        self.last_window: WindowInputs | None = None
        self.last_apply_ms = 0.0
        self.obstacles = ObstacleState(max_age_s, obstacles_required)
        self.continuity = TrackContinuity(math.radians(loop.inherit_within_deg), loop.inherit_for_s,
                                          odas.hop_size / odas.sample_rate)

    @property
    def ticks_applied(self) -> int:
        """10 Hz ticks applied to the field so far (the service times the input that closes one)."""
        return self.online.ticks_applied

    @property
    def skipped_before_odom(self) -> int:
        """Ticks skipped because ODAS ran before the first odometry sample (a normal start-up order)."""
        return self.online.skipped_before_odom

    def push(self, obs: Input) -> list[Plan]:
        if self.observer is None:
            return self._consume(obs)
        ticks = self.online.ticks_applied
        plans = self._consume(obs)
        self.observer.on_push(obs, plans, self._tick_view() if self.online.ticks_applied != ticks else None)
        return plans

    def _tick_view(self) -> TickView | None:
        tick = self.online.last_tick
        if tick is None or tick.pose is None:
            return None
        field = self.online.builder.field

        def belief() -> F32:
            field.render()
            return np.array(field.view(), dtype=np.float32)

        recs = {tid: (r.speech_logit, r.distress_prob) for tid, r in tick.recognitions.items()}
        return TickView(tick.k, tick.t, tick.pose, self.online.builder.tracks, recs, tick.ssl, self.online.preferred_track,
                        self.held, belief)

    def _consume(self, obs: Input) -> list[Plan]:
        t0 = time.perf_counter()
        if isinstance(obs, SslObs):
            self.online.push_ssl(obs)
        elif isinstance(obs, SstObs):
            for r in self.continuity.on_sst(obs, self.online.odom):
                self.online.push_recognition(r)
            self.online.push_sst(obs)
        elif isinstance(obs, OdomObs):
            self.online.push_odom(obs)
        elif isinstance(obs, RecognitionObs):
            self.continuity.on_recognition(obs)
            self.online.push_recognition(obs)
            return []
        elif isinstance(obs, Health):
            return self._health(obs)
        elif isinstance(obs, OccupancyGrid):
            self.online.set_occupancy(self.obstacles.push(obs, self.online.odom))
            return []
        elif isinstance(obs, TrackReset):
            self.online.forget_recognitions()
            self.continuity.reset()
            return []
        else:
            raise TypeError(f"not a runtime input: {type(obs).__name__}")
        self.last_apply_ms = (time.perf_counter() - t0) * 1e3
        return self._maybe_plan()

    def _health(self, h: Health) -> list[Plan]:
        if h.ok:
            if self.held is not None:
                self.held = None
                self._last_plan_t = None  # plan at the next tick
            return []
        if self.held == h.reason:
            return []
        self.held = h.reason
        w = self.last_window
        plan = Plan(self.seq, w.k if w else None, w.t if w else None, w.pose if w else None, np.zeros((0, 2), np.float32),
                    True, h.reason, self.planner.name)
        self.seq += 1
        return [plan]

    def _period(self) -> float:
        """The replanning period for the newest tick: shortened to ``min_replan_s`` when the preferred
        track is a different one than at the last plan."""
        pref = self.online.preferred_track
        last = self.last_window.preferred_track if self.last_window is not None else None
        if self.min_replan_s is not None and pref is not None and pref != last:
            return self.min_replan_s
        return self.replan_period_s

    def _maybe_plan(self) -> list[Plan]:
        applied = self.online.ticks_applied
        if applied == self._applied_before:
            return []
        self._applied_before = applied
        if self.held is not None:
            return []
        t = self.online.tick_time
        assert t is not None
        if self._last_plan_t is not None and t < self._last_plan_t + self._period() - 1e-9:
            return []
        stale = self.obstacles.hold_reason(t)
        if stale is not None:
            self.online.set_occupancy(None)
            self._last_plan_t = t
            w = self.last_window
            plan = Plan(self.seq, None, t, w.pose if w else None,  # at this tick (the last window's pose)
                        np.zeros((0, 2), np.float32), True, stale, self.planner.name)
            self.seq += 1
            return [plan]
        t0 = time.perf_counter()
        w = self.online.window()
        t1 = time.perf_counter()
        res = self.planner.plan(w, np.random.default_rng([self.seed, self.seq]))
        stages = {"apply": self.last_apply_ms, "window": (t1 - t0) * 1e3, **res.stages_ms,
                  "plan": (time.perf_counter() - t1) * 1e3}
        self.last_window = w
        self._last_plan_t = t
        plan = Plan(self.seq, w.k, w.t, w.pose, res.path, False, res.reason, self.planner.name, w.preferred_track,
                    field_estimate(w), res.source, res.aligned_rad, stages, res.action, res.rotate_rad)
        self.seq += 1
        return [plan]
