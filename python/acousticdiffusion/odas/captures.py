"""Read an ODAS capture folder (``ssl.json``, ``sst.json``, ``separated.raw``) into typed arrays."""

from __future__ import annotations

import dataclasses
import os
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from acousticdiffusion import _core
from acousticdiffusion.odas.link_config import OdasConfig
from acousticdiffusion.odas.observations import SslObs, SstObs
from acousticdiffusion.resources import source_checkout

F64 = npt.NDArray[np.float64]
I64 = npt.NDArray[np.int64]
B = npt.NDArray[np.bool_]


@dataclasses.dataclass(frozen=True)
class SslArrays:
    """N SSL messages with P potentials each (NaN-padded when P varies)."""

    timestamp: I64  # (N,) ODAS hop index
    t: F64  # (N,) seconds = timestamp * hop / fs
    count: I64  # (N,) potentials in each message
    pots: F64  # (N, P, 4): x, y, z (array frame), E
    azimuth: F64  # (N, P) base frame, radians
    elevation: F64  # (N, P)
    near_vertical: B  # (N, P)
    inactive: B  # (N, P) E below min_energy
    accepted: B  # (N, P) evidence for the field: the parser's flag (odas::accepted)

    def __len__(self) -> int:
        return int(self.timestamp.shape[0])

    def obs(self, i: int) -> SslObs:
        """Message ``i`` as the stream's one observation type."""
        return SslObs.from_arrays(self, i)


@dataclasses.dataclass(frozen=True)
class SstArrays:
    """N SST messages with S slots each; an empty slot has id 0 and NaN bearings."""

    timestamp: I64  # (N,)
    t: F64  # (N,)
    count: I64  # (N,)
    id: I64  # (N, S) run-wide track id, 0 = empty slot
    tag_code: I64  # (N, S) index into tag_names
    tag_names: list[str]  # the distinct tags, "" (empty slot) first; live tracks say "dynamic"
    xyz: F64  # (N, S, 3) array frame
    activity: F64  # (N, S)
    azimuth: F64  # (N, S) base frame, radians
    elevation: F64  # (N, S)
    near_vertical: B  # (N, S)
    inactive: B  # (N, S) empty or activity below min_activity
    accepted: B  # (N, S) evidence for the field: the parser's flag (odas::accepted)

    def __len__(self) -> int:
        return int(self.timestamp.shape[0])

    def obs(self, i: int) -> SstObs:
        """Message ``i`` as the stream's one observation type."""
        return SstObs.from_arrays(self, i)

    def tag(self, i: int, k: int) -> str:
        """The tag of slot ``k`` in message ``i``."""
        return self.tag_names[int(self.tag_code[i, k])]

    def track_ids(self) -> list[int]:
        """Every track id seen, sorted."""
        return sorted(int(i) for i in np.unique(self.id) if i != 0)


@dataclasses.dataclass(frozen=True)
class SeparatedAudio:
    """Separated audio: hop h pairs with timeStamp h + 1; channel k is SST slot k."""

    samples: npt.NDArray[np.float32]  # (H, C, hop) in [-1, 1)
    track_ids: I64  # (H, C) track id of each channel in each hop, 0 = empty slot
    timestamp: I64  # (H,)

    @property
    def frames(self) -> int:
        return int(self.samples.shape[0] * self.samples.shape[2])

    def channel(self, k: int) -> npt.NDArray[np.float32]:
        """One channel (slot) as a continuous signal."""
        return self.samples[:, k, :].reshape(-1)

    def track(self, track_id: int) -> tuple[I64, npt.NDArray[np.float32]]:
        """The audio of one track, following it across slots: (timestamps, samples (H', hop))."""
        if track_id == 0:
            raise ValueError("track id 0 is an empty slot, not a track")
        hop_idx, ch = np.nonzero(self.track_ids == track_id)
        return self.timestamp[hop_idx], self.samples[hop_idx, ch, :]


@dataclasses.dataclass(frozen=True)
class CaptureError:
    file: str
    offset: int | None
    message: str


@dataclasses.dataclass(frozen=True)
class Capture:
    ssl: SslArrays | None
    sst: SstArrays | None
    audio: SeparatedAudio | None
    errors: list[CaptureError]


def _build(cls: type[Any], d: dict[str, Any] | None) -> Any:
    return None if d is None else cls(**d)


def read_capture(
    path: str | os.PathLike[str],
    config: OdasConfig | None = None,
    *,
    channels: int | None = None,
    sample_bits: int = 16,
) -> Capture:
    """Read a capture folder; malformed content is listed in ``errors``, not raised.

    Raises ``acousticdiffusion._core.OdasError`` when the folder has none of the files or the
    config is invalid. ``channels`` defaults to the number of SST slots.
    """
    cfg = config or OdasConfig()
    raw = _core.read_odas_capture(str(path), channels=channels, sample_bits=sample_bits, config=cfg.core_dict())
    return Capture(
        ssl=_build(SslArrays, raw["ssl"]),
        sst=_build(SstArrays, raw["sst"]),
        audio=_build(SeparatedAudio, raw["audio"]),
        errors=[CaptureError(f, o, m) for f, o, m in raw["errors"]],
    )


@dataclasses.dataclass(frozen=True)
class ParsedStream:
    """A whole byte buffer of one JSON stream, parsed: its messages and the malformed parts."""

    messages: SslArrays | SstArrays
    errors: list[tuple[int | None, str]]  # (byte offset, message)


def parse_stream(data: bytes, kind: str, config: OdasConfig | None = None) -> ParsedStream:
    """Parse a whole ``ssl`` or ``sst`` byte stream (the batch twin of ``OdasStreamParser``) into the
    same arrays as ``read_capture``. Raises ``OdasConfigError`` for a bad ``kind`` or config."""
    cfg = config or OdasConfig()
    raw = _core.parse_odas(data, kind, config=cfg.core_dict())
    cls = SslArrays if kind == "ssl" else SstArrays
    return ParsedStream(cls(**raw["messages"]), [(o, m) for o, m in raw["errors"]])


def default_captures_dir() -> Path:
    """``$AD_ODAS_CAPTURES``, else, in a source checkout, ``<repo>/../shared/odas-captures`` (the real
    ODAS captures). An installed package has no such folder: FileNotFoundError saying what to set."""
    env = os.environ.get("AD_ODAS_CAPTURES")
    if env:
        return Path(env)
    repo = source_checkout()
    if repo is None:
        raise FileNotFoundError("no ODAS captures folder: set AD_ODAS_CAPTURES to the folder holding the named "
                                "captures, or give a capture folder's path")
    return repo.parent / "shared" / "odas-captures"


def resolve_capture(name_or_path: str | os.PathLike[str]) -> Path:
    """A capture folder from a path, or from a scene name under ``default_captures_dir()``."""
    p = Path(name_or_path)
    if p.is_dir():
        return p
    q = default_captures_dir() / p
    if q.is_dir():
        return q
    raise FileNotFoundError(f"no capture folder {str(name_or_path)!r} (nor {q})")
