"""``FoxgloveSink``: the runtime core's observer that streams a run live to Foxglove and/or records it as MCAP.

One sink owns one ``foxglove.Context`` (no global state): its channels (``topics.py``), optionally a
WebSocket server (``start_server`` on 127.0.0.1 by default) and optionally an MCAP writer
(``record``). Per tick it logs the odom -> base_link transform, the three belief grids, the ODAS
tracks and SSL potentials, the tick's numbers, the driven path (every second) and the truth where
one is given; per plan the path (in odom, empty for a hold) and the plan's numbers with its
per-stage latency; holds, resumptions and ODAS restarts go to the log channel. Every stamp is ODAS
time. Candidate paths: when a ``Plan`` carries ``candidates`` (a sequence of (K, 2) robot-frame
paths; the driving issue adds them), they are drawn on ``/plan/candidates``.

The loop thread only renders the tick's belief (a copy of the field's view) and queues it with the
input and its plans; a worker thread of the sink builds and logs the messages (``threaded=False``
does it inline). The queue holds ``queue_size`` pushes; when the worker falls that far behind, new
ones are dropped and counted (``dropped``), never waited for. Nothing a message does may cost the
robot a plan: an error while logging is reported (rate-limited) and the run goes on.
"""

from __future__ import annotations

import logging
import math
import queue
import threading
import time
from collections import deque
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import foxglove
from foxglove.mcap import MCAPCompression, MCAPWriteOptions
from foxglove.channels import (
    FrameTransformChannel,
    GridChannel,
    LogChannel,
    PosesInFrameChannel,
    SceneUpdateChannel,
)

from acousticdiffusion.runtime.core import Health, Input, Plan, TrackReset
from acousticdiffusion.runtime.latency import LatencyStats
from acousticdiffusion.runtime.observer import TickView
from acousticdiffusion.runtime.ratelog import RateLimitedLog
from acousticdiffusion.runtime.viz import messages as m
from acousticdiffusion.runtime.viz import topics as T

log = logging.getLogger(__name__)

BearingFn = Callable[[float], "float | None"]


class _Subscriptions:
    """The server's listener: which topics clients have subscribed to (for ``wait_for_client``)."""

    def __init__(self) -> None:
        self.topics: set[str] = set()
        self.changed = threading.Condition()

    def on_subscribe(self, client: Any, channel: Any) -> None:
        with self.changed:
            self.topics.add(channel.topic)
            self.changed.notify_all()

    def on_unsubscribe(self, client: Any, channel: Any) -> None:
        pass


class FoxgloveSink:
    """``port``: serve live on ``host:port`` (0: a free port; None: no server); ``truth``: t -> the
    caller's true bearing in the robot frame (None where unknown); ``threaded``: build and log the
    messages on the sink's own thread (default) instead of the caller's."""

    def __init__(self, *, port: int | None = None, host: str = "127.0.0.1", truth: BearingFn | None = None,
                 name: str = "acousticdiffusion", flush_every_s: float = 5.0, threaded: bool = True,
                 queue_size: int = 256) -> None:
        self.context = foxglove.Context()
        ctx = self.context
        self.tf = FrameTransformChannel(T.TF, context=ctx)
        self.grids = [GridChannel(T.BELIEF[c], context=ctx) for c in T.BELIEF_CHANNELS]
        self.tracks = SceneUpdateChannel(T.TRACKS, context=ctx)
        self.ssl = SceneUpdateChannel(T.SSL, context=ctx)
        self.path = PosesInFrameChannel(T.PATH, context=ctx)
        self.candidates = SceneUpdateChannel(T.CANDIDATES, context=ctx)
        self.driven = PosesInFrameChannel(T.DRIVEN, context=ctx)
        self.tick = foxglove.Channel(T.TICK, schema=m.TICK_SCHEMA, context=ctx)
        self.plan = foxglove.Channel(T.PLAN, schema=m.PLAN_SCHEMA, context=ctx)
        self.log = LogChannel(T.LOG, context=ctx)
        self.truth_channel = SceneUpdateChannel(T.TRUTH, context=ctx)
        self.truth = truth
        self.recorded: Sequence[dict[str, Any]] | None = None  # export-mcap: the run log's plans, for their live latency
        self.flush_every_s = flush_every_s
        self.bad = RateLimitedLog(log, every_s=10.0, burst=3)
        self.subscriptions = _Subscriptions()
        self.server: Any = None
        self.writer: Any = None
        self.mcap_path: Path | None = None
        self._t = 0.0  # ODAS time of the newest tick
        self._ticks = 0
        self._poses: deque[tuple[float, float, float]] = deque(maxlen=T.DRIVEN_KEEP)
        self._flushed_t = 0.0
        self._held = False
        self.dropped = 0
        self.work = LatencyStats()  # the worker's CPU time per tick (bench runtime --foxglove)
        self._queue: queue.Queue[Any] | None = None
        self._worker: threading.Thread | None = None
        if threaded:
            self._queue = queue.Queue(maxsize=queue_size)
            self._worker = threading.Thread(target=self._drain, name="foxglove-sink", daemon=True)
            self._worker.start()
        if port is not None:
            self.server = foxglove.start_server(name=name, host=host, port=port, context=ctx,
                                                server_listener=self.subscriptions)  # type: ignore[arg-type]
            log.info("Foxglove: open a Foxglove WebSocket connection to ws://%s:%d (layout: %s)", host, self.server.port,
                     Path(__file__).with_name("layout.json"))

    # ---- sinks ------------------------------------------------------------------------------------
    @property
    def port(self) -> int | None:
        return self.server.port if self.server is not None else None

    def record(self, path: str | Path, metadata: dict[str, str] | None = None) -> None:
        """Write everything logged from now on to the MCAP file ``path`` (must not exist)."""
        if self.writer is not None:
            raise ValueError(f"--mcap: already recording to {self.mcap_path}")
        path = Path(path)
        if path.exists():
            raise FileExistsError(f"--mcap {path}: the file exists (a recording is never overwritten)")
        path.parent.mkdir(parents=True, exist_ok=True)
        # LZ4 in 256 KiB chunks: a chunk is compressed on the tick that fills it, so keep that short
        options = MCAPWriteOptions(compression=MCAPCompression.Lz4, chunk_size=256 * 1024)
        self.writer = foxglove.open_mcap(path, context=self.context, writer_options=options)
        self.mcap_path = path
        if metadata:
            self.writer.write_metadata("acousticdiffusion", metadata)
        log.info("MCAP: %s", path)

    def wait_for_client(self, timeout_s: float) -> bool:
        """Block until a client has subscribed to a belief grid and the path, or ``timeout_s`` passed."""
        want = {T.BELIEF["attract"], T.PATH}
        deadline = time.monotonic() + timeout_s
        with self.subscriptions.changed:
            while not want <= self.subscriptions.topics:
                left = deadline - time.monotonic()
                if left <= 0:
                    return False
                self.subscriptions.changed.wait(left)
        return True

    # ---- the observer -------------------------------------------------------------------------------
    def on_push(self, obs: Input, plans: list[Plan], tick: TickView | None) -> None:
        if tick is None and not plans and not isinstance(obs, (TrackReset, Health)):
            return  # nothing to show (most SSL / SST / odometry inputs do not close a tick)
        belief = tick.belief() if tick is not None else None  # now: the field moves on with the next input
        if self._queue is None:
            self._handle(obs, plans, tick, belief)
            return
        try:
            self._queue.put_nowait((obs, plans, tick, belief))
        except queue.Full:
            self.dropped += 1
            self.bad.report("foxglove queue", "Foxglove sink: %d pushes dropped so far (the view falls behind the "
                            "runtime; the runtime is not slowed)", self.dropped)

    def _drain(self) -> None:
        assert self._queue is not None
        while (item := self._queue.get()) is not None:
            self._handle(*item)

    def _handle(self, obs: Input, plans: list[Plan], tick: TickView | None, belief: Any) -> None:
        c0 = time.thread_time()
        try:
            if tick is not None:
                self._on_tick(tick, belief)
            for plan in plans:
                self._on_plan(plan)
            if isinstance(obs, TrackReset):
                self._log("info", f"track ids reset: {obs.reason}")
            elif isinstance(obs, Health) and obs.ok and self._held:
                self._held = False
                self._log("info", "inputs healthy again: planning resumes")
        except Exception:  # a broken message must not cost the robot its plans
            self.bad.report("foxglove", "Foxglove sink: cannot log a message; the run goes on", level=logging.ERROR,
                            exc_info=True)
        if tick is not None:
            self.work.add("cpu", (time.thread_time() - c0) * 1e3)

    def _on_tick(self, tick: TickView, belief: Any) -> None:
        t, at = tick.t, m.ns(tick.t)
        self._t = t
        self._ticks += 1
        self.tf.log(m.transform(t, tick.pose), log_time=at)
        for ch, grid in zip(self.grids, m.belief_grids(t, belief)):
            ch.log(grid, log_time=at)
        self.tracks.log(m.tracks(tick), log_time=at)
        self.ssl.log(m.ssl_potentials(tick), log_time=at)
        self.tick.log(m.tick_json(tick), log_time=at)
        self._poses.append(tick.pose)
        if self._ticks % T.DRIVEN_EVERY == 0:
            self.driven.log(m.driven(t, self._poses), log_time=at)
        if self.truth is not None:
            b = self.truth(t)
            if b is not None:
                self.truth_channel.log(m.truth_bearing(t, b), log_time=at)
        if self.writer is not None and t - self._flushed_t >= self.flush_every_s:
            self.writer.flush()  # a crash loses at most the last few seconds of the recording
            self._flushed_t = t

    def _on_plan(self, plan: Plan) -> None:
        t = plan.t if plan.t is not None else self._t
        at = m.ns(t)
        self.path.log(m.path(t, plan.pose, plan.path), log_time=at)
        msg = plan.to_json()
        del msg["path"]
        if self.recorded is not None and plan.seq < len(self.recorded):
            msg["stages_ms"] = self.recorded[plan.seq].get("stages_ms", {})  # as measured live, not in the replay
        heading = plan.heading
        msg["heading_deg"] = None if heading is None else math.degrees(heading)
        self.plan.log(msg, log_time=at)
        cands = getattr(plan, "candidates", None)  # the driving issue's candidate paths, when a Plan has them
        if cands is not None and plan.pose is not None:
            self.candidates.log(m.candidates(t, plan.pose, cands), log_time=at)
        if plan.hold:
            self._held = True
            self._log("warning", f"hold: {plan.reason}")

    def _log(self, level: str, text: str) -> None:
        self.log.log(m.log(self._t, level, text), log_time=m.ns(self._t))

    def close(self) -> None:
        """Log what is queued, finish the MCAP file and stop the server; idempotent."""
        worker, self._worker = self._worker, None
        if worker is not None and self._queue is not None:
            self._queue.put(None)
            worker.join(timeout=60)
        writer, self.writer = self.writer, None
        server, self.server = self.server, None
        if writer is not None:
            writer.close()
        if server is not None:
            server.stop()
