"""Odometry in: JSON lines ``{"x": m, "y": m, "yaw": rad}`` (odom frame; extra keys ignored) over UDP
(datagrams to ``host:port``, one or more lines each) or TCP (the runtime listens on ``host:port``;
lines separated by ``\\n``). Samples are stamped with the wall time of arrival; the service puts
them on the ODAS time base.

Bad input never stops the feed: a line longer than ``max_line_bytes`` is dropped without being
buffered, a line that is not a valid sample is skipped, and the first of each kind is logged with
its reason and sender (then rate-limited). **Sender policy** (UDP by source address, TCP by
connection): one sender at a time feeds odometry, the first that sends a valid sample; another
sender's samples are taken only once that one has sent no valid sample for ``sender_timeout_s``
(it stopped, or restarted under a new address). A client that connects and sends nothing, or
sends junk, can therefore neither stop nor replace a live odometry source.
"""

from __future__ import annotations

import dataclasses
import json
import logging
import math
import queue
import time
from collections.abc import Callable

from acousticdiffusion.runtime.config import OdometryConfig
from acousticdiffusion.runtime.queues import drain
from acousticdiffusion.runtime.ratelog import RateLimitedLog
from acousticdiffusion.runtime.sockfeed import Connection, SocketServer, sender_name

log = logging.getLogger(__name__)

MAX_TCP_SENDERS = 16
"""TCP connections held open at once; beyond this the one idle longest is closed."""


@dataclasses.dataclass(frozen=True)
class OdomSample:
    wall: float  # time.monotonic() at arrival
    x: float
    y: float
    yaw: float


class BadLine(ValueError):
    """An odometry line that is not a valid sample; ``kind`` names what is wrong (for counting)."""

    def __init__(self, kind: str, message: str) -> None:
        super().__init__(message)
        self.kind = kind


def parse_line(line: bytes | str) -> tuple[float, float, float]:
    """(x, y, yaw) of one JSON line; ``BadLine`` (a ValueError) naming the field otherwise. Any
    input, however deep or large its numbers, gives a sample or ``BadLine``."""
    try:
        d = json.loads(line)
    except json.JSONDecodeError as exc:
        raise BadLine("not-json", f"odometry line is not JSON ({exc.msg} at byte {exc.pos})") from None
    except RecursionError:
        raise BadLine("too-deep", "odometry line is not JSON we accept (nested too deeply)") from None
    except ValueError as exc:  # not UTF-8, an integer of more digits than Python converts
        raise BadLine("not-json", f"odometry line is not JSON ({exc})") from None
    if not isinstance(d, dict):
        raise BadLine("not-object", f"odometry line must be a JSON object, got {type(d).__name__}")
    out = []
    for key in ("x", "y", "yaw"):
        v = d.get(key)
        try:
            ok = not isinstance(v, bool) and isinstance(v, (int, float)) and math.isfinite(float(v))
        except OverflowError:  # an integer too large for a float
            ok = False
        if not ok:
            shown = repr(v) if len(repr(v)) <= 40 else repr(v)[:37] + "..."
            raise BadLine("bad-field", f"odometry field `{key}` must be a finite number, got {shown}")
        out.append(float(v))
    return out[0], out[1], out[2]


class LineSplitter:
    """Splits a byte stream into lines of at most ``max_bytes`` (without the newline). A longer
    line is dropped as it arrives (never buffered past the limit) and reported once through
    ``on_overlong(length_so_far)``. Linear in the input."""

    def __init__(self, max_bytes: int, on_overlong: Callable[[int], None]) -> None:
        self.max_bytes = max_bytes
        self._on_overlong = on_overlong
        self._buf = bytearray()
        self._skipping = False

    def feed(self, data: bytes) -> list[bytes]:
        pieces = data.split(b"\n")
        tail = pieces.pop()
        lines = []
        for piece in pieces:
            if self._skipping:
                self._skipping = False  # the newline ends the dropped line
                continue
            if len(self._buf) + len(piece) > self.max_bytes:
                self._on_overlong(len(self._buf) + len(piece))
                self._buf.clear()
                continue
            lines.append(bytes(self._buf) + piece)
            self._buf.clear()
        if not self._skipping:
            if len(self._buf) + len(tail) > self.max_bytes:
                self._on_overlong(len(self._buf) + len(tail))
                self._buf.clear()
                self._skipping = True
            else:
                self._buf += tail
        return lines


class SenderPolicy:
    """Which sender feeds odometry: the first with a valid sample keeps it until it has sent none
    for ``timeout_s``; then the next sender with a valid sample takes over."""

    def __init__(self, timeout_s: float) -> None:
        self.timeout_s = timeout_s
        self.owner: object | None = None
        self._last = -math.inf

    def accept(self, sender: object, now: float) -> bool:
        """Whether a valid sample from ``sender`` at ``now`` is taken."""
        if sender == self.owner:
            self._last = now
            return True
        if self.owner is None or now - self._last >= self.timeout_s:
            if self.owner is not None:
                log.warning("odometry: sender %s takes over from %s (silent for %.2f s)", _name(sender),
                            _name(self.owner), now - self._last)
            self.owner, self._last = sender, now
            return True
        return False

    def release(self, sender: object) -> None:
        """``sender`` is gone (its connection closed): the next sender with a sample takes over at once."""
        if sender == self.owner:
            self.owner = None


_name = sender_name


class OdometryFeed:
    """Receives odometry on a thread (``sockfeed.SocketServer``); ``drain()`` returns the samples since the
    last call."""

    def __init__(self, cfg: OdometryConfig) -> None:
        if cfg.transport not in ("udp", "tcp"):
            raise ValueError(f"OdometryFeed handles udp and tcp, not {cfg.transport!r} (ROS 2 has its own bridge)")
        self.cfg = cfg
        self._q: queue.Queue[OdomSample] = queue.Queue()
        self.bad = RateLimitedLog(log, every_s=10.0, burst=3)
        self.policy = SenderPolicy(cfg.sender_timeout_s)
        self._server = SocketServer("odometry", cfg.transport, cfg.host, cfg.port, self, self.bad, log, MAX_TCP_SENDERS)
        self.port = self._server.port
        log.info("odometry: JSON lines over %s on %s:%d", cfg.transport.upper(), cfg.host, self.port)

    @property
    def errors(self) -> int:
        """Bad inputs so far (every kind)."""
        return sum(self.bad.counts.values())

    @property
    def alive(self) -> bool:
        return self._server.alive

    def _line(self, line: bytes, sender: object) -> bool:
        """One line from ``sender``; True when it was a sample that was taken."""
        if not line.strip():
            return False
        try:
            x, y, yaw = parse_line(line)
        except BadLine as exc:
            shown = line[:60] + (b"..." if len(line) > 60 else b"")
            self.bad.report(exc.kind, "odometry: bad line from %s (%d bytes) skipped: %s: %r", _name(sender), len(line),
                            exc, shown)
            return False
        now = time.monotonic()
        if not self.policy.accept(sender, now):
            self.bad.report("other-sender", "odometry: sample from %s ignored: %s is the sender (another one takes over "
                            "after %.2f s without a sample from it)", _name(sender), _name(self.policy.owner),
                            self.cfg.sender_timeout_s)
            return False
        self._q.put(OdomSample(now, x, y, yaw))
        return True

    def _overlong(self, sender: object) -> Callable[[int], None]:
        def report(n: int) -> None:
            self.bad.report("too-long", "odometry: line from %s longer than max_line_bytes = %d (%d bytes so far) "
                            "dropped", _name(sender), self.cfg.max_line_bytes, n)
        return report

    # --- sockfeed.Handlers

    def datagram(self, data: bytes, peer: tuple[str, int]) -> None:
        splitter = LineSplitter(self.cfg.max_line_bytes, self._overlong(peer))
        for line in splitter.feed(data + b"\n"):
            self._line(line, peer)

    def connected(self, peer: tuple[str, int], now: float) -> LineSplitter:
        owner = self.policy.owner
        if owner is None or owner == peer:
            log.info("odometry: sender %s connected", _name(peer))
        else:
            log.info("odometry: sender %s connected; %s feeds odometry (this one takes over after %.2f s without a "
                     "sample from it)", _name(peer), _name(owner), self.cfg.sender_timeout_s)
        return LineSplitter(self.cfg.max_line_bytes, self._overlong(peer))

    def received(self, conn: Connection, data: bytes) -> None:
        for line in conn.state.feed(data):
            if self._line(line, conn.peer):
                conn.active = time.monotonic()

    def disconnected(self, conn: Connection) -> None:
        self.policy.release(conn.peer)

    def make_room(self, conns: list[Connection]) -> Connection | None:
        """Full: the sender idle longest goes (never the one feeding odometry)."""
        return min((c for c in conns if c.peer != self.policy.owner), key=lambda c: c.active, default=None)

    def drain(self) -> list[OdomSample]:
        return drain(self._q)

    def close(self) -> None:
        self._server.close()
