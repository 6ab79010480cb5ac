"""Listener + emulator over loopback TCP: the emulator connects exactly as ODAS does."""

from __future__ import annotations

import threading
import time
from collections.abc import Callable

import pytest

from acousticdiffusion import cli
from acousticdiffusion.odas import (
    AudioEvent,
    ConnectionEvent,
    ErrorEvent,
    ListenerSettings,
    OdasLink,
    SslObs,
    SstObs,
    default_captures_dir,
)
from acousticdiffusion.odas.emulate import EmulatorSettings, ReplayCapture, emulate, split_messages

SCENE = default_captures_dir() / "caller_vs_speaker"
EPHEMERAL = ListenerSettings(ssl_port=0, sst_port=0, separated_port=0, postfiltered_port=-1, join_window=4096)


def emulator_for(link: OdasLink, **kw: object) -> EmulatorSettings:
    p = link.ports()
    return EmulatorSettings(ssl_port=p["ssl"] or -1, sst_port=p["sst"] or -1, separated_port=p["separated"] or -1, **kw)  # type: ignore[arg-type]


def drain(link: OdasLink, done: Callable[[list[object]], bool], timeout: float = 30.0) -> list[object]:
    out: list[object] = []
    t0 = time.monotonic()
    while not done(out):
        assert time.monotonic() - t0 < timeout, f"timed out with {len(out)} events"
        ev = link.next_event(0.1)
        if ev is not None:
            out.append(ev)
    return out


def test_split_messages_is_byte_exact() -> None:
    data = (SCENE / "sst.json").read_bytes()
    msgs = split_messages(data)
    assert len(msgs) == 1501 and b"".join(msgs) == data
    assert all(m.startswith(b"{") and m.endswith(b"}\n") for m in msgs)


def test_every_message_once_in_order_across_a_reconnect() -> None:
    capture = ReplayCapture.load(SCENE)
    assert capture.hops == 1501
    with OdasLink(EPHEMERAL) as link:
        settings = emulator_for(link, speed=0.0, reconnect_at=(700,))
        result: dict[str, object] = {}
        th = threading.Thread(target=lambda: result.update(report=emulate(capture, settings)))
        th.start()

        def complete(evs: list[object]) -> bool:
            return (sum(isinstance(e, SstObs) for e in evs) == 1501 and sum(isinstance(e, SslObs) for e in evs) == 1501
                    and sum(isinstance(e, AudioEvent) for e in evs) == 1501)

        events = drain(link, complete)
        th.join(10)
        assert result["report"].connections == 2  # type: ignore[attr-defined]
        assert [e.timestamp for e in events if isinstance(e, SstObs)] == list(range(1, 1502))
        assert [e.timestamp for e in events if isinstance(e, SslObs)] == list(range(1, 1502))
        assert not [e for e in events if isinstance(e, ErrorEvent)]
        ups = [e for e in events if isinstance(e, ConnectionEvent) and e.connected]
        assert sorted((e.stream, e.connection) for e in ups) == [(s, c) for s in ("separated", "ssl", "sst") for c in (1, 2)]
        # The audio of the first connection carries the slot ids of its own hop.
        sst = {e.timestamp: e.ids.tolist() for e in events if isinstance(e, SstObs)}
        audio = [e for e in events if isinstance(e, AudioEvent)]
        assert [a.timestamp for a in audio[:700]] == list(range(1, 701))
        assert all(a.track_ids is not None and a.track_ids.tolist() == sst[a.timestamp] for a in audio[:700])
        # After the reconnect the audio hop count starts over while SST goes on: those hops cannot
        # be matched, and they come unmatched rather than with another hop's ids.
        assert [a.timestamp for a in audio[700:]] == list(range(1, 802))
        assert all(a.track_ids is None for a in audio[700:])
        a = next(a for a in audio[:700] if a.track_ids is not None and 7 in a.track_ids.tolist())
        assert a.track(7) is not None and a.track(7).shape == (128,)  # type: ignore[union-attr]
        status = {s.stream: s for s in link.status()}
        assert status["sst"].connections == 2 and status["sst"].messages == 1501
        assert status["postfiltered"].port == 0
        # The emulator closed its sockets; the listener is still up and reports it.
        drain(link, lambda evs: not any(s.connected for s in link.status()), timeout=5)


def test_real_time_pacing() -> None:
    capture = ReplayCapture.load(SCENE)
    with OdasLink(EPHEMERAL) as link:
        t0 = time.monotonic()
        report = emulate(capture, emulator_for(link, speed=1.0, max_hops=50))
        elapsed = time.monotonic() - t0
        assert report.hops == 50
        assert 49 * 0.008 * 0.9 <= elapsed < 2.0
        events = drain(link, lambda evs: sum(isinstance(e, SstObs) for e in evs) == 50)
        assert [e.timestamp for e in events if isinstance(e, SstObs)][-1] == 50


def test_emulator_fails_like_odas_when_nobody_listens() -> None:
    with OdasLink(EPHEMERAL) as link:
        port = link.ports()["sst"]
    assert port
    with pytest.raises(ConnectionRefusedError):
        emulate(ReplayCapture.load(SCENE), EmulatorSettings(ssl_port=-1, separated_port=-1, sst_port=port))


def test_waiting_for_events_does_not_hold_the_gil() -> None:
    ticks = 0
    stop = threading.Event()

    def spin() -> None:
        nonlocal ticks
        while not stop.is_set():
            ticks += 1
            time.sleep(0.001)

    with OdasLink(EPHEMERAL) as link:
        th = threading.Thread(target=spin)
        th.start()
        assert link.next_event(0.5) is None
        stop.set()
        th.join()
    assert ticks > 50


def test_cli_odas_emulate() -> None:
    with OdasLink(EPHEMERAL) as link:
        p = link.ports()
        rc = cli.main(["odas-emulate", str(SCENE), "--speed", "0", "--max-hops", "20", "--ssl-port", str(p["ssl"]),
                       "--sst-port", str(p["sst"]), "--separated-port", str(p["separated"])])
        assert rc == 0
        events = drain(link, lambda evs: sum(isinstance(e, AudioEvent) for e in evs) == 20)
        assert [e.timestamp for e in events if isinstance(e, SstObs)] == list(range(1, 21))
    assert cli.main(["odas-emulate", str(SCENE), "--sst-port", str(p["sst"]), "--ssl-port", "-1",
                     "--separated-port", "-1"]) == 1  # nobody listens any more
