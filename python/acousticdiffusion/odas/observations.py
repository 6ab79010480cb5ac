"""One observation type per ODAS JSON stream: ``SslObs`` (one SSL message) and ``SstObs`` (one SST
message), the shape every later stage takes (windows, runtime core, run log, dataset).

Both are built the same way from either source of ODAS data: ``from_event`` takes an event of the
compiled parser or listener (``OdasStreamParser.feed``, ``OdasLink``), ``from_arrays`` one row of
``SslArrays`` / ``SstArrays`` (a capture read whole, or ``parse_stream``). Bearings are base (= robot)
frame radians derived by the Rust parser with the configured array extrinsic, and ``accepted`` is
the parser's flag (``odas::accepted`` in crates/odas: active and not near-vertical, an empty slot
never): nothing here applies that rule again.

``received`` is transport metadata, not part of the observation: when the live listener queued the
message (``time.monotonic()``, NaN offline). It takes no part in equality and is not written to the
run log, so a replayed input equals the logged one.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

if TYPE_CHECKING:
    from acousticdiffusion.odas.captures import SslArrays, SstArrays

F64 = npt.NDArray[np.float64]


def _received() -> Any:
    return dataclasses.field(default=math.nan, compare=False, metadata={"logged": False})


@dataclasses.dataclass(frozen=True)
class SslObs:
    """One SSL message: P potentials."""

    timestamp: int  # ODAS hop index (timeStamp)
    azimuth: F64  # (P,) base frame, radians
    elevation: F64
    energy: F64
    accepted: npt.NDArray[np.bool_]
    received: float = _received()  # time.monotonic() when the listener queued it (NaN offline)

    @classmethod
    def from_event(cls, ev: Mapping[str, Any]) -> SslObs:
        """From the compiled parser's / listener's SSL event dict."""
        return cls(int(ev["timestamp"]), np.asarray(ev["azimuth"], dtype=np.float64),
                   np.asarray(ev["elevation"], dtype=np.float64),
                   np.asarray(ev["pots"], dtype=np.float64)[:, 3].copy(), np.asarray(ev["accepted"], dtype=bool),
                   float(ev.get("received", math.nan)))

    @classmethod
    def from_arrays(cls, a: SslArrays, i: int) -> SslObs:
        """Message ``i`` of whole-stream arrays (its ``count`` potentials, padding dropped)."""
        c = int(a.count[i])
        return cls(int(a.timestamp[i]), a.azimuth[i, :c].astype(np.float64), a.elevation[i, :c].astype(np.float64),
                   a.pots[i, :c, 3].astype(np.float64), a.accepted[i, :c].copy())


@dataclasses.dataclass(frozen=True)
class SstObs:
    """One SST message: S slots; an empty slot has id 0 and is never accepted."""

    timestamp: int
    ids: npt.NDArray[np.int64]  # (S,) 0 = empty slot
    azimuth: F64  # (S,) base frame, radians; NaN for empty slots
    elevation: F64
    activity: F64
    accepted: npt.NDArray[np.bool_]
    received: float = _received()

    @classmethod
    def from_event(cls, ev: Mapping[str, Any]) -> SstObs:
        """From the compiled parser's / listener's SST event dict."""
        return cls(int(ev["timestamp"]), np.asarray(ev["id"], dtype=np.int64), np.asarray(ev["azimuth"], dtype=np.float64),
                   np.asarray(ev["elevation"], dtype=np.float64), np.asarray(ev["activity"], dtype=np.float64),
                   np.asarray(ev["accepted"], dtype=bool), float(ev.get("received", math.nan)))

    @classmethod
    def from_arrays(cls, a: SstArrays, i: int) -> SstObs:
        """Message ``i`` of whole-stream arrays (its ``count`` slots)."""
        c = int(a.count[i])
        return cls(int(a.timestamp[i]), a.id[i, :c].copy(), a.azimuth[i, :c].copy(), a.elevation[i, :c].copy(),
                   a.activity[i, :c].copy(), a.accepted[i, :c].copy())
