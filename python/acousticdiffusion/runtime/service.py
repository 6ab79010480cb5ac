"""The live runtime (``acousticdiffusion run``): ODAS and odometry in, paths out, until stopped.

One loop thread owns the core. Each turn it takes the ODAS link's events (the compiled listener
reads the sockets on its own threads), stamps them on the ODAS time base (``TimeBase``), feeds the
separated audio to the recognizer worker (its own thread: recognition never delays a tick), drains
odometry and finished recognitions, checks health and pushes everything into ``RuntimeCore`` in one
order, which the run log records. Plans go to the publisher as they come; while an input is stale,
missing or disconnected (every configured ODAS stream the runtime uses: SSL, SST, separated audio;
and odometry) the core holds (a zero-length path with the reason, re-sent every replanning period)
and planning resumes when the inputs return. Latency is kept per stage; a status line is logged
every ``status_every_s``.

Nothing one input does can stop the loop: an exception while handling an event or a step of the
loop is logged (rate-limited, with its traceback) and the loop goes on; bad ODAS input (malformed
messages, implausible timeStamps, connections that wait) is logged with its reason, the first of
each kind at once. Sockets are bound before the models load, so a port that cannot be bound is
reported at once.
"""

from __future__ import annotations

import dataclasses
import datetime as dt
import logging
import math
import threading
import time
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from acousticdiffusion.odas.live import (
    AudioEvent,
    ConnectionEvent,
    ErrorEvent,
    HandoverEvent,
    OdasLink,
)
from acousticdiffusion.runtime.build import build_core, load_stage, recognizer_dir
from acousticdiffusion.resources import resolve_model
from acousticdiffusion.runtime.config import RuntimeConfig
from acousticdiffusion.runtime.core import Health, Input, Plan, TrackReset
from acousticdiffusion.runtime.latency import LatencyStats
from acousticdiffusion.runtime.observer import TickObserver
from acousticdiffusion.runtime.obstacles import open_obstacle_feed, stamped_grids
from acousticdiffusion.runtime.odometry import OdometryFeed, OdomSample
from acousticdiffusion.runtime.publish import PathPublisher
from acousticdiffusion.runtime.ratelog import RateLimitedLog
from acousticdiffusion.runtime.recognition import RecognitionWorker
from acousticdiffusion.runtime.runlog import RunLog
from acousticdiffusion.runtime.timebase import TimeBase
from acousticdiffusion.odas.observations import SslObs, SstObs
from acousticdiffusion.windows.observations import OdomObs

log = logging.getLogger(__name__)

USED_STREAMS = ("ssl", "sst", "separated")
"""ODAS streams the runtime consumes and holds without; postfiltered audio is not used."""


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


def _arrival(item: Any, default: float) -> float:
    """When an ODAS event (``received``) or odometry sample (``wall``) arrived, time.monotonic()."""
    t = item.wall if isinstance(item, OdomSample) else getattr(item, "received", math.nan)
    return t if math.isfinite(t) else default


class RuntimeService:
    def __init__(self, cfg: RuntimeConfig, run_dir: str | Path | None = None, record_audio: bool = True,
                 observer: TickObserver | None = None) -> None:
        self.cfg = cfg
        self.observer = observer  # told of every input, plan and tick (the Foxglove view); closed with the service
        self.timebase = TimeBase(cfg.odas.hop_size, cfg.odas.sample_rate)
        self.latency = LatencyStats()
        self.plans: list[Plan] = []
        self.errors = 0
        self.bad = RateLimitedLog(log, every_s=10.0, burst=3)  # bad input and handling errors, by kind
        self._conn_log = RateLimitedLog(log, every_s=10.0, burst=8, level=logging.INFO)
        self.health = Health(False, "starting")
        self._hold_kind = "starting"
        self._stop = threading.Event()
        self._last_msg: dict[str, float] = {}  # wall time of each stream's newest message
        self._last_odom: float | None = None
        self._pending_odom: OdomSample | None = None
        self._down: set[str] = set()
        self._hold_sent = 0.0
        self._warned_no_ids = False
        self._streams: list[str] = []
        self._audio_hops = 0  # separated hops the listener decoded, at the last poll
        self._audio_polled = -math.inf
        self._ros = None
        self.odometry: _Odometry | None = None
        self.publisher: _Publisher | None = None
        self.link: OdasLink | None = None
        self.worker: RecognitionWorker | None = None
        self.runlog: RunLog | None = None
        self.obstacles: Any = None
        try:
            # The sockets first: a port that cannot be bound is an error before the models load.
            if cfg.odometry.transport == "ros2" or cfg.publish.transport == "ros2":
                from acousticdiffusion.runtime.ros2 import Ros2Bridge

                self._ros = Ros2Bridge(cfg.odometry.topic, cfg.publish.topic, cfg.publish.frame_id)
            self.odometry = self._ros if cfg.odometry.transport == "ros2" else OdometryFeed(cfg.odometry)  # type: ignore[assignment]
            self.publisher = self._ros if cfg.publish.transport == "ros2" else PathPublisher(cfg.publish)  # type: ignore[assignment]
            self.obstacles = open_obstacle_feed(cfg.obstacles)
            self.link = OdasLink(cfg.odas_listener, cfg.odas)
            self._streams = [s for s in USED_STREAMS if self.link.ports().get(s) is not None]
            log.info("loading the recognizer and the policy")
            self.stage = load_stage(cfg)
            self.core = build_core(cfg, self.stage, observer=observer)
            self.worker = RecognitionWorker(self.stage)
            if run_dir is None and cfg.runtime.log_dir:
                stamp = Path(cfg.runtime.log_dir) / dt.datetime.now().strftime("%Y%m%d-%H%M%S")
                run_dir, n = stamp, 1
                while run_dir.exists():  # two runs within one second get their own folders
                    n += 1
                    run_dir = stamp.with_name(f"{stamp.name}-{n}")
            if run_dir is not None:
                self.runlog = RunLog(run_dir, self._meta(), record_audio=record_audio)
                log.info("run log: %s", run_dir)
        except BaseException:  # a bad port, a missing model, or SIGTERM while loading: release what is open
            self.close()
            raise

    # ---- information ------------------------------------------------------------------------------
    def _meta(self) -> dict[str, Any]:
        pol = getattr(self.core.planner, "policy", None)
        return {"format": "acousticdiffusion-runlog/1", "started": dt.datetime.now().isoformat(timespec="seconds"),
                "config": {f.name: dataclasses.asdict(getattr(self.cfg, f.name)) for f in dataclasses.fields(self.cfg)},
                "policy": str(resolve_model(self.cfg.runtime.policy)), "policy_step": pol.meta.get("step") if pol else None,
                "recognizer": str(recognizer_dir(self.cfg)), "recognizer_backend": self.stage.recognizer.backend.name,
                "speech_threshold": self.stage.speech_threshold, "beta": self.stage.beta, "versions": _versions()}

    def ports(self) -> dict[str, int | None]:
        assert self.link is not None
        p = dict(self.link.ports())
        p["odometry"] = getattr(self.odometry, "port", None)
        p["publish"] = getattr(self.publisher, "port", None)
        return p

    def latency_summary(self) -> dict[str, Any]:
        w = self.worker
        odometry_bad = getattr(self.odometry, "bad", None)
        bad = dict(self.bad.counts)
        if isinstance(odometry_bad, RateLimitedLog):
            bad.update({f"odometry {k}": v for k, v in odometry_bad.counts.items()})
        obstacles_bad = getattr(self.obstacles, "bad", None)
        if isinstance(obstacles_bad, RateLimitedLog):
            bad.update({f"obstacles {k}": v for k, v in obstacles_bad.counts.items()})
        return {"stages": self.latency.summary(), "recognizer": w.latency.summary() if w else {},
                "recognizer_dropped": w.dropped if w else 0, "plans": len(self.plans), "errors": self.errors,
                "odas_restarts": self.timebase.restarts, "bad_inputs": bad}

    # ---- the loop ---------------------------------------------------------------------------------
    def _push(self, obs: Input) -> None:
        if self.runlog is not None:
            try:
                self.runlog.input(obs)
            except Exception:  # a full disk must not stop the robot (this run will not replay)
                self.bad.report("runlog", "run log: cannot write an input; the run goes on", level=logging.ERROR,
                                exc_info=True)
        t0 = time.perf_counter()
        ticks_before = self.core.ticks_applied
        try:
            plans = self.core.push(obs)
        except Exception:  # a bad input must not stop the robot's runtime; it is logged with its traceback
            self.errors += 1
            self.bad.report(f"core {type(obs).__name__}", "runtime core rejected an input (%s)", type(obs).__name__,
                            level=logging.ERROR, exc_info=True)
            return
        assert self.publisher is not None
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
            ms = (time.perf_counter() - t0) * 1e3
            self.latency.add("tick", ms)
            if any(not p.hold for p in plans):
                self.latency.add("replan", ms)
            else:
                self.latency.add("tick_between_plans", ms)

    def _on_event(self, ev: Any, wall: float) -> None:
        if isinstance(ev, SslObs):
            self._delivered("ssl", wall)
            ts = self.timebase.message("ssl", ev.timestamp, wall)
            self._push(dataclasses.replace(ev, timestamp=ts))
        elif isinstance(ev, SstObs):
            self._delivered("sst", wall)
            restarts = self.timebase.restarts
            ts = self.timebase.message("sst", ev.timestamp, wall)
            if self.timebase.restarts != restarts:  # ODAS restarted: track ids start again
                self.stage.reset()
                assert self.worker is not None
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
            assert self.worker is not None
            self.worker.submit(self.stage.feed(ev.track_ids, ev.samples), ts * self.timebase.hop_s)
        elif isinstance(ev, ConnectionEvent):
            self._on_connection(ev)
        elif isinstance(ev, HandoverEvent) and ev.idle:  # a zombie socket of a dead ODAS, or a client that was first
            self.bad.report(f"odas {ev.stream} takeover", "ODAS %s: connection %d is read now: %s", ev.stream,
                            ev.connection, ev.reason)
        elif isinstance(ev, HandoverEvent):  # ODAS restarted or reconnected
            self._conn_log.report(f"{ev.stream} handover", "ODAS %s: connection %d is read now: %s", ev.stream,
                                  ev.connection, ev.reason)
        elif isinstance(ev, ErrorEvent):
            self.errors += 1
            self.bad.report(f"odas {ev.stream} {ev.kind}", "ODAS %s connection %s: %s", ev.stream, ev.connection,
                            ev.message)

    def _delivered(self, stream: str, wall: float) -> None:
        self._last_msg[stream] = wall
        self._down.discard(stream)

    def _audio_arrival(self, wall: float) -> None:
        """Separated audio counts as arriving when the listener decodes hops (its status), not when
        they are delivered: a hop waits for the SST message of its hop, up to the join window when
        that never comes (an audio reconnect without an ODAS restart)."""
        if "separated" not in self._streams or wall - self._audio_polled < 0.02:
            return
        self._audio_polled = wall
        assert self.link is not None
        hops = next(st.messages for st in self.link.status() if st.stream == "separated")
        if hops != self._audio_hops:
            self._audio_hops = hops
            self._delivered("separated", wall)

    def _on_connection(self, ev: ConnectionEvent) -> None:
        if ev.connected and ev.reading is None:
            self._conn_log.report(f"{ev.stream} connected", "ODAS %s connection %d from %s", ev.stream, ev.connection,
                                  ev.detail)
        elif ev.connected:  # a restarted ODAS while its old socket drains, or a second client: not read yet
            self._conn_log.report(f"{ev.stream} waiting", "ODAS %s connection %d from %s waits unread: connection %d "
                                  "has the stream (it takes over only if that one ends or delivers nothing for %.2f s)",
                                  ev.stream, ev.connection, ev.detail, ev.reading,
                                  self.cfg.odas_listener.takeover_idle_s)
        elif ev.was_read:
            self._down.add(ev.stream)
            self._conn_log.report(f"{ev.stream} ended", "ODAS %s connection %d ended: %s", ev.stream, ev.connection,
                                  ev.detail, level=logging.WARNING)
        else:
            self._conn_log.report(f"{ev.stream} ended unread", "ODAS %s connection %d ended without being read: %s",
                                  ev.stream, ev.connection, ev.detail)

    def _turn_inputs(self) -> list[Any]:
        """This turn's ODAS events and odometry samples, in the order they arrived (each carries its
        arrival time), so that a turn delayed by a long plan still stamps odometry against the ODAS
        messages that had arrived before it, not against the newest one."""
        assert self.link is not None and self.odometry is not None
        ev = self.link.next_event(0.01)
        items: list[Any] = [] if ev is None else [ev, *self.link.poll()]
        samples = self.odometry.drain()
        if samples:
            now = time.monotonic()
            items = sorted([*items, *samples], key=lambda x: _arrival(x, now))
        return items

    def _odom_sample(self, s: OdomSample) -> None:
        self._last_odom = s.wall
        if not self.timebase.anchored:
            self._pending_odom = s  # the latest, placed on the ODAS time base once ODAS speaks
            return
        self._push(OdomObs(self.timebase.now(s.wall), s.x, s.y, s.yaw))

    def _pending_odometry(self) -> None:
        if self._pending_odom is not None and self.timebase.anchored:
            s, self._pending_odom = self._pending_odom, None
            self._push(OdomObs(self.timebase.now(s.wall), s.x, s.y, s.yaw))

    def _input_problem(self, wall: float) -> tuple[str, str]:
        """(kind, reason) of the first stale or missing input, ("", "") when every input is healthy. The
        kind names the hold and the streams; the reason adds how long, so it changes while the hold
        stays the same."""
        rt = self.cfg.runtime
        streams = self._streams
        if not self._last_msg:
            return "odas-wait", "waiting for ODAS"
        missing = [s for s in streams if s not in self._last_msg]
        if missing:
            return "odas-wait " + "/".join(missing), "waiting for ODAS " + "/".join(missing)
        down = [s for s in streams if s in self._down]
        if down:
            return "odas-down " + "/".join(down), "ODAS " + "/".join(down) + " disconnected"
        stale = [s for s in streams if wall - self._last_msg[s] > rt.odas_stale_s]
        if stale:
            ages = ", ".join(f"{s} {wall - self._last_msg[s]:.2f} s" for s in stale)
            return "odas-stale " + "/".join(stale), f"no ODAS message for {ages}"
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
            assert self.publisher is not None
            self.publisher.publish(self.plans[-1].to_json())  # re-send the hold for controllers that missed it
            self._hold_sent = wall

    def stop(self) -> None:
        self._stop.set()

    def _guard(self, what: str, fn: Any, *args: Any) -> None:
        """One step of the loop; whatever it raises is logged (rate-limited, with the traceback) and
        the loop goes on."""
        try:
            fn(*args)
        except Exception:
            self.errors += 1
            self.bad.report(f"loop {what}", "runtime: unexpected error handling %s; the runtime goes on", what,
                            level=logging.ERROR, exc_info=True)

    def _recognitions(self) -> None:
        assert self.worker is not None
        for r in self.worker.drain():
            self._push(r)

    def run(self, duration_s: float | None = None) -> dict[str, Any]:
        """Run until ``stop()`` (or ``duration_s``); returns the latency summary."""
        assert self.link is not None
        start = time.monotonic()
        last_status = start
        try:
            while not self._stop.is_set():
                items: list[Any] = []
                self._guard("inputs", lambda: items.extend(self._turn_inputs()))
                # Health is judged at the moment the inputs were taken, against what had arrived by then:
                # a long plan in this turn delays the service, not ODAS or the odometry sender, and must
                # not read as their silence (on a loaded CPU every replan would otherwise end in a hold).
                looked = time.monotonic()
                for item in items:
                    if isinstance(item, OdomSample):
                        self._guard("odometry", self._odom_sample, item)
                    else:
                        self._guard(type(item).__name__, self._on_event, item, _arrival(item, time.monotonic()))
                self._guard("odometry", self._pending_odometry)
                self._guard("obstacles", lambda: [self._push(g) for g in stamped_grids(self.obstacles, self.timebase)])
                self._guard("recognitions", self._recognitions)
                now = time.monotonic()
                self._guard("audio", self._audio_arrival, now)
                self._guard("health", self._check_health, looked)
                if self.runlog is not None:
                    self._guard("run log", self.runlog.maybe_flush)
                if now - last_status >= self.cfg.runtime.status_every_s:
                    last_status = now
                    self._guard("status", self._status)
                if duration_s is not None and now - start >= duration_s:
                    break
        finally:
            self.close()
        return self.latency_summary()

    def _status(self) -> None:
        replan = self.latency.summary().get("replan", {})
        bad = self.latency_summary()["bad_inputs"]
        log.info("status: %s; %d plans; replan mean %.1f ms, P95 %.1f ms; recognizer dropped %d; errors %d%s",
                 "ok" if self.health.ok else f"HOLD ({self.health.reason})", len(self.plans),
                 replan.get("mean_ms", float("nan")), replan.get("p95_ms", float("nan")),
                 self.worker.dropped if self.worker else 0, self.errors,
                 "; bad inputs: " + ", ".join(f"{k} {v}" for k, v in sorted(bad.items())) if bad else "")

    def close(self) -> None:
        """Stop every part that was started (also after a failed start); idempotent."""
        summary = self.latency_summary() if self.runlog is not None else None
        parts: list[Any] = []
        for part in (self.worker, self.link, self.odometry, self.publisher, self.obstacles, self.observer):
            if part is not None and all(part is not q for q in parts):
                parts.append(part)
        for part in parts:
            try:
                part.close()
            except Exception:  # closing must finish even when one part is already broken
                log.exception("closing %s", type(part).__name__)
        if self.runlog is not None:
            self.runlog.close(summary)
            self.runlog = None
