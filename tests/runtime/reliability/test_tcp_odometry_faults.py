"""Fault injection into a live runtime, session 2: odometry over TCP, paths over TCP (issue 16).

The runtime listens for odometry senders and path clients; the fake robot sends odometry over one
TCP connection. Probes: an idle client that connects before the real sender, the real sender
reconnecting while an idle client holds a connection, 60 MiB without a newline, and lines that
used to end the odometry thread. Same outcome checks as session 1 (see test_odas_udp_faults.py).
"""

from __future__ import annotations

import socket
import time

import pytest
from fault_driver import CAPTURE, RECOVERY_S, RobotSide, Session, logged, result, run_session

pytestmark = pytest.mark.skipif(not CAPTURE.is_dir(), reason="ODAS captures not found")

CHUNK = b"x" * (1 << 16)


def _idle_client_first(s: Session) -> float:
    """An odometry client that connects and sends nothing, then the real sender (0.5 s later)."""
    assert s.robot is not None
    s.extra["idle"] = socket.create_connection(("127.0.0.1", int(s.ports["odometry"] or 0)))
    s.extra["idle port"] = s.extra["idle"].getsockname()[1]
    s.robot.wait_until(s.robot.t + 0.5)
    return s.robot.call(lambda r: (r.start_odometry(), r.t)[1])


def _sender_reconnects(s: Session) -> float:
    """A second idle client connects, then the real sender drops its connection and opens a new one."""
    assert s.robot is not None
    s.extra["idle2"] = socket.create_connection(("127.0.0.1", int(s.ports["odometry"] or 0)))
    time.sleep(0.2)
    return s.robot.call(lambda r: (r.stop_odometry(), r.start_odometry(), r.t)[2])


def _sixty_mib_without_newline(s: Session) -> float:
    assert s.robot is not None
    c = socket.create_connection(("127.0.0.1", int(s.ports["odometry"] or 0)))
    s.extra["flood port"] = c.getsockname()[1]
    t0 = time.monotonic()
    for _ in range(60 * 16):  # 60 MiB in 64 KiB writes
        c.sendall(CHUNK)
    s.probe_extra.update(bytes=60 << 20, send_s=round(time.monotonic() - t0, 2))
    c.close()
    return s.robot.t


def _junk_path_client(s: Session) -> float:
    """A client on the TCP path port that sends junk and never reads, for 1 s."""
    assert s.robot is not None
    c = socket.create_connection(("127.0.0.1", int(s.ports["publish"] or 0)))
    c.setblocking(False)
    try:
        c.send(b"GET / HTTP/1.1\r\n\r\n" * 3000)
    except BlockingIOError:
        pass
    s.robot.wait_until(s.robot.t + 1.0)
    s.extra["junk client"] = c  # closed at the end: it stays connected and never reads
    return s.robot.t


def _owner_line(data: bytes):  # type: ignore[no-untyped-def]
    def fault(s: Session) -> float:
        assert s.robot is not None
        return s.robot.call(lambda r: (r.send_odometry(data), r.t)[1])  # on the live sender's own connection
    return fault


def _script(s: Session, out: dict[str, object]) -> None:
    s.start_robot(streams=RobotSide.STREAMS, odometry=False)
    s.probe("TCP odometry: an idle client connects before the real sender", _idle_client_first)
    s.probe("TCP odometry: the real sender reconnects while an idle client is connected", _sender_reconnects)
    s.probe("TCP odometry: 60 MiB without a newline on a second connection", _sixty_mib_without_newline)
    s.probe("TCP odometry: a 10 kB line from the live sender", _owner_line(b"y" * 10_000 + b"\n"))
    s.probe("TCP odometry: 3000 x '[' and a 400-digit number from the live sender",
            _owner_line(b"[" * 3000 + b'\n{"x": 1' + b"0" * 399 + b', "y": 0, "yaw": 0}\n'))
    s.probe("TCP paths: a client that sends junk and never reads", _junk_path_client)
    out["alive"] = s.threads_alive()
    late = socket.create_connection(("127.0.0.1", int(s.ports["publish"] or 0)))  # a new path client
    late.settimeout(10.0)
    out["late client line"] = late.recv(1 << 16)
    late.close()
    for k in ("idle", "idle2", "junk client"):
        s.extra.pop(k).close()


@pytest.fixture(scope="module")
def session(tmp_path_factory):  # type: ignore[no-untyped-def]
    return run_session(tmp_path_factory.mktemp("reliability-tcp"), "tcp", "tcp", _script)


def test_an_idle_client_that_connects_first_cannot_lock_out_the_real_sender(session) -> None:  # type: ignore[no-untyped-def]
    res = result(session["session"].results, "TCP odometry: an idle client")
    logged(res, rf"odometry: sender 127\.0\.0\.1:{session['session'].extra['idle port']} connected")
    assert any("odometry" in h for h in res.holds)  # it held for odometry until the real sender came


def test_the_real_sender_can_reconnect_past_an_idle_client(session) -> None:  # type: ignore[no-untyped-def]
    res = result(session["session"].results, "TCP odometry: the real sender reconnects")
    logged(res, r"odometry: sender 127\.0\.0\.1:\d+ connected; 127\.0\.0\.1:\d+ feeds odometry")


def test_a_line_without_newline_is_bounded(session) -> None:  # type: ignore[no-untyped-def]
    res = result(session["session"].results, "TCP odometry: 60 MiB")
    assert res.max_gap_s <= RECOVERY_S  # planning went on while the flood was read
    port = session["session"].extra["flood port"]
    logged(res, rf"odometry: line from 127\.0\.0\.1:{port} longer than max_line_bytes = 4096")
    res = result(session["session"].results, "TCP odometry: a 10 kB line")
    assert res.max_gap_s <= RECOVERY_S
    logged(res, r"longer than max_line_bytes = 4096")


def test_lines_that_used_to_end_the_thread_are_skipped(session) -> None:  # type: ignore[no-untyped-def]
    res = result(session["session"].results, "TCP odometry: 3000")
    assert res.max_gap_s <= RECOVERY_S
    logged(res, r"nested too deeply")
    logged(res, r"field `x` must be a finite number")
    assert session["alive"]["odometry"]


def test_no_thread_ended_and_tcp_paths_reach_a_new_client(session) -> None:  # type: ignore[no-untyped-def]
    assert all(session["alive"].values()), session["alive"]
    assert session["late client line"].startswith(b'{"type": ')


def test_a_path_client_that_sends_junk_changes_nothing(session) -> None:  # type: ignore[no-untyped-def]
    res = result(session["session"].results, "TCP paths: a client that sends junk")
    assert res.max_gap_s <= RECOVERY_S
    logged(res, r"paths: client 127\.0\.0\.1:\d+ connected")


def test_nothing_was_logged_as_an_error_and_the_run_log_replays_bit_for_bit(session) -> None:  # type: ignore[no-untyped-def]
    assert session["errors"] == []
    rep = session["replay"]
    assert rep["identical"] and rep["plans"] == rep["recorded"] > 5, rep
