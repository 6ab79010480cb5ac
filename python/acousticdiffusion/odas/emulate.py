"""ODAS emulator: connects to a listener exactly as ``odaslive`` does and replays a capture.

ODAS is the TCP client: at start-up it connects one socket per sink (SSL, SST, separated audio)
and exits when nobody listens. Every hop it writes one pretty-printed JSON object ending ``}\\n``
per JSON sink (one ``send`` each) and one hop of interleaved s16le audio (channels x hop frames)
to the audio sink. The emulator reproduces this from a capture folder, at real-time rate times
``speed`` (0: as fast as the sockets take it).
"""

from __future__ import annotations

import dataclasses
import json
import logging
import re
import socket
import time
from collections.abc import Iterable, Iterator
from pathlib import Path

log = logging.getLogger(__name__)

_END = re.compile(rb"\}\n(?=\{|\Z)")


def split_messages(data: bytes) -> list[bytes]:
    """Split an ODAS JSON file into its messages, byte for byte (each ends with ``}\\n``)."""
    out: list[bytes] = []
    start = 0
    for m in _END.finditer(data):
        out.append(data[start : m.end()])
        start = m.end()
    if data[start:].strip():
        out.append(data[start:])
    return out


@dataclasses.dataclass(frozen=True)
class EmulatorSettings:
    """Where to connect and how fast to stream. A port of -1 skips that stream."""

    host: str = "127.0.0.1"
    ssl_port: int = 9001
    sst_port: int = 9000
    separated_port: int = 10000
    speed: float = 1.0
    """1.0: real time (125 hops/s); 0: no pacing."""
    hop_size: int = 128
    sample_rate: float = 16000.0
    sample_bits: int = 16
    connect_timeout: float = 0.0
    """0: one attempt per socket, like ODAS (which exits when nobody listens); else retry this long."""
    reconnect_at: tuple[int, ...] = ()
    """Hop indices before which every socket is closed and connected again (the stream continues)."""
    max_hops: int = 0
    """Stop after this many hops (0: the whole capture)."""


@dataclasses.dataclass(frozen=True)
class ReplayCapture:
    """A capture split into per-hop writes."""

    ssl: list[bytes]
    sst: list[bytes]
    audio: list[bytes]

    @property
    def hops(self) -> int:
        return max(len(self.ssl), len(self.sst), len(self.audio))

    @classmethod
    def load(cls, folder: str | Path, hop_size: int = 128, sample_bits: int = 16) -> ReplayCapture:
        folder = Path(folder)
        read = lambda name: (folder / name).read_bytes() if (folder / name).is_file() else b""  # noqa: E731
        ssl = split_messages(read("ssl.json"))
        sst = split_messages(read("sst.json"))
        raw = read("separated.raw")
        audio: list[bytes] = []
        if raw:
            if not sst:
                raise ValueError(f"{folder}: separated.raw needs sst.json for its channel count")
            channels = len(json.loads(sst[0])["src"])
            hop_bytes = channels * hop_size * sample_bits // 8
            if len(raw) % hop_bytes:
                raise ValueError(f"{folder}/separated.raw: {len(raw)} bytes is not a whole number of {hop_bytes}-byte hops")
            audio = [raw[i : i + hop_bytes] for i in range(0, len(raw), hop_bytes)]
        return cls(ssl, sst, audio)


@dataclasses.dataclass(frozen=True)
class EmulationReport:
    hops: int
    bytes_sent: int
    connections: int
    elapsed_s: float


def _connect(host: str, port: int, timeout: float) -> socket.socket:
    deadline = time.monotonic() + timeout
    while True:
        try:
            s = socket.create_connection((host, port))
            s.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            return s
        except ConnectionRefusedError:
            if time.monotonic() >= deadline:
                raise
            time.sleep(0.05)


Hop = tuple[bytes | None, bytes | None, bytes | None]
"""One hop's writes: (SSL message, SST message, separated audio); None where the stream has nothing."""


def capture_hops(capture: ReplayCapture) -> Iterator[Hop]:
    for i in range(capture.hops):
        yield tuple(items[i] if i < len(items) else None for items in (capture.ssl, capture.sst, capture.audio))  # type: ignore[misc]


def emulate(capture: ReplayCapture | Iterable[Hop], settings: EmulatorSettings,
            streams: tuple[bool, bool, bool] | None = None) -> EmulationReport:
    """Stream a capture (or any iterable of per-hop writes, e.g. a closed-loop simulation; then
    ``streams`` says which of SSL, SST, separated it produces) to a listener; raises
    ``ConnectionError`` when nobody listens or the listener closes a socket (where ODAS would exit
    or die of SIGPIPE)."""
    st = settings
    if isinstance(capture, ReplayCapture):
        streams = (bool(capture.ssl), bool(capture.sst), bool(capture.audio))
        hops: Iterable[Hop] = capture_hops(capture)
    else:
        if streams is None:
            raise ValueError("emulate: say which streams a hop iterable produces (streams=(ssl, sst, separated))")
        hops = capture
    ports = [(st.ssl_port, "ssl"), (st.sst_port, "sst"), (st.separated_port, "separated")]
    active = [(k, port, name) for k, ((port, name), has) in enumerate(zip(ports, streams)) if port >= 0 and has]
    if not active:
        raise ValueError("nothing to stream: every port is disabled or the capture is empty")
    hop_s = st.hop_size / st.sample_rate
    socks: list[socket.socket] = []
    connections = 0
    sent = 0
    n = 0

    def open_all() -> None:
        nonlocal connections
        for _, port, name in active:
            socks.append(_connect(st.host, port, st.connect_timeout))
            log.info("connected %s to %s:%d", name, st.host, port)
        connections += 1

    def close_all() -> None:
        while socks:
            socks.pop().close()

    t0 = time.monotonic()
    try:
        open_all()
        for i, hop in enumerate(hops):
            if st.max_hops > 0 and i >= st.max_hops:
                break
            if i in st.reconnect_at:
                log.info("reconnecting before hop %d", i)
                close_all()
                open_all()
            if st.speed > 0:
                delay = t0 + i * hop_s / st.speed - time.monotonic()
                if delay > 0:
                    time.sleep(delay)
            for sock, (k, _, _) in zip(socks, active):
                data = hop[k]
                if data:
                    sock.sendall(data)
                    sent += len(data)
            n = i + 1
    finally:
        close_all()
    return EmulationReport(hops=n, bytes_sent=sent, connections=connections, elapsed_s=time.monotonic() - t0)
