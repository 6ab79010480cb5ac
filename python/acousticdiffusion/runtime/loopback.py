"""The runtime on loopback, in one process: for the runtime benchmark, the live tests and users who
want to watch the loop on a laptop. ``run_loopback`` starts a ``RuntimeService`` on free ports,
streams a capture into it with the ODAS emulator (real TCP, real time), sends odometry as JSON lines
over UDP at ``odom_hz`` (with an optional scripted gap), and collects every published line.
"""

from __future__ import annotations

import dataclasses
import json
import socket
import threading
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from acousticdiffusion.odas.emulate import (
    EmulationReport,
    EmulatorSettings,
    ReplayCapture,
    emulate,
)
from acousticdiffusion.odas.link_config import ListenerSettings
from acousticdiffusion.runtime.config import (
    OdometryConfig,
    PublishConfig,
    RuntimeConfig,
)
from acousticdiffusion.runtime.observer import TickObserver
from acousticdiffusion.runtime.service import RuntimeService


class _Receiver:
    def __init__(self) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(0.1)
        self.port = self.sock.getsockname()[1]
        self.msgs: list[tuple[float, dict[str, Any]]] = []
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._loop, name="receiver", daemon=True)
        self._thread.start()

    def _loop(self) -> None:
        while not self._stop.is_set():
            try:
                data = self.sock.recv(1 << 16)
            except socket.timeout:
                continue
            self.msgs.append((time.monotonic(), json.loads(data)))

    def close(self) -> None:
        self._stop.set()
        self._thread.join()
        self.sock.close()


@dataclasses.dataclass
class LoopbackResult:
    service: RuntimeService
    summary: dict[str, Any]  # the service's latency summary
    messages: list[tuple[float, dict[str, Any]]]  # (monotonic arrival, published JSON)
    odom_sent: list[float]  # monotonic send times
    t0: float  # monotonic start of the session
    streams: list[EmulationReport]
    stream_started: list[float]  # monotonic start of each stream


def run_loopback(cfg: RuntimeConfig, captures: Sequence[tuple[str | Path, EmulatorSettings]], run_dir: str | Path | None = None,
                 odom_hz: float = 50.0, odom_gap: tuple[float, float] | None = None, settle_s: float = 0.3,
                 observer: TickObserver | None = None) -> LoopbackResult:
    """Stream each capture in turn (a new ``odaslive`` run each: timestamps start again) with its
    settings (ports are filled in); ``odom_gap`` = (start, end) seconds from the session start;
    ``observer`` watches the core (the Foxglove sink of ``bench runtime --foxglove``)."""
    rx = _Receiver()
    cfg = dataclasses.replace(cfg, odometry=OdometryConfig(port=0), publish=PublishConfig(port=rx.port),
                              odas_listener=ListenerSettings(ssl_port=0, sst_port=0, separated_port=0, postfiltered_port=-1))
    svc = RuntimeService(cfg, run_dir=run_dir, observer=observer)
    ports = svc.ports()
    summary: dict[str, Any] = {}
    loop = threading.Thread(target=lambda: summary.update(svc.run()), name="runtime", daemon=True)
    loop.start()
    t0 = time.monotonic()
    sent: list[float] = []
    stop = threading.Event()

    def odometry() -> None:
        s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        while not stop.is_set():
            el = time.monotonic() - t0
            if odom_gap is None or not odom_gap[0] <= el < odom_gap[1]:
                s.sendto(b'{"x": 0.0, "y": 0.0, "yaw": 0.0}\n', ("127.0.0.1", int(ports["odometry"] or 0)))
                sent.append(time.monotonic())
            time.sleep(1.0 / odom_hz)
        s.close()

    od = threading.Thread(target=odometry, name="odometry-sender", daemon=True)
    od.start()
    reports, starts = [], []
    try:
        for folder, st in captures:
            st = dataclasses.replace(st, ssl_port=int(ports["ssl"] or 0), sst_port=int(ports["sst"] or 0),
                                     separated_port=int(ports["separated"] or 0), connect_timeout=max(st.connect_timeout, 10.0))
            starts.append(time.monotonic())
            reports.append(emulate(ReplayCapture.load(folder), st))
        time.sleep(settle_s)
    finally:
        svc.stop()
        loop.join(timeout=30)
        stop.set()
        od.join()
        rx.close()
    return LoopbackResult(svc, summary, rx.msgs, sent, t0, reports, starts)
