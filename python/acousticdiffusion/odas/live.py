"""Live ODAS link: the TCP listener ODAS connects to, with typed events.

``OdasLink`` owns a compiled listener (its threads read the sockets with the GIL released);
``events()`` iterates typed events and waits without blocking other Python threads. SSL and SST
messages arrive as ``SslObs`` / ``SstObs`` (``odas.observations``), the types every later stage takes.
"""

from __future__ import annotations

import dataclasses
import logging
import math
from collections.abc import Iterator
from types import TracebackType
from typing import Any, Union

import numpy as np
import numpy.typing as npt

from acousticdiffusion import _core
from acousticdiffusion.odas.link_config import ListenerSettings, OdasConfig
from acousticdiffusion.odas.observations import SslObs, SstObs
from acousticdiffusion.tomlconfig import ConfigError

log = logging.getLogger(__name__)


@dataclasses.dataclass(frozen=True)
class AudioEvent:
    """One hop of separated or postfiltered audio; channel k is SST slot k."""

    stream: str
    hop_index: int
    timestamp: int
    t: float
    samples: npt.NDArray[np.float32]  # (C, hop)
    track_ids: npt.NDArray[np.int64] | None  # (C,) from the SST message of the same hop
    received: float = math.nan

    def track(self, track_id: int) -> npt.NDArray[np.float32] | None:
        """This hop's samples of one track, wherever its slot is."""
        if self.track_ids is None or track_id == 0:
            return None
        (hit,) = np.nonzero(self.track_ids == track_id)
        return self.samples[hit[0]] if hit.size else None


@dataclasses.dataclass(frozen=True)
class ConnectionEvent:
    """A connection was accepted (``connected``) or ended. The listener reads one connection per
    stream at a time (docs/odas.md: connection policy): ``reading`` is the connection that had the
    stream when this one was accepted (None: nobody, this one reads at once; else this one waits);
    ``was_read`` says whether an ended connection had the stream."""

    stream: str
    connection: int
    connected: bool
    detail: str  # the peer address, or why the connection ended
    reading: int | None = None
    was_read: bool = True
    received: float = math.nan


@dataclasses.dataclass(frozen=True)
class HandoverEvent:
    """The stream passed from connection ``previous`` to ``connection``: ``previous`` ended (an
    ODAS restart or reconnect), or (``idle``) it delivered nothing for the takeover time while
    ``connection`` was sending (a half-open socket of a dead ODAS, or a client that got the stream
    first)."""

    stream: str
    connection: int
    previous: int
    reason: str
    idle: bool = False
    received: float = math.nan


@dataclasses.dataclass(frozen=True)
class ErrorEvent:
    """A malformed message, an implausible timeStamp, a partial hop, or bytes from a connection
    that waits; the stream goes on. ``kind`` names the variant ("parse", "too_large", "garbage",
    "truncated", "audio", "timestamp_jump", "unread")."""

    stream: str
    connection: int | None
    offset: int | None
    message: str
    kind: str = ""
    received: float = math.nan


LinkEvent = Union[SslObs, SstObs, AudioEvent, ConnectionEvent, HandoverEvent, ErrorEvent]


@dataclasses.dataclass(frozen=True)
class StreamStatus:
    stream: str
    port: int
    connected: bool
    peer: str | None
    connections: int
    waiting: int
    bytes: int
    messages: int
    errors: int


def to_event(d: dict[str, Any]) -> LinkEvent:
    """A typed event from the core's event dict (parser or listener): an SSL or SST message becomes
    its stream's one observation type, ``SslObs`` / ``SstObs``."""
    kind = d.pop("type")
    received = d.get("received", math.nan)
    if kind == "ssl":
        return SslObs.from_event(d)
    if kind == "sst":
        return SstObs.from_event(d)
    if kind == "audio":
        return AudioEvent(**d)
    if kind == "connected":
        return ConnectionEvent(d["stream"], d["connection"], True, d["peer"], reading=d["reading"], received=received)
    if kind == "disconnected":
        return ConnectionEvent(d["stream"], d["connection"], False, d["reason"], was_read=d["was_read"],
                               received=received)
    if kind == "handover":
        return HandoverEvent(d["stream"], d["connection"], d["from"], d["reason"], d["idle"], received=received)
    if kind == "error":
        return ErrorEvent(d.get("stream", ""), d.get("connection"), d["offset"], d["message"], d.get("kind", ""),
                          received=received)
    raise ValueError(f"unknown event type {kind!r}")


class OdasLink:
    """Listens for ODAS on the configured ports until ``close()`` (also a context manager). A port
    that cannot be bound is a ``ConfigError`` naming the port key and value."""

    def __init__(self, settings: ListenerSettings | None = None, config: OdasConfig | None = None) -> None:
        s = settings or ListenerSettings()
        self.settings = s
        self.config = config or OdasConfig()
        try:
            self._listener = _core.OdasListener(s.core(self.config))
        except (_core.OdasConfigError, _core.OdasBindError) as exc:  # a port in use, a host that is not local
            raise ConfigError(f"[odas_listener] {exc}") from None
        log.info("ODAS listener on %s: %s", s.host, self.ports())

    def ports(self) -> dict[str, int | None]:
        """Bound port of each stream (None when disabled)."""
        return {name: self._listener.port(name) for name in ("ssl", "sst", "separated", "postfiltered")}

    def next_event(self, timeout: float | None = None) -> LinkEvent | None:
        """The next event, or None after ``timeout`` seconds; waits with the GIL released."""
        d = self._listener.next_event(timeout)
        return None if d is None else to_event(d)

    def poll(self, max_events: int = 4096) -> list[LinkEvent]:
        """Events queued now, without waiting."""
        return [to_event(d) for d in self._listener.poll(max_events)]

    def events(self, idle_timeout: float | None = None) -> Iterator[LinkEvent]:
        """Iterate events; stops after ``idle_timeout`` seconds without one (None: never)."""
        while True:
            ev = self.next_event(idle_timeout)
            if ev is None:
                return
            if isinstance(ev, ConnectionEvent):
                log.info("ODAS %s connection %d %s: %s", ev.stream, ev.connection,
                         "up" if ev.connected else "down", ev.detail)
            elif isinstance(ev, HandoverEvent):
                log.warning("ODAS %s: connection %d now read: %s", ev.stream, ev.connection, ev.reason)
            elif isinstance(ev, ErrorEvent):
                log.warning("ODAS %s: %s", ev.stream, ev.message)
            yield ev

    def status(self) -> list[StreamStatus]:
        return [StreamStatus(**d) for d in self._listener.status()]

    def close(self) -> None:
        self._listener.close()

    def __enter__(self) -> OdasLink:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None) -> None:
        self.close()
