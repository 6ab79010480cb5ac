"""Odometry in: JSON lines ``{"x": m, "y": m, "yaw": rad}`` (odom frame; extra keys ignored) over UDP
(datagrams to ``host:port``, one or more lines each) or TCP (the runtime listens on ``host:port``; one
sender at a time, lines separated by ``\\n``). Samples are stamped with the wall time of arrival; the
service puts them on the ODAS time base. A bad line is logged (rate-limited) and skipped.
"""

from __future__ import annotations

import dataclasses
import json
import logging
import math
import queue
import socket
import threading
import time

from acousticdiffusion.runtime.config import OdometryConfig
from acousticdiffusion.runtime.queues import drain

log = logging.getLogger(__name__)


@dataclasses.dataclass(frozen=True)
class OdomSample:
    wall: float  # time.monotonic() at arrival
    x: float
    y: float
    yaw: float


def parse_line(line: bytes | str) -> tuple[float, float, float]:
    """(x, y, yaw) of one JSON line; ValueError naming the field otherwise."""
    try:
        d = json.loads(line)
    except json.JSONDecodeError as exc:
        raise ValueError(f"odometry line is not JSON ({exc.msg})") from None
    if not isinstance(d, dict):
        raise ValueError(f"odometry line must be a JSON object, got {type(d).__name__}")
    out = []
    for key in ("x", "y", "yaw"):
        v = d.get(key)
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise ValueError(f"odometry field `{key}` must be a finite number, got {v!r}")
        out.append(float(v))
    return out[0], out[1], out[2]


class OdometryFeed:
    """Receives odometry on a thread; ``drain()`` returns the samples since the last call."""

    def __init__(self, cfg: OdometryConfig) -> None:
        if cfg.transport not in ("udp", "tcp"):
            raise ValueError(f"OdometryFeed handles udp and tcp, not {cfg.transport!r} (ROS 2 has its own bridge)")
        self.cfg = cfg
        self._q: queue.Queue[OdomSample] = queue.Queue()
        self._stop = threading.Event()
        self.errors = 0
        self._last_warn = 0.0
        kind = socket.SOCK_DGRAM if cfg.transport == "udp" else socket.SOCK_STREAM
        self._sock = socket.socket(socket.AF_INET, kind)
        self._sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        self._sock.bind((cfg.host, cfg.port))
        self._sock.settimeout(0.1)
        if cfg.transport == "tcp":
            self._sock.listen(1)
        self.port = self._sock.getsockname()[1]
        self._thread = threading.Thread(target=self._udp if cfg.transport == "udp" else self._tcp, name="odometry", daemon=True)
        self._thread.start()
        log.info("odometry: JSON lines over %s on %s:%d", cfg.transport.upper(), cfg.host, self.port)

    def _lines(self, data: bytes) -> None:
        for line in data.splitlines():
            if not line.strip():
                continue
            try:
                x, y, yaw = parse_line(line)
            except ValueError as exc:
                self.errors += 1
                now = time.monotonic()
                if now - self._last_warn > 5.0:
                    log.warning("odometry: %s (%d bad lines so far): %r", exc, self.errors, line[:80])
                    self._last_warn = now
                continue
            self._q.put(OdomSample(time.monotonic(), x, y, yaw))

    def _udp(self) -> None:
        while not self._stop.is_set():
            try:
                data = self._sock.recv(65536)
            except socket.timeout:
                continue
            except OSError:
                return
            self._lines(data)

    def _tcp(self) -> None:
        while not self._stop.is_set():
            try:
                conn, peer = self._sock.accept()
            except socket.timeout:
                continue
            except OSError:
                return
            log.info("odometry: sender %s:%d connected", *peer[:2])
            conn.settimeout(0.1)
            buf = b""
            with conn:
                while not self._stop.is_set():
                    try:
                        data = conn.recv(65536)
                    except socket.timeout:
                        continue
                    except OSError:
                        break
                    if not data:
                        break
                    buf += data
                    head, sep, buf = buf.rpartition(b"\n")
                    if sep:
                        self._lines(head)
            log.info("odometry: sender disconnected")

    def drain(self) -> list[OdomSample]:
        return drain(self._q)

    def close(self) -> None:
        self._stop.set()
        self._sock.close()
        self._thread.join(timeout=2.0)
