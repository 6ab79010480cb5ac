"""The runtime's online path: raw ODAS bytes (or link events) in, ticks applied, windows on demand.

``OnlineWindows`` owns one incremental ODAS parser per JSON stream, the ``OnlineAssembler`` and a
``WindowBuilder``. Feed bytes as they arrive (any chunking), or typed events from ``OdasLink``;
odometry and recognitions are pushed as they come. The dataset builds its windows with the batch
path (``assemble_batch`` over ``parse_odas``); the parity test checks both give equal windows.
"""

from __future__ import annotations

import logging
from typing import Any

from acousticdiffusion import _core
from acousticdiffusion.odas.link_config import OdasConfig
from acousticdiffusion.windows.assembler import OnlineAssembler, TickClock, TickObs
from acousticdiffusion.windows.builder import WindowBuilder, WindowConfig, WindowInputs
from acousticdiffusion.windows.observations import OdomObs, RecognitionObs, SslObs, SstObs, ssl_from_event, sst_from_event

log = logging.getLogger(__name__)


class OnlineWindows:
    def __init__(self, config: WindowConfig, odas: OdasConfig, speech_threshold: float, beta: float) -> None:
        self.odas = odas
        core = odas.core_dict()
        self._parsers = {"ssl": _core.OdasStreamParser("ssl", config=core), "sst": _core.OdasStreamParser("sst", config=core)}
        self.assembler = OnlineAssembler(TickClock(odas.hop_size, int(odas.sample_rate)))
        self.builder = WindowBuilder(config, speech_threshold, beta)
        self.errors: list[str] = []
        self.ticks_applied = 0

    def _apply(self, ticks: list[TickObs]) -> int:
        for t in ticks:
            self.builder.apply(t)
        self.ticks_applied += len(ticks)
        return len(ticks)

    def push_event(self, ev: Any) -> int:
        """A parser event dict or an ``SslEvent`` / ``SstEvent``; returns the ticks it closed."""
        kind = ev.get("type") if isinstance(ev, dict) else type(ev).__name__
        if kind in ("ssl", "SslEvent"):
            return self.push_ssl(ssl_from_event(ev))
        if kind in ("sst", "SstEvent"):
            return self.push_sst(sst_from_event(ev))
        if kind in ("error", "ErrorEvent"):
            msg = ev.get("message") if isinstance(ev, dict) else ev.message
            log.warning("ODAS parse error: %s", msg)
            self.errors.append(str(msg))
        return 0

    def push_ssl(self, m: SslObs) -> int:
        return self._apply(self.assembler.push_ssl(m))

    def push_sst(self, m: SstObs) -> int:
        return self._apply(self.assembler.push_sst(m))

    def feed(self, stream: str, data: bytes) -> int:
        """Raw bytes of the ``ssl`` or ``sst`` stream, any chunking."""
        if stream not in self._parsers:
            raise ValueError(f"stream must be 'ssl' or 'sst', got {stream!r}")
        return sum(self.push_event(ev) for ev in self._parsers[stream].feed(data))

    def push_odom(self, o: OdomObs) -> int:
        return self._apply(self.assembler.push_odom(o))

    def push_recognition(self, r: RecognitionObs) -> None:
        self.assembler.push_recognition(r)

    def finish(self) -> int:
        """End of the streams: flush the parsers and close every open tick."""
        n = 0
        for name in ("ssl", "sst"):
            n += sum(self.push_event(ev) for ev in self._parsers[name].finish())
        return n + self._apply(self.assembler.flush())

    def window(self) -> WindowInputs:
        return self.builder.window()
