"""Time-stamped inputs of the window builder, and their construction from ODAS parser output.

Bearings are base (= robot) frame radians as the ODAS parser derives them with the configured
array extrinsic; ``accepted`` applies the parser's flags: not inactive (SSL energy / SST activity
below threshold, empty slot) and not near-vertical.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
import numpy.typing as npt

F64 = npt.NDArray[np.float64]


@dataclasses.dataclass(frozen=True)
class SslObs:
    timestamp: int
    azimuth: F64  # (P,)
    elevation: F64
    energy: F64
    accepted: npt.NDArray[np.bool_]


@dataclasses.dataclass(frozen=True)
class SstObs:
    timestamp: int
    ids: npt.NDArray[np.int64]  # (S,) 0 = empty slot
    azimuth: F64
    elevation: F64
    activity: F64
    accepted: npt.NDArray[np.bool_]


@dataclasses.dataclass(frozen=True)
class OdomObs:
    t: float  # seconds on the ODAS time base
    x: float
    y: float
    yaw: float


@dataclasses.dataclass(frozen=True)
class RecognitionObs:
    """A recognizer result for one track, usable from time ``t`` on."""

    t: float
    track_id: int
    speech_logit: float
    distress_prob: float
    latent: npt.NDArray[np.float32]  # (128,)


def ssl_from_event(ev: Any) -> SslObs:
    """From a parser/link SSL event (dict from ``OdasStreamParser.feed`` or an ``SslEvent``)."""
    g = ev.get if isinstance(ev, dict) else lambda k: getattr(ev, k)
    pots = np.asarray(g("pots"), dtype=np.float64)
    acc = ~(np.asarray(g("inactive"), dtype=bool) | np.asarray(g("near_vertical"), dtype=bool))
    return SslObs(int(g("timestamp")), np.asarray(g("azimuth"), dtype=np.float64), np.asarray(g("elevation"), dtype=np.float64),
                  pots[:, 3].copy(), acc)


def sst_from_event(ev: Any) -> SstObs:
    g = ev.get if isinstance(ev, dict) else lambda k: getattr(ev, k)
    ids = np.asarray(g("id"), dtype=np.int64)
    acc = ~(np.asarray(g("inactive"), dtype=bool) | np.asarray(g("near_vertical"), dtype=bool)) & (ids != 0)
    return SstObs(int(g("timestamp")), ids, np.asarray(g("azimuth"), dtype=np.float64), np.asarray(g("elevation"), dtype=np.float64),
                  np.asarray(g("activity"), dtype=np.float64), acc)
