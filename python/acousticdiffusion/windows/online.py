"""The runtime's online path: raw ODAS bytes (or link events) in, ticks applied, windows on demand.

``OnlineWindows`` owns one incremental ODAS parser per JSON stream, the ``OnlineAssembler`` and a
``WindowBuilder``. Feed bytes as they arrive (any chunking), or typed events from ``OdasLink``;
odometry and recognitions are pushed as they come. The dataset builds its windows with the batch
path (``assemble_batch`` over ``parse_odas``); the parity test checks both give equal windows.
"""

from __future__ import annotations

import logging
from acousticdiffusion import _core
from acousticdiffusion.occupancy.grid import OccupancyGrid
from acousticdiffusion.odas.link_config import OdasConfig
from acousticdiffusion.odas.live import ErrorEvent, LinkEvent, to_event
from acousticdiffusion.windows.assembler import OdomHistory, OnlineAssembler, TickClock, TickObs
from acousticdiffusion.windows.builder import WindowBuilder, WindowConfig, WindowInputs
from acousticdiffusion.odas.observations import SslObs, SstObs
from acousticdiffusion.windows.observations import OdomObs, RecognitionObs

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
        self.last_tick: TickObs | None = None  # the newest applied tick

    def _apply(self, ticks: list[TickObs]) -> int:
        for t in ticks:
            self.builder.apply(t)
            self.last_tick = t
        self.ticks_applied += len(ticks)
        return len(ticks)

    def push_event(self, ev: LinkEvent) -> int:
        """A typed link event (``OdasLink``, or ``to_event`` of a parser event); returns the ticks it closed."""
        if isinstance(ev, SslObs):
            return self.push_ssl(ev)
        if isinstance(ev, SstObs):
            return self.push_sst(ev)
        if isinstance(ev, ErrorEvent):
            log.warning("ODAS parse error: %s", ev.message)
            self.errors.append(ev.message)
        return 0

    def push_ssl(self, m: SslObs) -> int:
        return self._apply(self.assembler.push_ssl(m))

    def push_sst(self, m: SstObs) -> int:
        return self._apply(self.assembler.push_sst(m))

    def feed(self, stream: str, data: bytes) -> int:
        """Raw bytes of the ``ssl`` or ``sst`` stream, any chunking."""
        if stream not in self._parsers:
            raise ValueError(f"stream must be 'ssl' or 'sst', got {stream!r}")
        return sum(self.push_event(to_event(ev)) for ev in self._parsers[stream].feed(data))

    def push_odom(self, o: OdomObs) -> int:
        return self._apply(self.assembler.push_odom(o))

    def push_recognition(self, r: RecognitionObs) -> None:
        self.assembler.push_recognition(r)

    def finish(self) -> int:
        """End of the streams: flush the parsers and close every open tick."""
        n = 0
        for name in ("ssl", "sst"):
            n += sum(self.push_event(to_event(ev)) for ev in self._parsers[name].finish())
        return n + self._apply(self.assembler.flush())

    def forget_recognitions(self) -> None:
        """Drop every recognition (ODAS restarted: the track ids they belong to are no longer valid)."""
        self.assembler.forget_recognitions()

    @property
    def odom(self) -> OdomHistory:
        """The odometry received so far (pruned to what open ticks can still use)."""
        return self.assembler.odom

    @property
    def skipped_before_odom(self) -> int:
        """Ticks closed before the first odometry sample (no pose to place them at), skipped."""
        return self.assembler.skipped_before_odom

    @property
    def preferred_track(self) -> int | None:
        """The preferred ATTRACT track after the last applied tick (None: no caller)."""
        return self.builder.preferred_track

    @property
    def tick_time(self) -> float | None:
        """ODAS time of the last applied tick (None before the first)."""
        return self.builder.tick_time

    def window(self) -> WindowInputs:
        return self.builder.window()

    def set_occupancy(self, grid: OccupancyGrid | None) -> None:
        """The occupancy grid (odom frame) the next windows render; None: none, space is free."""
        self.builder.set_occupancy(grid)
