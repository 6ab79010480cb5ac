"""The live runtime (``acousticdiffusion run``): ODAS and odometry in, paths out, until stopped.

One loop thread owns the core. Each turn it takes the ODAS link's events (the compiled listener
reads the sockets on its own threads), stamps them on the ODAS time base (``TimeBase``), feeds the
separated audio to the recognizer worker (its own thread: recognition never delays a tick), drains
odometry and finished recognitions, checks health and pushes everything into ``RuntimeCore`` in one
order, which the run log records. Plans go to the publisher as they come; while an input is stale or
ODAS is disconnected the core holds (a zero-length path with the reason, re-sent every replanning
period) and planning resumes when the inputs return. Latency is kept per stage; a status line is
logged every ``status_every_s``.
"""

from __future__ import annotations

import dataclasses
import datetime as dt
import logging
import threading
import time
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from acousticdiffusion.odas.live import (
    AudioEvent,
    ConnectionEvent,
    ErrorEvent,
    OdasLink,
)
from acousticdiffusion.runtime.build import build_core, load_stage
from acousticdiffusion.resources import resolve_model
from acousticdiffusion.runtime.config import RuntimeConfig
from acousticdiffusion.runtime.core import Health, Input, Plan, TrackReset
from acousticdiffusion.runtime.latency import LatencyStats
from acousticdiffusion.runtime.odometry import OdometryFeed, OdomSample
from acousticdiffusion.runtime.publish import PathPublisher
from acousticdiffusion.runtime.recognition import RecognitionWorker
from acousticdiffusion.runtime.runlog import RunLog
from acousticdiffusion.runtime.timebase import TimeBase
from acousticdiffusion.odas.observations import SslObs, SstObs
from acousticdiffusion.windows.observations import OdomObs

log = logging.getLogger(__name__)


class _Odometry(Protocol):
    def drain(self) -> list[OdomSample]: ...
    def close(self) -> None: ...


class _Publisher(Protocol):
    def publish(self, msg: dict[str, Any]) -> None: ...
    def close(self) -> None: ...


def _versions() -> dict[str, str]:
    import numpy
    import onnxruntime

    import acousticdiffusion

    return {"acousticdiffusion": getattr(acousticdiffusion, "__version__", "?"), "numpy": numpy.__version__,
            "onnxruntime": onnxruntime.__version__}


class RuntimeService:
    def __init__(self, cfg: RuntimeConfig, run_dir: str | Path | None = None, record_audio: bool = True) -> None:
        self.cfg = cfg
        self.stage = load_stage(cfg)
        self.core = build_core(cfg, self.stage)
        self.timebase = TimeBase(cfg.odas.hop_size, cfg.odas.sample_rate)
        self.latency = LatencyStats()
        self.plans: list[Plan] = []
        self.errors = 0
        self.health = Health(False, "starting")
        self._hold_kind = "starting"
        self._stop = threading.Event()
        self._last_odas: float | None = None
        self._last_odom: float | None = None
        self._pending_odom: OdomSample | None = None
        self._down: set[str] = set()
        self._hold_sent = 0.0
        self._warned_no_ids = False
        ros = cfg.odometry.transport == "ros2" or cfg.publish.transport == "ros2"
        self._ros = None
        if ros:
            from acousticdiffusion.runtime.ros2 import Ros2Bridge

            self._ros = Ros2Bridge(cfg.odometry.topic, cfg.publish.topic, cfg.publish.frame_id)
        self.odometry: _Odometry = self._ros if cfg.odometry.transport == "ros2" else OdometryFeed(cfg.odometry)  # type: ignore[assignment]
        self.publisher: _Publisher = self._ros if cfg.publish.transport == "ros2" else PathPublisher(cfg.publish)  # type: ignore[assignment]
        self.link = OdasLink(cfg.odas_listener, cfg.odas)
        self._json_streams = [s for s in ("ssl", "sst") if self.link.ports().get(s) is not None]
        self.worker = RecognitionWorker(self.stage)
        self.runlog: RunLog | None = None
        if run_dir is None and cfg.runtime.log_dir:
            stamp = Path(cfg.runtime.log_dir) / dt.datetime.now().strftime("%Y%m%d-%H%M%S")
            run_dir, n = stamp, 1
            while run_dir.exists():  # two runs within one second get their own folders
                n += 1
                run_dir = stamp.with_name(f"{stamp.name}-{n}")
        if run_dir is not None:
            self.runlog = RunLog(run_dir, self._meta(), record_audio=record_audio)
            log.info("run log: %s", run_dir)

    # ---- information ------------------------------------------------------------------------------
    def _meta(self) -> dict[str, Any]:
        pol = getattr(self.core.planner, "policy", None)
        return {"format": "acousticdiffusion-runlog/1", "started": dt.datetime.now().isoformat(timespec="seconds"),
                "config": {f.name: dataclasses.asdict(getattr(self.cfg, f.name)) for f in dataclasses.fields(self.cfg)},
                "policy": str(resolve_model(self.cfg.runtime.policy)), "policy_step": pol.meta.get("step") if pol else None,
                "recognizer_backend": self.stage.recognizer.backend.name,
                "speech_threshold": self.stage.speech_threshold, "beta": self.stage.beta, "versions": _versions()}

    def ports(self) -> dict[str, int | None]:
        p = dict(self.link.ports())
        p["odometry"] = getattr(self.odometry, "port", None)
        p["publish"] = getattr(self.publisher, "port", None)
        return p

    def latency_summary(self) -> dict[str, Any]:
        return {"stages": self.latency.summary(), "recognizer": self.worker.latency.summary(),
                "recognizer_dropped": self.worker.dropped, "plans": len(self.plans), "errors": self.errors,
                "odas_restarts": self.timebase.restarts}

    # ---- the loop ---------------------------------------------------------------------------------
    def _push(self, obs: Input) -> None:
        if self.runlog is not None:
            self.runlog.input(obs)
        t0 = time.perf_counter()
        ticks_before = self.core.ticks_applied
        try:
            plans = self.core.push(obs)
        except Exception:  # a bad input must not stop the robot's runtime; it is logged with its traceback
            self.errors += 1
            log.exception("runtime core rejected an input (%s)", type(obs).__name__)
            return
        for plan in plans:
            msg = plan.to_json()
            self.publisher.publish(msg)
            if self.runlog is not None:
                self.runlog.plan(msg)
            self.plans.append(plan)
            self.latency.add_all(plan.stages_ms)
            if plan.hold:
                self._hold_sent = time.monotonic()
                log.warning("hold: %s", plan.reason)
        if self.core.ticks_applied != ticks_before:
            # end to end for the input that closed a tick: ingest, field, and the plan when one was due
            self.latency.add("tick", (time.perf_counter() - t0) * 1e3)

    def _on_event(self, ev: Any, wall: float) -> None:
        if isinstance(ev, SslObs):
            self._last_odas = wall
            ts = self.timebase.message("ssl", ev.timestamp, wall)
            self._push(dataclasses.replace(ev, timestamp=ts))
        elif isinstance(ev, SstObs):
            self._last_odas = wall
            restarts = self.timebase.restarts
            ts = self.timebase.message("sst", ev.timestamp, wall)
            if self.timebase.restarts != restarts:  # ODAS restarted: track ids start again
                self.stage.reset()
                self.worker.new_generation()
                self._push(TrackReset())
            self._push(dataclasses.replace(ev, timestamp=ts))
        elif isinstance(ev, AudioEvent):
            if ev.stream != "separated":
                return  # postfiltered audio is not used
            ts = self.timebase.message(ev.stream, ev.timestamp, wall)
            if self.runlog is not None:
                self.runlog.audio(np.round(ev.samples.T * 32768.0).clip(-32768, 32767).astype("<i2").tobytes())
            if ev.track_ids is None:
                if not self._warned_no_ids:
                    log.warning("separated audio without SST track ids (a reconnect that is not an ODAS restart); "
                                "those hops are not recognized")
                    self._warned_no_ids = True
                return
            self.worker.submit(self.stage.feed(ev.track_ids, ev.samples), ts * self.timebase.hop_s)
        elif isinstance(ev, ConnectionEvent):
            if ev.connected:
                self._down.discard(ev.stream)
            else:
                self._down.add(ev.stream)
        elif isinstance(ev, ErrorEvent):
            self.errors += 1

    def _odometry(self) -> None:
        for s in self.odometry.drain():
            self._last_odom = s.wall
            if not self.timebase.anchored:
                self._pending_odom = s  # the latest, placed on the ODAS time base once ODAS speaks
                continue
            self._push(OdomObs(self.timebase.now(s.wall), s.x, s.y, s.yaw))
        if self._pending_odom is not None and self.timebase.anchored:
            s, self._pending_odom = self._pending_odom, None
            self._push(OdomObs(self.timebase.now(s.wall), s.x, s.y, s.yaw))

    def _input_problem(self, wall: float) -> tuple[str, str]:
        """(kind, reason) of the first stale or missing input, ("", "") when every input is healthy. The
        kind names the hold; the reason adds how long, so it changes while the hold stays the same."""
        rt = self.cfg.runtime
        streams = self._json_streams
        if self._last_odas is None:
            return "odas-wait", "waiting for ODAS"
        if any(s in self._down for s in streams):
            return "odas-down", "ODAS " + "/".join(s for s in streams if s in self._down) + " disconnected"
        if wall - self._last_odas > rt.odas_stale_s:
            return "odas-stale", f"no ODAS message for {wall - self._last_odas:.2f} s"
        if self._last_odom is None:
            return "odom-wait", "waiting for odometry"
        if wall - self._last_odom > rt.odom_stale_s:
            return "odom-stale", f"no odometry for {wall - self._last_odom:.2f} s"
        return "", ""

    def _check_health(self, wall: float) -> None:
        rt = self.cfg.runtime
        kind, reason = self._input_problem(wall)
        ok = not kind
        if ok != self.health.ok or (not ok and (self.core.held is None or kind != self._hold_kind)):
            self.health = Health(ok, reason)
            self._hold_kind = kind
            if ok:
                log.info("inputs healthy: planning")
            self._push(self.health)
        elif not ok and wall - self._hold_sent >= rt.replan_period_s and self.plans and self.plans[-1].hold:
            self.publisher.publish(self.plans[-1].to_json())  # re-send the hold for controllers that missed it
            self._hold_sent = wall

    def stop(self) -> None:
        self._stop.set()

    def run(self, duration_s: float | None = None) -> dict[str, Any]:
        """Run until ``stop()`` (or ``duration_s``); returns the latency summary."""
        start = time.monotonic()
        last_status = start
        try:
            while not self._stop.is_set():
                ev = self.link.next_event(0.01)
                events = [] if ev is None else [ev, *self.link.poll()]
                for e in events:
                    self._on_event(e, time.monotonic())
                self._odometry()
                for r in self.worker.drain():
                    self._push(r)
                now = time.monotonic()
                self._check_health(now)
                if self.runlog is not None:
                    self.runlog.maybe_flush()
                if now - last_status >= self.cfg.runtime.status_every_s:
                    last_status = now
                    self._status()
                if duration_s is not None and now - start >= duration_s:
                    break
        finally:
            self.close()
        return self.latency_summary()

    def _status(self) -> None:
        s = self.latency.summary()
        tick = s.get("tick_with_plan", {})
        log.info("status: %s; %d plans; replan mean %.1f ms, P95 %.1f ms; recognizer dropped %d; errors %d",
                 "ok" if self.health.ok else f"HOLD ({self.health.reason})", len(self.plans),
                 tick.get("mean_ms", float("nan")), tick.get("p95_ms", float("nan")), self.worker.dropped, self.errors)

    def close(self) -> None:
        summary = self.latency_summary()
        parts: list[Any] = []
        for part in (self.worker, self.link, self.odometry, self.publisher):
            if all(part is not q for q in parts):
                parts.append(part)
        for part in parts:
            try:
                part.close()
            except Exception:  # closing must finish even when one part is already broken
                log.exception("closing %s", type(part).__name__)
        if self.runlog is not None:
            self.runlog.close(summary)
            self.runlog = None
