"""The runtime's defences against bad input, part by part (issue 16): rate-limited reports, the
bounded line splitter, the odometry line parser and sender policy, config checks, the assembler's
start-up rule, event arrival times. The live fault-injection suite is tests/runtime/reliability/."""

from __future__ import annotations

import errno
import logging
import socket
import time

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from acousticdiffusion.runtime.config import OdometryConfig, PublishConfig, bind_error, check_host, check_port
from acousticdiffusion.runtime.odometry import BadLine, LineSplitter, OdometryFeed, SenderPolicy, parse_line
from acousticdiffusion.runtime.publish import PathPublisher
from acousticdiffusion.runtime.ratelog import RateLimitedLog
from acousticdiffusion.tomlconfig import ConfigError
from acousticdiffusion.windows.assembler import OnlineAssembler, TickClock
from acousticdiffusion.odas.observations import SslObs, SstObs
from acousticdiffusion.windows.observations import OdomObs


class _Clock:
    def __init__(self) -> None:
        self.t = 0.0

    def __call__(self) -> float:
        return self.t


def test_rate_limited_log_reports_the_first_of_each_kind_then_counts(caplog: pytest.LogCaptureFixture) -> None:
    clock = _Clock()
    rl = RateLimitedLog(logging.getLogger("test.ratelog"), every_s=5.0, burst=2, clock=clock)
    with caplog.at_level(logging.WARNING, logger="test.ratelog"):
        assert rl.report("a", "bad %s", "one")
        assert rl.report("a", "bad %s", "two")
        assert not rl.report("a", "bad %s", "three")  # over the burst in this window
        assert rl.report("b", "other")  # kinds are independent
        clock.t = 5.0
        assert rl.report("a", "bad %s", "four")
    msgs = [r.getMessage() for r in caplog.records]
    assert msgs[0].startswith("bad one (first of this kind")
    assert msgs[1] == "bad two"
    assert msgs[2].startswith("other (first")
    assert msgs[3] == "bad four (1 more of this kind since the last report)"
    assert rl.counts == {"a": 4, "b": 1} and rl.count("a") == 4 and rl.count("zzz") == 0
    with pytest.raises(ValueError, match="every_s"):
        RateLimitedLog(logging.getLogger("x"), every_s=0.0)


def test_line_splitter_drops_an_overlong_line_unbuffered_and_reports_it_once() -> None:
    long: list[int] = []
    sp = LineSplitter(8, long.append)
    assert sp.feed(b"abc\nde") == [b"abc"]
    assert sp.feed(b"f\n") == [b"def"]
    for _ in range(1000):  # a megabyte without a newline: never buffered
        assert sp.feed(b"x" * 1000) == []
        assert len(sp._buf) <= 8
    assert sp.feed(b"x\nok\n") == [b"ok"]
    assert long == [1000]  # reported once, when it passed the limit
    assert sp.feed(b"123456789\n12345678\n") == [b"12345678"]
    assert long == [1000, 9]


@settings(max_examples=60, deadline=None)
@given(st.lists(st.binary(max_size=20).filter(lambda b: b"\n" not in b), max_size=30), st.lists(st.integers(0, 400),
                                                                                                  max_size=10))
def test_line_splitter_gives_the_same_lines_in_any_chunking(lines: list[bytes], cuts: list[int]) -> None:
    data = b"".join(line + b"\n" for line in lines)
    want = [line for line in lines if len(line) <= 10]
    sp = LineSplitter(10, lambda n: None)
    got: list[bytes] = []
    prev = 0
    for c in sorted(min(c, len(data)) for c in cuts) + [len(data)]:
        got += sp.feed(data[prev:c])
        prev = c
    assert got == want


@pytest.mark.parametrize("line,kind", [
    (b"[" * 3000, "too-deep"),  # json raises RecursionError
    (b'{"a": ' * 5000, "too-deep"),
    (b'{"x": 1' + b"0" * 399 + b', "y": 0, "yaw": 0}', "bad-field"),  # float() raises OverflowError
    (b'{"x": 1' + b"0" * 5000 + b', "y": 0, "yaw": 0}', "not-json"),  # more digits than Python converts
    (b'{"x": 1e400, "y": 0, "yaw": 0}', "bad-field"),  # inf
    (b"\xff\xfe", "not-json"),
    (b"[1, 2]", "not-object"),
])
def test_parse_line_turns_any_input_into_a_sample_or_a_bad_line(line: bytes, kind: str) -> None:
    with pytest.raises(BadLine) as exc:
        parse_line(line)
    assert exc.value.kind == kind


def test_sender_policy_keeps_the_live_sender_and_hands_over_after_silence() -> None:
    p = SenderPolicy(0.2)
    assert p.accept("a", 0.0) and p.accept("a", 0.1)
    assert not p.accept("b", 0.15)  # a is live
    assert not p.accept("b", 0.29)
    assert p.accept("b", 0.31) and p.owner == "b"  # a was silent for 0.21 s
    assert not p.accept("a", 0.35)
    p.release("b")  # b's connection closed: the next sender takes over at once
    assert p.accept("a", 0.36) and p.owner == "a"


@pytest.mark.parametrize("transport", ["udp", "tcp"])
def test_odometry_feed_survives_every_bad_line_and_keeps_one_sender(transport: str) -> None:
    feed = OdometryFeed(OdometryConfig(transport=transport, port=0, sender_timeout_s=5.0))
    kind = socket.SOCK_DGRAM if transport == "udp" else socket.SOCK_STREAM
    live, other = socket.socket(socket.AF_INET, kind), socket.socket(socket.AF_INET, kind)
    try:
        for s in (live, other):
            s.connect(("127.0.0.1", feed.port))
        bad = [b"[" * 3000, b"y" * 5000, b'{"x": 1' + b"0" * 399 + b', "y": 0, "yaw": 0}', b"\xff"]
        for line in bad:
            live.send(line + b"\n")
        live.send(b'{"x": 1, "y": 2, "yaw": 3}\n')
        deadline = time.monotonic() + 10
        got = []
        while not got and time.monotonic() < deadline:
            got += feed.drain()
            time.sleep(0.01)
        other.send(b'{"x": 9, "y": 9, "yaw": 9}\n')  # a second sender while the first is live: ignored
        while feed.bad.count("other-sender") == 0 and time.monotonic() < deadline:
            time.sleep(0.01)
        live.send(b'{"x": 4, "y": 5, "yaw": 6}\n')
        while len(got) < 2 and time.monotonic() < deadline:
            got += feed.drain()
            time.sleep(0.01)
        assert [(g.x, g.y, g.yaw) for g in got] == [(1.0, 2.0, 3.0), (4.0, 5.0, 6.0)]
        assert feed.alive
        counts = feed.bad.counts
        assert counts["too-deep"] == 1 and counts["too-long"] >= 1 and counts["bad-field"] == 1
        assert counts["other-sender"] == 1
    finally:
        live.close()
        other.close()
        feed.close()


@pytest.mark.parametrize("transport", ["udp", "tcp"])
def test_an_odometry_port_in_use_is_a_config_error(transport: str) -> None:
    first = OdometryFeed(OdometryConfig(transport=transport, port=0))
    try:
        with pytest.raises(ConfigError, match=rf"\[odometry\] `port` = {first.port}: cannot listen .*in use"):
            OdometryFeed(OdometryConfig(transport=transport, port=first.port))
    finally:
        first.close()


def test_udp_paths_go_out_from_loopback() -> None:
    rx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    rx.bind(("127.0.0.1", 0))
    pub = PathPublisher(PublishConfig(port=rx.getsockname()[1]))
    try:
        assert pub.local_address[0] == "127.0.0.1"
        pub.publish({"type": "hold"})
        rx.settimeout(5)
        data, sender = rx.recvfrom(4096)
        assert sender == pub.local_address and data == b'{"type": "hold"}\n'
    finally:
        pub.close()
        rx.close()


def test_config_checks_name_key_and_value() -> None:
    check_host("t", "127.0.0.1")
    check_host("t", "robot.local")
    with pytest.raises(ConfigError, match=r'\[t\] invalid config host = "999.1.1.1"'):
        check_host("t", "999.1.1.1")
    check_port("t", "port", 0)
    check_port("t", "ssl_port", -1, disable=True)
    for bad in (-1, 65536, True, "9000"):
        with pytest.raises(ConfigError, match=r"\[t\] `port` = "):
            check_port("t", "port", bad)
    e = bind_error("odometry", "127.0.0.1", 9100, OSError(errno.EADDRINUSE, "Address already in use"))
    assert str(e) == "[odometry] `port` = 9100: cannot listen on 127.0.0.1:9100 (Address already in use)"
    e = bind_error("odometry", "8.8.8.8", 9100, OSError(errno.EADDRNOTAVAIL, "Cannot assign requested address"))
    assert str(e).startswith("[odometry] `host` = '8.8.8.8': cannot listen there")


def test_ticks_before_the_first_odometry_sample_are_skipped_not_an_error() -> None:
    asm = OnlineAssembler(TickClock())
    none, nobool = np.zeros(0), np.zeros(0, dtype=bool)
    ticks = []
    for ts in range(1, 300, 5):  # ODAS runs 2.4 s (hop 8 ms) before odometry starts
        ticks += asm.push_ssl(SslObs(ts, none, none, none, nobool))
        ticks += asm.push_sst(SstObs(ts, np.zeros(0, dtype=np.int64), none, none, none, nobool))
    assert ticks == []
    ticks += asm.push_odom(OdomObs(1.05, 0.0, 0.0, 0.0))
    assert ticks == [] and asm.skipped_before_odom == 10  # ticks 1..10 (t <= 1.0 s) have no pose
    ticks += asm.push_odom(OdomObs(1.5, 0.0, 0.0, 0.0))
    assert [t.k for t in ticks] == [11, 12, 13, 14, 15]
    assert all(t.pose == (0.0, 0.0, 0.0) for t in ticks) and asm.skipped_before_odom == 10


def test_link_events_carry_their_arrival_time() -> None:
    from acousticdiffusion.odas.link_config import ListenerSettings
    from acousticdiffusion.odas.live import ConnectionEvent, OdasLink

    with OdasLink(ListenerSettings(ssl_port=0, sst_port=0, separated_port=-1, postfiltered_port=-1)) as link:
        t0 = time.monotonic()
        c = socket.create_connection(("127.0.0.1", int(link.ports()["ssl"] or 0)))
        c.sendall(b'{\n    "timeStamp": 1,\n    "src": [\n        { "x": 0.1, "y": 0.0, "z": 0.99, "E": 0.3 }\n    ]\n}\n')
        evs = [link.next_event(10.0), link.next_event(10.0)]
        t1 = time.monotonic()
        c.close()
    assert isinstance(evs[0], ConnectionEvent) and isinstance(evs[1], SslObs)
    assert t0 <= evs[0].received <= evs[1].received <= t1  # type: ignore[union-attr]
