"""Pacing a replay at the recording's speed (for watching it live)."""

from __future__ import annotations

import numpy as np
import pytest
from acousticdiffusion.odas.observations import SstObs
from acousticdiffusion.runtime.core import Health
from acousticdiffusion.runtime.viz.pace import Pacer, input_time
from acousticdiffusion.windows.observations import OdomObs


def sst(ts: int) -> SstObs:
    z = np.zeros(1)
    return SstObs(ts, np.zeros(1, np.int64), z, z, z, np.zeros(1, bool))


def test_the_pacer_sleeps_until_each_input_is_due() -> None:
    now = [100.0]
    slept: list[float] = []

    def sleep(s: float) -> None:
        slept.append(s)
        now[0] += s

    pace = Pacer(2.0, 0.008, clock=lambda: now[0], sleep=sleep)
    pace(OdomObs(1.0, 0, 0, 0))  # the first input starts the clock
    pace(sst(250))  # t = 2.0 s: due 0.5 s later at speed 2
    pace(Health(False, "x"))  # no time: never waits
    now[0] += 3.0  # late: no sleep
    pace(OdomObs(2.5, 0, 0, 0))
    assert slept == [pytest.approx(0.5)]
    assert input_time(sst(10), 0.008) == pytest.approx(0.08) and input_time(Health(True), 0.008) is None


@pytest.mark.parametrize("speed", [0.0, -1.0, float("nan")])
def test_a_speed_that_is_not_positive_is_refused(speed: float) -> None:
    with pytest.raises(ValueError, match="--speed"):
        Pacer(speed, 0.008)
