"""Rate-limited reports of bad input: the first of each kind at once, then a count.

A hostile or broken sender can produce thousands of bad inputs a second; logging each would bury
everything else (and cost more than the input). ``RateLimitedLog.report(kind, message)`` logs the
first ``burst`` reports of a kind in each ``every_s`` window with their message and suppresses the
rest; the next line of that kind says how many were suppressed. Counts per kind are kept for the
status line and tests.
"""

from __future__ import annotations

import dataclasses
import logging
import time
from collections.abc import Callable


@dataclasses.dataclass
class _Kind:
    window_start: float
    logged: int = 0
    suppressed: int = 0
    total: int = 0


class RateLimitedLog:
    def __init__(self, logger: logging.Logger, every_s: float = 5.0, burst: int = 1, level: int = logging.WARNING,
                 clock: Callable[[], float] = time.monotonic) -> None:
        if not every_s > 0 or burst < 1:
            raise ValueError(f"RateLimitedLog: every_s = {every_s!r} must be > 0 and burst = {burst!r} >= 1")
        self.logger = logger
        self.every_s = every_s
        self.burst = burst
        self.level = level
        self._clock = clock
        self._kinds: dict[str, _Kind] = {}

    def report(self, kind: str, message: str, *args: object, level: int | None = None, exc_info: bool = False) -> bool:
        """Count one bad input of ``kind``; log ``message % args`` (with the traceback being handled
        when ``exc_info``) unless rate-limited. Returns whether it was logged."""
        now = self._clock()
        k = self._kinds.get(kind)
        if k is None:
            k = self._kinds[kind] = _Kind(now)
        k.total += 1
        if now - k.window_start >= self.every_s:
            k.window_start, k.logged = now, 0
        if k.logged >= self.burst:
            k.suppressed += 1
            return False
        k.logged += 1
        if k.suppressed:
            message += f" ({k.suppressed} more of this kind since the last report)"
            k.suppressed = 0
        elif k.total == 1:
            message += " (first of this kind; at most %d a %.0f s are reported)" % (self.burst, self.every_s)
        self.logger.log(self.level if level is None else level, message, *args, exc_info=exc_info)
        return True

    def count(self, kind: str) -> int:
        k = self._kinds.get(kind)
        return k.total if k else 0

    @property
    def counts(self) -> dict[str, int]:
        return {name: k.total for name, k in self._kinds.items()}
