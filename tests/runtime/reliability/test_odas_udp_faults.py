"""Fault injection into a live runtime, session 1: ODAS faults and UDP odometry (issue 16).

One runtime on loopback (ephemeral ports), fed by a fake robot streaming the real ``caller_only``
capture in a loop and odometry over UDP. The probes run in order, each a bad input followed by
good input, and each test asserts one probe's outcome: planning resumes within 1 s of good input
(ODAS time base), the bad input is named in a log line, RSS grows by at most 20 MB, and at the end
no thread has ended and the run log replays bit for bit. ``AD_RELIABILITY_REPORT=file.json``
writes the measured figures (docs/reliability.md).
"""

from __future__ import annotations

import math
import re
import socket
import time
from pathlib import Path

import numpy as np
import pytest
from fault_driver import CAPTURE, RECOVERY_S, RSS_MB, RobotSide, Session, logged, result, run_session

pytestmark = pytest.mark.skipif(not CAPTURE.is_dir(), reason="ODAS captures not found")

def _hostile(port: int | None) -> socket.socket:
    return socket.create_connection(("127.0.0.1", int(port or 0)))


def _ssl_message(ts: int) -> bytes:
    return (b'{\n    "timeStamp": %d,\n    "src": [\n        { "x": 0.100, "y": 0.000, "z": 0.995, "E": 0.300 }\n'
            b'    ]\n}\n' % ts)


def _startup(s: Session) -> float:
    """SST and separated audio first, odometry 1 s later, the SSL sink 2 s after ODAS started."""
    r = s.robot
    assert r is not None
    r.call(lambda r: (r.connect("sst"), r.connect("separated")))
    t0 = r.t
    r.wait_until(t0 + 1.0)
    r.call(RobotSide.start_odometry)
    r.wait_until(t0 + 2.0)
    return r.call(lambda r: (r.connect("ssl"), r.t)[1])


def _odometry_datagram(data: bytes):  # type: ignore[no-untyped-def]
    def fault(s: Session) -> float:
        assert s.robot is not None
        return s.robot.call(lambda r: (r.send_odometry(data), r.t)[1])  # from the live sender's own socket
    return fault


def _second_udp_sender(s: Session) -> float:
    """Valid samples (x = 100 m) from a second UDP socket for 1 s while the live sender goes on."""
    assert s.robot is not None
    c = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    c.bind(("127.0.0.1", 0))
    s.probe_extra["port"] = c.getsockname()[1]
    end = time.monotonic() + 1.0
    while time.monotonic() < end:
        c.sendto(b'{"x": 100.0, "y": 0.0, "yaw": 0.0}\n', ("127.0.0.1", int(s.ports["odometry"] or 0)))
        time.sleep(0.02)
    c.close()
    return s.robot.t


def _inject(stream: str, data: bytes):  # type: ignore[no-untyped-def]
    def fault(s: Session) -> float:
        assert s.robot is not None
        return s.robot.call(lambda r: (r.send(stream, data), r.t)[1])
    return fault


def _second_client(stream: str, payload: bytes | None, seconds: float):  # type: ignore[no-untyped-def]
    """A second client on a live ODAS port for ``seconds`` (wall): silent, or sending ``payload``
    at about ODAS's rate. Records the hops the listener decoded against the hops sent."""
    def fault(s: Session) -> float:
        assert s.robot is not None and s.svc.link is not None
        idx = ["ssl", "sst", "separated", "postfiltered"].index(stream)
        decoded0, sent0 = s.svc.link.status()[idx].messages, s.robot.hop
        c = _hostile(s.ports[stream])
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            if payload:
                c.sendall(payload)
            time.sleep(0.008)
        t = s.robot.t
        decoded, sent = s.svc.link.status()[idx].messages - decoded0, s.robot.hop - sent0
        s.probe_extra.update(hops_decoded=decoded, hops_sent=sent)
        c.close()
        return t
    return fault


def _script(s: Session, out: dict[str, object]) -> None:
    rng = np.random.default_rng(16)
    s.start_robot(streams=(), odometry=False)
    s.probe("startup: odometry after ODAS, no SSL sink yet", _startup)
    out["skipped_before_odom"] = s.svc.core.skipped_before_odom
    # One loop of the capture without a fault: warms the recognizer up (so later RSS figures are
    # the faults' own) and gives the reference gap between paths.
    s.probe("no fault (reference, 10 s)", lambda s: (s.robot.wait_until(s.robot.t + 10.0), s.robot.t)[1])  # type: ignore[union-attr]
    s.probe("odometry datagram: 60000 x '['", _odometry_datagram(b"[" * 60000))
    s.probe("odometry datagram: 3000 x '[' (within the line limit)", _odometry_datagram(b"[" * 3000))
    s.probe("odometry datagram: a 400-digit number", _odometry_datagram(b'{"x": 1' + b"0" * 399 + b', "y": 0, "yaw": 0}'))
    s.probe("odometry datagram: not JSON, NaN, a missing field, invalid UTF-8",
            _odometry_datagram(b'not json\n{"x": NaN, "y": 0, "yaw": 0}\n{"x": 0, "y": 0}\n\xff\xfe\n[1, 2]'))
    s.probe("odometry: a second UDP sender with valid samples (1 s)", _second_udp_sender)
    s.probe("separated audio: a second client that sends nothing (2 s)", _second_client("separated", None, 2.0))
    s.probe("separated audio: a second client that streams random bytes (2 s)",
            _second_client("separated", rng.integers(0, 256, 1024, dtype=np.uint8).tobytes(), 2.0))
    s.probe("SSL: a second client that sends garbage (1.5 s)", _second_client("ssl", b"GET / HTTP/1.1\r\n\r\n" * 8, 1.5))
    msg = _ssl_message(10)
    s.probe("SSL: a truncated message", _inject("ssl", msg[: len(msg) // 2]))
    s.probe("SSL: garbage between messages", _inject("ssl", b"\x00\x01garbage\xff" * 64))
    s.probe("SST: a 1 MiB object", _inject("sst", b'{\n    "timeStamp": 5,\n    "src": [' +
                                            b'{ "id": 1, "tag": "", "x": 0.1, "y": 0.1, "z": 0.9, "activity": 0.9 },' * 15000
                                            + b"]\n}\n"))
    s.probe("SST: 10 000-deep nesting", _inject("sst", b'{\n    "timeStamp": 5,\n    "src": ' + b"[" * 10000 +
                                                b"]" * 10000 + b"\n}\n"))
    s.probe("SST: a 5 MB unclosed string", _inject("sst", b'{\n    "timeStamp": 5,\n    "src": [\n        { "id": 1, "tag": "'
                                                   + b"x" * 5_000_000))
    restarts = s.svc.timebase.restarts
    far = re.sub(rb'"timeStamp": \d+', b'"timeStamp": 1000000000', s.robot.capture.sst[100], count=1)  # type: ignore[union-attr]
    s.probe("SST: one message with timeStamp 1e9", _inject("sst", far))
    out["restarts"] = (restarts, s.svc.timebase.restarts)
    s.probe("separated audio: 10 hops of random samples on the live stream",
            _inject("separated", rng.integers(0, 256, 10 * 1024, dtype=np.uint8).tobytes()))
    out["alive"] = s.threads_alive()
    out["publisher_address"] = s.svc.publisher.local_address  # type: ignore[union-attr]
    out["statuses"] = [m for _, lv, m in s.log.records if m.startswith("status:")]


@pytest.fixture(scope="module")
def session(tmp_path_factory):  # type: ignore[no-untyped-def]
    return run_session(tmp_path_factory.mktemp("reliability-odas"), "udp", "udp", _script)


def test_startup_holds_for_the_missing_ssl_sink_and_skips_ticks_before_odometry(session) -> None:  # type: ignore[no-untyped-def]
    res = result(session["session"].results, "startup")
    assert any("ssl" in h for h in res.holds), res.holds  # case 3: held, not "healthy" with nothing published
    logged(res, r"hold: waiting for ODAS ssl")
    assert session["skipped_before_odom"] > 0  # case 6: ODAS before odometry is no error
    assert not [m for m in res.log if "no odometry at or before" in m]


def test_odometry_datagrams_cannot_end_the_odometry_thread(session) -> None:  # type: ignore[no-untyped-def]
    for prefix, pattern in [("odometry datagram: 60000", r"longer than max_line_bytes = 4096 \(60000 bytes"),
                            ("odometry datagram: 3000", r"nested too deeply"),
                            ("odometry datagram: a 400-digit", r"field `x` must be a finite number, got 1000"),
                            ("odometry datagram: not JSON", r"odometry: bad line .* not JSON")]:
        res = result(session["session"].results, prefix)
        assert res.max_gap_s <= RECOVERY_S, f"{res.name}: planning stopped for {res.max_gap_s:.2f} s"
        logged(res, pattern)
    assert session["alive"]["odometry"]


def test_a_second_odometry_sender_cannot_move_the_robot(session) -> None:  # type: ignore[no-untyped-def]
    res = result(session["session"].results, "odometry: a second UDP sender")
    assert res.max_gap_s <= RECOVERY_S
    logged(res, rf"odometry: sample from 127\.0\.0\.1:{res.extra['port']} ignored: 127\.0\.0\.1:\d+ is the sender")
    assert all(p["pose"][0] == 0.0 for p in session["session"].rx.paths())  # x = 100 never reached the core


def test_a_second_audio_client_cannot_starve_recognition(session) -> None:  # type: ignore[no-untyped-def]
    # The first waiting client of a stream is logged with its address; another one within 5 s is
    # counted (status line) and named once its bytes have waited for the takeover time.
    for prefix, pattern in [
            ("separated audio: a second client that sends nothing",
             r"ODAS separated connection \d+ from 127\.0\.0\.1:\d+ waits unread: connection 1 has the stream"),
            ("separated audio: a second client that streams",
             r"ODAS separated connection \d+: connection \d+ sends while connection 1 has the stream: not read")]:
        res = result(session["session"].results, prefix)
        assert res.max_gap_s <= RECOVERY_S
        logged(res, pattern)
        got = res.extra
        assert got["hops_decoded"] >= 0.9 * got["hops_sent"], got  # ODAS's audio is still decoded, none thrown away


def test_a_second_json_client_is_not_read_while_odas_delivers(session) -> None:  # type: ignore[no-untyped-def]
    res = result(session["session"].results, "SSL: a second client")
    assert res.max_gap_s <= RECOVERY_S
    logged(res, r"ODAS ssl connection \d+ from 127\.0\.0\.1:\d+ waits unread")


@pytest.mark.parametrize("prefix,pattern", [
    ("SSL: a truncated message", r"ODAS ssl connection 1: malformed message at byte \d+"),
    ("SSL: garbage between messages", r"ODAS ssl connection 1: unexpected byte 0x00 between messages at byte \d+"),
    ("SST: a 1 MiB object", r"ODAS sst connection 1: message starting at byte \d+ exceeds the 65536-byte cap"),
    ("SST: 10 000-deep nesting", r"ODAS sst connection 1: malformed message at byte \d+"),
    ("SST: a 5 MB unclosed string", r"ODAS sst connection 1: message starting at byte \d+ exceeds the 65536-byte cap"),
])
def test_malformed_odas_messages_are_logged_with_reason_and_offset(session, prefix: str, pattern: str) -> None:  # type: ignore[no-untyped-def]
    res = result(session["session"].results, prefix)
    assert res.max_gap_s <= RECOVERY_S
    logged(res, pattern)


def test_a_timestamp_far_ahead_is_dropped_not_a_new_epoch(session) -> None:  # type: ignore[no-untyped-def]
    res = result(session["session"].results, "SST: one message with timeStamp 1e9")
    assert res.max_gap_s <= RECOVERY_S
    logged(res, r"timeStamp 1000000000 of the message at byte \d+ jumps \d+ hops ahead")
    before, after = session["restarts"]
    assert after == before  # the real stream did not look like an ODAS restart
    paths = session["session"].rx.paths()
    assert max(p["t"] for p in paths) < 3600  # the time base did not move 92 days ahead


def test_random_audio_on_the_live_stream_is_survived(session) -> None:  # type: ignore[no-untyped-def]
    res = result(session["session"].results, "separated audio: 10 hops")
    assert res.max_gap_s <= RECOVERY_S


def test_no_input_ended_a_thread_and_the_listener_still_accepts(session) -> None:  # type: ignore[no-untyped-def]
    assert all(session["alive"].values()), session["alive"]


def test_the_status_line_reports_replan_latency(session) -> None:  # type: ignore[no-untyped-def]
    lines = session["statuses"]
    assert lines
    m = re.search(r"replan mean ([\d.]+|nan) ms, P95 ([\d.]+|nan) ms", lines[-1])
    assert m and not math.isnan(float(m[1])) and not math.isnan(float(m[2])), lines[-1]


def test_the_udp_publisher_is_bound_to_loopback(session) -> None:  # type: ignore[no-untyped-def]
    assert session["publisher_address"][0] == "127.0.0.1"


def test_nothing_was_logged_as_an_error_and_the_run_log_replays_bit_for_bit(session) -> None:  # type: ignore[no-untyped-def]
    assert session["errors"] == []
    rep = session["replay"]
    assert rep["identical"] and rep["plans"] == rep["recorded"] > 20, rep


def test_rss_stays_bounded_over_every_fault_probe(session) -> None:  # type: ignore[no-untyped-def]
    # (The reference interval is the runtime warming up, about 15-20 MB: no fault, no bar.)
    for res in session["session"].results.values():
        if not res.name.startswith("no fault"):
            assert res.rss_growth_mb <= RSS_MB, f"{res.name}: {res.rss_growth_mb:.1f} MB"


def test_the_probes_covered_every_planned_fault(session) -> None:  # type: ignore[no-untyped-def]
    assert len(session["session"].results) == 17
    assert Path(session["session"].run_dir, "inputs.jsonl").stat().st_size > 0
