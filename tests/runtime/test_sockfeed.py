"""The socket server under the odometry and obstacle feeds: routing, per-connection state, a full house,
and a handler that raises (logged; the feed goes on)."""

from __future__ import annotations

import logging
import socket
import threading
import time

import pytest
from acousticdiffusion.runtime.ratelog import RateLimitedLog
from acousticdiffusion.runtime.sockfeed import Connection, SocketServer, sender_name

log = logging.getLogger("test.sockfeed")


class Recorder:
    def __init__(self, room: bool = False) -> None:
        self.events: list[tuple] = []
        self.room = room
        self.lock = threading.Lock()

    def _add(self, *e: object) -> None:
        with self.lock:
            self.events.append(e)

    def datagram(self, data: bytes, peer: tuple[str, int]) -> None:
        if data == b"boom":
            raise RuntimeError("a handler bug")
        self._add("datagram", data)

    def connected(self, peer: tuple[str, int], now: float) -> list[bytes]:
        self._add("connected", peer)
        return []

    def received(self, conn: Connection, data: bytes) -> None:
        if data.startswith(b"boom"):
            raise RuntimeError("a handler bug")
        conn.state.append(data)
        self._add("received", bytes(b"".join(conn.state)))

    def disconnected(self, conn: Connection) -> None:
        self._add("disconnected", conn.peer)

    def make_room(self, conns: list[Connection]) -> Connection | None:
        self._add("full", len(conns))
        return min(conns, key=lambda c: c.active) if self.room else None

    def kinds(self, kind: str) -> list[tuple]:
        with self.lock:
            return [e for e in self.events if e[0] == kind]


def wait_for(cond, timeout: float = 5.0) -> bool:  # type: ignore[no-untyped-def]
    t_end = time.monotonic() + timeout
    while not cond() and time.monotonic() < t_end:
        time.sleep(0.01)
    return bool(cond())


def test_udp_datagrams_reach_the_handler_and_a_raising_handler_does_not_stop_the_feed() -> None:
    rec, bad = Recorder(), RateLimitedLog(log, every_s=10.0, burst=3)
    srv = SocketServer("test", "udp", "127.0.0.1", 0, rec, bad, log)
    try:
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            for m in (b"one", b"boom", b"two"):
                s.sendto(m, ("127.0.0.1", srv.port))
        assert wait_for(lambda: len(rec.kinds("datagram")) == 2)
        assert [e[1] for e in rec.kinds("datagram")] == [b"one", b"two"]
        assert bad.count("internal") == 1 and srv.alive
    finally:
        srv.close()
    assert not srv.alive


def test_tcp_connections_keep_their_state_and_a_full_house_refuses_or_makes_room() -> None:
    for room in (False, True):
        rec, bad = Recorder(room=room), RateLimitedLog(log, every_s=10.0, burst=3)
        srv = SocketServer("test", "tcp", "127.0.0.1", 0, rec, bad, log, max_senders=2)
        socks = []
        try:
            for _ in range(2):
                socks.append(socket.create_connection(("127.0.0.1", srv.port)))
            assert wait_for(lambda: len(rec.kinds("connected")) == 2)
            socks[0].sendall(b"ab")
            assert wait_for(lambda: rec.kinds("received") == [("received", b"ab")])
            socks[0].sendall(b"boom")  # a handler that raises: logged, the connection and the feed go on
            assert wait_for(lambda: bad.count("internal") == 1)
            socks[0].sendall(b"cd")
            assert wait_for(lambda: ("received", b"abcd") in rec.kinds("received"))
            third = socket.create_connection(("127.0.0.1", srv.port))
            socks.append(third)
            assert wait_for(lambda: len(rec.kinds("full")) == 1)
            if room:  # the oldest-active one was closed for the newcomer
                assert wait_for(lambda: len(rec.kinds("disconnected")) == 1 and len(rec.kinds("connected")) == 3)
            else:  # refused: never connected, the count names it
                assert wait_for(lambda: bad.count("too-many") == 1)
                assert len(rec.kinds("connected")) == 2
            socks[1].close()
            assert wait_for(lambda: len(rec.kinds("disconnected")) == (2 if room else 1))
            assert srv.alive
        finally:
            for s in socks:
                s.close()
            srv.close()


def test_a_feed_serves_only_udp_or_tcp_and_names_senders() -> None:
    with pytest.raises(ValueError, match="udp or tcp, not 'ros2'"):
        SocketServer("test", "ros2", "127.0.0.1", 0, Recorder(), RateLimitedLog(log), log)
    assert sender_name(("10.0.0.2", 5000)) == "10.0.0.2:5000" and sender_name("x") == "x"
