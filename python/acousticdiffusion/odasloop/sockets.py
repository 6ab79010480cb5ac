"""The loop's two socket ends of odaslive: the raw audio feed and the recording tee of its sinks.

ODAS is the TCP client on every socket, its raw input included. ``RawFeed`` listens for odaslive's
raw-input connection and streams interleaved s16le frames in whole hops. ``OdasTee`` listens where the
profile points odaslive's SSL, SST and separated sinks; each connection it accepts is forwarded byte
for byte to the system under test (as a TCP client of the runtime's ODAS listener, exactly as odaslive
would connect to it) and recorded per odaslive run ("generation"). The JSON streams are parsed on the
way (``OdasStreamParser``) so the loop knows how far ODAS has answered (lock-step), the baseline sees
the tracks, and the scorer gets every SST message. Like the runtime's listener, the tee never closes
a connection to ODAS first; when ODAS closes one, the tee closes the forwarded one, as ODAS dying
would.
"""

from __future__ import annotations

import dataclasses
import logging
import socket
import threading
import time
from typing import Any

from acousticdiffusion import _core
from acousticdiffusion.odas.link_config import OdasConfig
from acousticdiffusion.odas.observations import SstObs
from acousticdiffusion.odasloop.odaslive import OdasDied, OdasProcess

log = logging.getLogger(__name__)

STREAMS = ("ssl", "sst", "separated")


def _listener(host: str) -> socket.socket:
    s = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    s.bind((host, 0))
    s.listen(4)
    return s


class RawFeed:
    """Where odaslive's ``raw`` socket input connects; ``send`` streams frames in whole hops."""

    def __init__(self, host: str = "127.0.0.1", channels: int = 4, hop: int = 128) -> None:
        self._server = _listener(host)
        self.port = int(self._server.getsockname()[1])
        self.hop_bytes = channels * 2 * hop
        self._conn: socket.socket | None = None
        self._pending = b""
        self.hops_sent = 0
        """Hops sent on the current connection."""

    def accept(self, proc: OdasProcess, timeout: float) -> None:
        """Wait for ``proc`` to connect; ``OdasDied`` if it exits or does not connect in time."""
        self._server.settimeout(0.1)
        deadline = time.monotonic() + timeout
        while True:
            try:
                conn, _ = self._server.accept()
                break
            except socket.timeout:
                if not proc.alive():
                    raise proc.died("before connecting to the raw input socket") from None
                if time.monotonic() > deadline:
                    raise proc.died(f"without connecting to the raw input socket (port {self.port}) within {timeout:.0f} s") from None
        conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        self._conn, self._pending, self.hops_sent = conn, b"", 0

    def send(self, data: bytes) -> int:
        """Append frames; sends every whole hop now. Returns the hops sent by this call."""
        if self._conn is None:
            raise OdasDied("odaslive is not connected to the raw input socket")
        buf = self._pending + data
        n = len(buf) // self.hop_bytes
        try:
            self._conn.sendall(buf[: n * self.hop_bytes])
        except (BrokenPipeError, ConnectionResetError, OSError) as exc:
            self._conn = None
            raise OdasDied(f"odaslive closed its raw input socket ({exc})") from None
        self._pending = buf[n * self.hop_bytes:]
        self.hops_sent += n
        return n

    def end(self) -> None:
        """End of stream: odaslive answers what it has, emits one more message and exits."""
        if self._conn is not None:
            try:
                self._conn.shutdown(socket.SHUT_WR)
            except OSError:
                pass
            self._conn.close()
            self._conn = None

    def drop(self) -> None:
        """Forget a dead connection (odaslive crashed)."""
        if self._conn is not None:
            self._conn.close()
            self._conn = None

    def close(self) -> None:
        self.end()
        self._server.close()


@dataclasses.dataclass
class Generation:
    """What one odaslive run sent: raw bytes per stream, parsed SST/SSL messages, audio hops."""

    index: int
    hop_offset: int
    """Hops the loop had sent before this run started (its timeStamp t is loop hop hop_offset + t)."""
    raw: dict[str, bytearray] = dataclasses.field(default_factory=lambda: {s: bytearray() for s in STREAMS})
    sst: list[dict[str, Any]] = dataclasses.field(default_factory=list)
    ssl_count: int = 0
    latest: dict[str, int] = dataclasses.field(default_factory=lambda: {s: 0 for s in STREAMS})
    parse_errors: int = 0


class OdasTee:
    """Listens for odaslive's sinks, records each stream per generation, forwards it to ``forward``
    ports (stream -> port of the system under test, or None to only record)."""

    def __init__(self, forward: dict[str, int | None], odas: OdasConfig, host: str = "127.0.0.1",
                 channels: int = 4, record: bool = True) -> None:
        self.host = host
        self.forward = forward
        self.odas = odas
        self.record = record
        self.hop_bytes = channels * 2 * odas.hop_size
        self._servers = {s: _listener(host) for s in STREAMS}
        self.ports = {s: int(v.getsockname()[1]) for s, v in self._servers.items()}
        self.generations: list[Generation] = []
        self.forward_failures = 0
        self._cv = threading.Condition()
        self._closed = False
        self._threads = [threading.Thread(target=self._accept_loop, args=(s,), name=f"tee-{s}", daemon=True) for s in STREAMS]
        self._readers: list[threading.Thread] = []
        for t in self._threads:
            t.start()

    # ---- generations ------------------------------------------------------------------------------
    def new_generation(self, hop_offset: int) -> Generation:
        with self._cv:
            g = Generation(len(self.generations), hop_offset)
            self.generations.append(g)
            return g

    @property
    def current(self) -> Generation:
        return self.generations[-1]

    def latest_sst(self) -> SstObs | None:
        """The current run's newest SST message, as the stream's one observation type."""
        with self._cv:
            g = self.generations[-1] if self.generations else None
            return SstObs.from_event(g.sst[-1]) if g is not None and g.sst else None

    def wait_answered(self, timestamp: int, timeout: float, proc: OdasProcess) -> None:
        """Until the current run's SST, SSL and separated streams reached ``timestamp``."""
        deadline = time.monotonic() + timeout
        with self._cv:
            while True:
                g = self.generations[-1]
                if min(g.latest["ssl"], g.latest["sst"], g.latest["separated"] + 1) >= timestamp:
                    return
                if not proc.alive():
                    raise proc.died(f"before answering hop {timestamp}")
                if time.monotonic() > deadline:
                    raise proc.died(f"(no answer to hop {timestamp} within {timeout:.0f} s; streams at {g.latest})")
                self._cv.wait(0.05)

    # ---- connections ------------------------------------------------------------------------------
    def _accept_loop(self, stream: str) -> None:
        server = self._servers[stream]
        server.settimeout(0.2)
        while not self._closed:
            try:
                conn, _ = server.accept()
            except socket.timeout:
                continue
            except OSError:
                return
            with self._cv:
                gen = self.generations[-1] if self.generations else self.new_generation(0)
            t = threading.Thread(target=self._read, args=(stream, conn, gen), name=f"tee-{stream}-{gen.index}", daemon=True)
            self._readers.append(t)
            t.start()

    def _connect_forward(self, stream: str) -> socket.socket | None:
        port = self.forward.get(stream)
        if port is None:
            return None
        try:
            s = socket.create_connection((self.host, port), timeout=5.0)
            s.settimeout(None)
            return s
        except OSError as exc:
            self.forward_failures += 1
            log.warning("tee: cannot forward %s to port %d (%s); recording only", stream, port, exc)
            return None

    def _read(self, stream: str, conn: socket.socket, gen: Generation) -> None:
        fwd = self._connect_forward(stream)
        parser = _core.OdasStreamParser(stream, config=self.odas.core_dict()) if stream != "separated" else None
        audio_bytes = 0
        try:
            while True:
                try:
                    data = conn.recv(1 << 16)
                except OSError:
                    break
                if not data:
                    break
                if fwd is not None:
                    try:
                        fwd.sendall(data)
                    except OSError as exc:
                        log.warning("tee: the system under test closed its %s socket (%s); recording only", stream, exc)
                        fwd.close()
                        fwd = None
                msgs = parser.feed(data) if parser is not None else []
                with self._cv:
                    if self.record:
                        gen.raw[stream] += data
                    for m in msgs:
                        if m.get("type") == "error":
                            gen.parse_errors += 1
                            continue
                        gen.latest[stream] = max(gen.latest[stream], int(m["timestamp"]))
                        if stream == "sst":
                            gen.sst.append(m)
                        else:
                            gen.ssl_count += 1
                    if parser is None:
                        audio_bytes += len(data)
                        gen.latest[stream] = audio_bytes // self.hop_bytes
                    self._cv.notify_all()
        finally:
            if fwd is not None:
                try:
                    fwd.shutdown(socket.SHUT_WR)
                except OSError:
                    pass
                fwd.close()
            conn.close()

    def close(self, timeout: float = 5.0) -> None:
        self._closed = True
        for t in self._threads:
            t.join(timeout)
        for s in self._servers.values():
            s.close()
        for t in self._readers:
            t.join(timeout)
