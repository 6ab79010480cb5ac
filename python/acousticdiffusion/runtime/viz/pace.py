"""Replay at the speed of the recording, for watching it live: ``Pacer(speed, hop_s)`` is the
``on_input`` of ``run_inputs`` and sleeps until each input's ODAS time (divided by ``speed``) has
passed since the first one."""

from __future__ import annotations

import time
from collections.abc import Callable

from acousticdiffusion.odas.observations import SslObs, SstObs
from acousticdiffusion.windows.observations import OdomObs, RecognitionObs


def input_time(obs: object, hop_s: float) -> float | None:
    """The ODAS time of an input in seconds (None for health and resets, which have none)."""
    if isinstance(obs, (SslObs, SstObs)):
        return obs.timestamp * hop_s
    if isinstance(obs, (OdomObs, RecognitionObs)):
        return obs.t
    return None


class Pacer:
    def __init__(self, speed: float, hop_s: float, clock: Callable[[], float] = time.monotonic,
                 sleep: Callable[[float], None] = time.sleep) -> None:
        if not speed > 0:
            raise ValueError(f"--speed {speed!r}: must be > 0")
        self.speed, self.hop_s = speed, hop_s
        self._clock, self._sleep = clock, sleep
        self._start: tuple[float, float] | None = None  # (wall, ODAS time) of the first input

    def __call__(self, obs: object) -> None:
        t = input_time(obs, self.hop_s)
        if t is None:
            return
        now = self._clock()
        if self._start is None:
            self._start = (now, t)
            return
        wait = self._start[0] + (t - self._start[1]) / self.speed - now
        if wait > 0:
            self._sleep(wait)
