"""The socket side of the runtime's input feeds (odometry, obstacles): one listening UDP or TCP socket
served on its own thread; every datagram, new connection and chunk of a connection's bytes goes to the
feed's handlers, and whatever a handler raises is logged (rate-limited) while the feed goes on: one bad
input never stops it (docs/reliability.md).
"""

from __future__ import annotations

import dataclasses
import logging
import selectors
import socket
import threading
import time
from collections.abc import Callable
from typing import Any, Protocol

from acousticdiffusion.runtime.config import listen_socket
from acousticdiffusion.runtime.ratelog import RateLimitedLog

MAX_TCP_SENDERS = 8


def sender_name(sender: object) -> str:
    if isinstance(sender, tuple) and len(sender) >= 2:
        return f"{sender[0]}:{sender[1]}"
    return str(sender)


@dataclasses.dataclass
class Connection:
    """One TCP sender: its socket, address, the feed's per-connection state and when it last delivered."""

    sock: socket.socket
    peer: tuple[str, int]
    state: Any
    active: float


class Handlers(Protocol):
    def datagram(self, data: bytes, peer: tuple[str, int]) -> None: ...

    def connected(self, peer: tuple[str, int], now: float) -> Any:
        """The per-connection state of a new TCP sender."""

    def received(self, conn: Connection, data: bytes) -> None: ...

    def disconnected(self, conn: Connection) -> None: ...

    def make_room(self, conns: list[Connection]) -> Connection | None:
        """With ``MAX_TCP_SENDERS`` connected: the one to close for a new sender, or None to refuse it."""


class SocketServer:
    """Serves ``transport`` ("udp" / "tcp") on ``host:port`` for ``handlers`` on a daemon thread named ``name``."""

    def __init__(self, name: str, transport: str, host: str, port: int, handlers: Handlers, bad: RateLimitedLog,
                 log: logging.Logger, max_senders: int = MAX_TCP_SENDERS) -> None:
        if transport not in ("udp", "tcp"):
            raise ValueError(f"{name}: a socket feed serves udp or tcp, not {transport!r}")
        self.name, self.transport, self.handlers, self.bad, self.log = name, transport, handlers, bad, log
        self.max_senders = max_senders
        self._stop = threading.Event()
        self._sock = listen_socket(name, transport, host, port, max_senders)
        self.port = self._sock.getsockname()[1]
        self._thread = threading.Thread(target=self._udp if transport == "udp" else self._tcp, name=name, daemon=True)
        self._thread.start()

    @property
    def alive(self) -> bool:
        return self._thread.is_alive()

    def guarded(self, what: str, fn: Callable[[], None]) -> None:
        """Run the handling of one input; whatever it raises is logged and the feed goes on."""
        try:
            fn()
        except Exception:
            self.bad.report("internal", "%s: unexpected error handling %s (the feed goes on)", self.name, what,
                            level=logging.ERROR)
            self.log.debug("%s: traceback", self.name, exc_info=True)

    def _udp(self) -> None:
        while not self._stop.is_set():
            try:
                data, peer = self._sock.recvfrom(65536)
            except socket.timeout:
                continue
            except OSError:
                if self._stop.is_set():
                    return
                time.sleep(0.01)  # e.g. an ICMP error queued on the socket: keep receiving
                continue
            self.guarded(f"a datagram from {sender_name(peer)}",
                         lambda data=data, peer=peer: self.handlers.datagram(data, peer))

    def _tcp(self) -> None:
        sel = selectors.DefaultSelector()
        sel.register(self._sock, selectors.EVENT_READ)
        conns: dict[socket.socket, Connection] = {}
        try:
            while not self._stop.is_set():
                try:
                    ready = sel.select(0.1)
                except OSError:
                    if self._stop.is_set():
                        return
                    time.sleep(0.01)
                    continue
                for key, _ in ready:
                    if key.fileobj is self._sock:
                        self.guarded("a new connection", lambda: self._accept(sel, conns))
                    else:
                        c = conns.get(key.fileobj)  # type: ignore[call-overload]
                        if c is not None:
                            self.guarded(f"data from {sender_name(c.peer)}", lambda c=c: self._read(sel, conns, c))
        finally:
            for c in conns.values():
                c.sock.close()
            sel.close()

    def _accept(self, sel: selectors.BaseSelector, conns: dict[socket.socket, Connection]) -> None:
        try:
            sock, peer = self._sock.accept()
        except (socket.timeout, BlockingIOError):
            return
        except OSError as exc:  # e.g. out of file descriptors: keep the listening socket
            self.bad.report("accept", "%s: cannot accept a connection: %s", self.name, exc)
            time.sleep(0.05)
            return
        if len(conns) >= self.max_senders:
            victim = self.handlers.make_room(list(conns.values()))
            if victim is None:
                sock.close()
                self.bad.report("too-many", "%s: more than %d senders: connection from %s refused", self.name,
                                self.max_senders, sender_name(peer))
                return
            self.log.warning("%s: %d senders connected; closing %s", self.name, len(conns), sender_name(victim.peer))
            self._close(sel, conns, victim)
        sock.setblocking(False)
        now = time.monotonic()
        conns[sock] = Connection(sock, peer, self.handlers.connected(peer, now), now)
        sel.register(sock, selectors.EVENT_READ)

    def _read(self, sel: selectors.BaseSelector, conns: dict[socket.socket, Connection], c: Connection) -> None:
        try:
            data = c.sock.recv(65536)
        except (BlockingIOError, InterruptedError):
            return
        except OSError as exc:
            self.log.info("%s: sender %s: %s", self.name, sender_name(c.peer), exc)
            data = b""
        if not data:
            self.log.info("%s: sender %s disconnected", self.name, sender_name(c.peer))
            self._close(sel, conns, c)
            return
        self.handlers.received(c, data)

    def _close(self, sel: selectors.BaseSelector, conns: dict[socket.socket, Connection], c: Connection) -> None:
        sel.unregister(c.sock)
        conns.pop(c.sock, None)
        c.sock.close()
        self.handlers.disconnected(c)

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=2.0)
        self._sock.close()
