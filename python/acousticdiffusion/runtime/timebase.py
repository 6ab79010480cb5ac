"""One time base for ODAS messages and odometry: ODAS time, continuous across ODAS restarts.

ODAS stamps every hop (``timeStamp``, t = timeStamp * hop / fs); odometry arrives with the robot's
clock, which ODAS knows nothing of. ``TimeBase`` keeps ODAS time as the reference: ``now(wall)`` is
the time of the newest ODAS message plus the wall time since it arrived (drift-free, re-anchored at
every message), so an odometry sample is stamped with the ODAS time at which it arrived. When an
ODAS stream restarts (its timeStamps go back), that stream is offset so its time continues from
``now`` instead of jumping back; a stream that reconnects without restarting keeps its stamps.
"""

from __future__ import annotations

import logging
import math

log = logging.getLogger(__name__)


class TimeBase:
    def __init__(self, hop_size: int = 128, sample_rate: float = 16000.0) -> None:
        self.hop_s = hop_size / sample_rate
        self._offset: dict[str, int] = {}
        self._last_raw: dict[str, int] = {}
        self._last: dict[str, int] = {}
        self._anchor: tuple[float, float] | None = None  # (wall, ODAS time) of the newest message
        self._now = -math.inf
        self.restarts = 0

    def message(self, stream: str, raw_timestamp: int, wall: float) -> int:
        """The continuous timestamp of a message of ``stream`` that arrived at ``wall`` (seconds)."""
        raw = int(raw_timestamp)
        last_raw = self._last_raw.get(stream)
        if last_raw is not None and raw < last_raw:
            floor = self._last[stream] + 1
            now_ts = math.ceil(self.now(wall) / self.hop_s) if self._anchor is not None else floor
            self._offset[stream] = max(floor, now_ts) - raw
            self.restarts += 1
            log.warning("ODAS %s restarted (timeStamp %d after %d); continuing at %d", stream, raw, last_raw,
                        raw + self._offset[stream])
        ts = raw + self._offset.get(stream, 0)
        self._last_raw[stream] = raw
        self._last[stream] = ts
        t = ts * self.hop_s
        if self._anchor is None or t >= self._anchor[1]:
            self._anchor = (wall, t)
        return ts

    @property
    def anchored(self) -> bool:
        return self._anchor is not None

    def now(self, wall: float) -> float:
        """ODAS time at wall-clock ``wall``; never decreases. Raises before the first ODAS message."""
        if self._anchor is None:
            raise RuntimeError("no ODAS message yet: ODAS time is unknown")
        w0, t0 = self._anchor
        t = max(t0 + (wall - w0), self._now)
        self._now = t
        return t
