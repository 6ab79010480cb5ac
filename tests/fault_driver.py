"""The fault-injection harness: a live ``RuntimeService`` on loopback (ephemeral ports only), fed by
a fake robot (ODAS and odometry in one thread), and probes that send bad input and record what
happened.

* ``RobotSide`` streams a real ODAS capture over and over (continuous timeStamps, fresh track ids
  each loop) at 125 hops/s, and odometry every second hop, from one thread: a stall of the machine
  delays both alike, and actions queued with ``call`` run between two hops, at a known ODAS time.
* ``Session`` starts the runtime, the robot side and a path receiver; ``probe`` runs one fault and
  records when good input was back (ODAS time), the first path planned after it, the log lines,
  the RSS before and after.

Recovery is measured on the ODAS time base (the ``t`` of the first published path whose tick is
at or after the moment good input was back), so a loaded machine that stalls the test process
cannot change it. The sessions raise the wall-clock staleness limits (``odom_stale_s``,
``odas_stale_s``) to 5 s and the listener's takeover time to 1 s for the same reason: the holds
and hand-overs the probes look for do not depend on them (the 0.2 s takeover itself is tested
with the Rust listener).
"""

from __future__ import annotations

import dataclasses
import json
import logging
import os
import queue
import re
import socket
import threading
import time
from collections.abc import Callable
from concurrent.futures import Future
from pathlib import Path
from typing import Any

from acousticdiffusion.odas.captures import default_captures_dir
from acousticdiffusion.odas.emulate import ReplayCapture
from acousticdiffusion.odas.link_config import ListenerSettings
from acousticdiffusion.runtime.candidates import CandidateConfig
from acousticdiffusion.runtime.config import LoopConfig, OdometryConfig, PublishConfig, RuntimeConfig
from acousticdiffusion.runtime.replay_cli import replay_run_log
from acousticdiffusion.runtime.service import RuntimeService

CAPTURE = default_captures_dir() / "caller_only"
HOP_S = 128 / 16000
ODOM_LINE = b'{"x": 0.0, "y": 0.0, "yaw": 0.0}\n'
_TS = re.compile(rb'"timeStamp": \d+')
_ID = re.compile(rb'"id": (\d+)')


def rss_mb() -> float:
    """Resident set size of this process (the runtime runs in it), MB."""
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    raise RuntimeError("no VmRSS in /proc/self/status")


class LoopedCapture:
    """A capture's hops over and over: timeStamp = global hop + 1, track ids + 1000 per loop."""

    def __init__(self, folder: Path) -> None:
        cap = ReplayCapture.load(folder)
        self.ssl, self.sst, self.audio = cap.ssl, cap.sst, cap.audio
        self.n = cap.hops

    def hop(self, i: int) -> tuple[bytes, bytes, bytes]:
        loop, j = divmod(i, self.n)
        stamp = b'"timeStamp": %d' % (i + 1)
        ssl = _TS.sub(stamp, self.ssl[j], count=1)
        sst = _TS.sub(stamp, self.sst[j], count=1)
        if loop:
            sst = _ID.sub(lambda m: b'"id": %d' % (int(m[1]) + 1000 * loop if int(m[1]) else 0), sst)
        return ssl, sst, self.audio[j]


class RobotSide(threading.Thread):
    """Fake ODAS (one TCP client socket per stream, as odaslive) plus an odometry sender."""

    STREAMS = ("ssl", "sst", "separated")

    def __init__(self, ports: dict[str, int | None], odom_transport: str, streams: tuple[str, ...] = STREAMS,
                 odometry: bool = True) -> None:
        super().__init__(name="robot-side", daemon=True)
        self.ports = ports
        self.capture = LoopedCapture(CAPTURE)
        self.odom_transport = odom_transport
        self.hop = 0  # hops sent; ODAS time of the newest message = hop * HOP_S
        self.socks: dict[str, socket.socket] = {}
        self.odom: socket.socket | None = None
        self.odometry_on = False
        self._actions: queue.Queue[tuple[Callable[[RobotSide], Any], Future[Any]]] = queue.Queue()
        self._halt = threading.Event()
        self.error: BaseException | None = None
        for s in streams:
            self.connect(s)
        if odometry:
            self.start_odometry()

    @property
    def t(self) -> float:
        """ODAS time of the newest hop sent."""
        return self.hop * HOP_S

    # ---- actions (run on this thread between hops via ``call``, or before ``start``) -------------
    def connect(self, stream: str) -> None:
        s = socket.create_connection(("127.0.0.1", int(self.ports[stream] or 0)))
        s.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        self.socks[stream] = s

    def start_odometry(self) -> None:
        port = int(self.ports["odometry"] or 0)
        if self.odom_transport == "udp":
            self.odom = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            self.odom.connect(("127.0.0.1", port))
        else:
            self.odom = socket.create_connection(("127.0.0.1", port))
        self.odometry_on = True

    def stop_odometry(self) -> None:
        if self.odom is not None:
            self.odom.close()
        self.odom, self.odometry_on = None, False

    def send(self, stream: str, data: bytes) -> None:
        """Raw bytes on the live ODAS socket of ``stream`` (between two hops)."""
        self.socks[stream].sendall(data)

    def send_odometry(self, data: bytes) -> None:
        """Raw bytes on the odometry socket (UDP: one datagram)."""
        assert self.odom is not None
        if self.odom_transport == "udp":
            self.odom.send(data)
        else:
            self.odom.sendall(data)

    def call(self, fn: Callable[[RobotSide], Any], timeout: float = 60.0) -> Any:
        """Run ``fn(self)`` between two hops and return its result."""
        fut: Future[Any] = Future()
        self._actions.put((fn, fut))
        return fut.result(timeout)

    def wait_until(self, t: float, timeout: float = 60.0) -> None:
        """Block until ODAS time ``t`` has been streamed."""
        deadline = time.monotonic() + timeout
        while self.t < t:
            if self.error is not None or time.monotonic() > deadline:
                raise RuntimeError(f"robot side stopped at t = {self.t:.2f} s: {self.error!r}")
            time.sleep(0.005)

    # ---- the thread -----------------------------------------------------------------------------
    def run(self) -> None:
        t0 = time.monotonic()
        try:
            while not self._halt.is_set():
                while not self._actions.empty():
                    fn, fut = self._actions.get()
                    try:
                        fut.set_result(fn(self))
                    except BaseException as exc:  # reported to the caller
                        fut.set_exception(exc)
                delay = t0 + self.hop * HOP_S - time.monotonic()
                if delay > 0:
                    time.sleep(delay)
                ssl, sst, audio = self.capture.hop(self.hop)
                for name, data in (("ssl", ssl), ("sst", sst), ("separated", audio)):
                    if name in self.socks:
                        self.socks[name].sendall(data)
                if self.odometry_on and self.hop % 2 == 0:
                    self.send_odometry(ODOM_LINE)
                self.hop += 1
        except BaseException as exc:
            self.error = exc
            raise

    def stop(self) -> None:
        self._halt.set()
        self.join(timeout=10)
        for s in self.socks.values():
            s.close()
        self.stop_odometry()


class PathReceiver(threading.Thread):
    """Collects every published line with its arrival time: UDP (bound here) or TCP (a client)."""

    def __init__(self, transport: str) -> None:
        super().__init__(name="path-receiver", daemon=True)
        self.transport = transport
        self.msgs: list[tuple[float, dict[str, Any]]] = []
        self._halt = threading.Event()
        self.sock: socket.socket | None = None
        if transport == "udp":
            self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            self.sock.bind(("127.0.0.1", 0))
            self.sock.settimeout(0.1)
            self.port = self.sock.getsockname()[1]

    def connect(self, port: int) -> None:
        self.sock = socket.create_connection(("127.0.0.1", port))
        self.sock.settimeout(0.1)

    def run(self) -> None:
        assert self.sock is not None
        buf = b""
        while not self._halt.is_set():
            try:
                data = self.sock.recv(1 << 16)
            except socket.timeout:
                continue
            except OSError:
                return
            if self.transport == "udp":
                self.msgs.append((time.monotonic(), json.loads(data)))
                continue
            if not data:
                return
            buf += data
            *lines, buf = buf.split(b"\n")
            self.msgs.extend((time.monotonic(), json.loads(line)) for line in lines if line)

    def paths(self) -> list[dict[str, Any]]:
        """Every answer of the planner (a path, or a stay / rotate from candidate selection); not holds."""
        return [m for _, m in self.msgs if m["type"] in ("path", "stay", "rotate")]

    def stop(self) -> None:
        self._halt.set()
        self.join(timeout=5)
        if self.sock is not None:
            self.sock.close()


class LogRecorder(logging.Handler):
    """Every record of the package (INFO and up) with its arrival time."""

    def __init__(self) -> None:
        super().__init__(logging.INFO)
        self.records: list[tuple[float, int, str]] = []
        self._logger = logging.getLogger("acousticdiffusion")
        self._level = self._logger.level

    def emit(self, record: logging.LogRecord) -> None:
        self.records.append((time.monotonic(), record.levelno, record.getMessage()))

    def __enter__(self) -> LogRecorder:
        self._logger.addHandler(self)
        self._logger.setLevel(logging.INFO)
        return self

    def __exit__(self, *exc: object) -> None:
        self._logger.removeHandler(self)
        self._logger.setLevel(self._level)

    def between(self, w0: float, w1: float, level: int = logging.INFO) -> list[str]:
        return [m for t, lv, m in self.records if w0 <= t <= w1 and lv >= level]


@dataclasses.dataclass
class ProbeResult:
    name: str
    t_good: float  # ODAS time when good input was back
    recovery_s: float | None  # first path tick at or after t_good, minus t_good (ODAS time)
    max_gap_s: float  # largest ODAS-time gap between paths published during the probe
    rss_growth_mb: float
    log: list[str]  # records during the probe
    holds: list[str]  # hold reasons published during the probe
    extra: dict[str, Any] = dataclasses.field(default_factory=dict)


def suite_config(odom_transport: str, publish: PublishConfig, status_every_s: float = 1.0) -> RuntimeConfig:
    return RuntimeConfig(
        runtime=LoopConfig(log_dir="", status_every_s=status_every_s, odom_stale_s=5.0, odas_stale_s=5.0),
        odometry=OdometryConfig(transport=odom_transport, port=0),
        publish=publish,
        odas_listener=ListenerSettings(ssl_port=0, sst_port=0, separated_port=0, postfiltered_port=-1,
                                       takeover_idle_s=1.0),
        candidates=CandidateConfig(k=1))  # input faults, not planning: a plan as cheap as the paper's one draw


class Session:
    """One live runtime with a robot side and a path receiver (``start`` / ``close``)."""

    def __init__(self, run_dir: Path, odom_transport: str = "udp", publish_transport: str = "udp") -> None:
        self.log = LogRecorder().__enter__()
        self.run_dir = run_dir
        self.odom_transport = odom_transport
        self.rx = PathReceiver(publish_transport)
        publish = PublishConfig(transport=publish_transport, port=self.rx.port if publish_transport == "udp" else 0)
        self.cfg = suite_config(odom_transport, publish)
        self.svc = RuntimeService(self.cfg, run_dir=run_dir)
        self.ports = self.svc.ports()
        if publish_transport == "tcp":
            self.rx.connect(int(self.ports["publish"] or 0))
        self.rx.start()
        self.summary: dict[str, Any] = {}
        self.loop = threading.Thread(target=lambda: self.summary.update(self.svc.run()), name="runtime", daemon=True)
        self.loop.start()
        self.robot: RobotSide | None = None
        self.results: dict[str, ProbeResult] = {}
        self.extra: dict[str, Any] = {}  # what probes keep for the tests
        self.probe_extra: dict[str, Any] = {}  # what the running probe measures beyond the common outcome

    def start_robot(self, streams: tuple[str, ...] = RobotSide.STREAMS, odometry: bool = True) -> RobotSide:
        self.robot = RobotSide(self.ports, self.odom_transport, streams, odometry)
        self.robot.start()
        return self.robot

    def path_after(self, t: float, timeout_s: float = 20.0) -> dict[str, Any] | None:
        """The first published path whose tick is at or after ODAS time ``t`` (waits for it)."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            for p in self.rx.paths():
                if p["t"] is not None and p["t"] >= t - 1e-9:
                    return p
            time.sleep(0.02)
        return None

    def probe(self, name: str, fault: Callable[[Session], float | None], tail_s: float = 1.0) -> ProbeResult:
        """Run ``fault`` (returns the ODAS time when good input is back, None: now), wait for the
        first path after it and ``tail_s`` more of ODAS time, and record the outcome."""
        assert self.robot is not None
        rss0, w0, t0, n0 = rss_mb(), time.monotonic(), self.robot.t, len(self.rx.msgs)
        self.probe_extra = {}
        t_good = fault(self)
        if t_good is None:
            t_good = self.robot.t
        first = self.path_after(t_good)
        self.robot.wait_until(t_good + tail_s)
        self.path_after(t_good + tail_s)
        msgs = [m for _, m in self.rx.msgs[n0:]]
        ts = [t0] + [m["t"] for m in msgs if m["type"] in ("path", "stay", "rotate") and m["t"] is not None]
        gap = max((b - a for a, b in zip(ts, ts[1:])), default=float("inf"))
        res = ProbeResult(name, t_good, None if first is None else first["t"] - t_good, gap, rss_mb() - rss0,
                          self.log.between(w0, time.monotonic()), [m["reason"] for m in msgs if m["type"] == "hold"],
                          dict(self.probe_extra))
        self.results[name] = res
        return res

    def threads_alive(self) -> dict[str, bool]:
        """Every thread of the runtime, and whether the listener still accepts on every port."""
        svc = self.svc
        alive = {"runtime loop": self.loop.is_alive(), "recognizer": bool(svc.worker and svc.worker._thread.is_alive()),
                 "odometry": bool(getattr(svc.odometry, "alive", False))}
        pub_thread = getattr(svc.publisher, "_thread", None)
        if pub_thread is not None:
            alive["publisher"] = pub_thread.is_alive()
        assert svc.link is not None
        before = {s.stream: s.connections for s in svc.link.status()}
        probes = [socket.create_connection(("127.0.0.1", int(self.ports[s] or 0))) for s in RobotSide.STREAMS]
        deadline = time.monotonic() + 10.0
        while time.monotonic() < deadline:
            now = {s.stream: s.connections for s in svc.link.status()}
            if all(now[s] > before[s] for s in RobotSide.STREAMS):
                break
            time.sleep(0.02)
        for s in RobotSide.STREAMS:
            alive[f"odas {s} accept"] = now[s] > before[s]
        for p in probes:
            p.close()
        return alive

    def close(self) -> None:
        """Idempotent."""
        if self.robot is not None:
            self.robot.stop()
            self.robot = None
        self.svc.stop()
        self.loop.join(timeout=30)
        self.rx.stop()
        self.log.__exit__()
        self.results = dict(self.results)


RECOVERY_S = 1.0
"""The issue's bar: a path planned from a tick at most this long after good input (ODAS time)."""
RSS_MB = 20.0
"""The issue's bar: RSS growth over one probe."""


def run_session(tmp: Path, odom_transport: str, publish_transport: str,
                script: Callable[[Session, dict[str, Any]], None]) -> dict[str, Any]:
    """Start a session, run ``script(session, out)`` (its probes), close it, and return ``out``
    with the session, its error-level log lines and the replay of its run log."""
    s = Session(tmp / "run", odom_transport=odom_transport, publish_transport=publish_transport)
    out: dict[str, Any] = {"session": s}
    try:
        script(s, out)
    finally:
        s.close()
    out["errors"] = [m for _, lv, m in s.log.records if lv >= logging.ERROR]
    out["replay"] = replay_run_log(s.run_dir, tmp / "replay")
    report(s.results, os.environ.get("AD_RELIABILITY_REPORT"))
    return out


def result(results: dict[str, ProbeResult], prefix: str) -> ProbeResult:
    """The probe whose name starts with ``prefix``, checked against the common bars: a path
    within RECOVERY_S of good input, RSS growth within RSS_MB."""
    (res,) = [r for name, r in results.items() if name.startswith(prefix)]
    assert res.recovery_s is not None, f"{res.name}: no path after good input"
    assert res.recovery_s <= RECOVERY_S, f"{res.name}: first path {res.recovery_s:.2f} s after good input"
    assert res.rss_growth_mb <= RSS_MB, f"{res.name}: RSS grew {res.rss_growth_mb:.1f} MB"
    return res


def logged(res: ProbeResult, pattern: str) -> None:
    """A log line during the probe matches ``pattern`` (it names the bad input)."""
    assert any(re.search(pattern, m) for m in res.log), f"{res.name}: no log line matches {pattern!r}: {res.log}"


def report(results: dict[str, ProbeResult], path: str | None) -> None:
    """Write the measured figures as JSON (for docs/reliability.md) when ``path`` is given."""
    if not path:
        return
    p = Path(path)
    old = json.loads(p.read_text()) if p.is_file() else {}
    old.update({k: {"recovery_s": r.recovery_s, "max_gap_s": r.max_gap_s, "rss_growth_mb": r.rss_growth_mb,
                    "holds": sorted(set(r.holds)), **r.extra} for k, r in results.items()})
    p.write_text(json.dumps(old, indent=1, sort_keys=True))
