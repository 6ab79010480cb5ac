"""Configuration of the ODAS link: time base, array extrinsic, flag thresholds, listener ports.

Both are flat frozen dataclasses, loadable from a TOML table with ``from_toml`` (unknown keys and
wrong types are errors). Angles are radians.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Any

from acousticdiffusion import tomlconfig


@dataclasses.dataclass(frozen=True)
class OdasConfig:
    """How ODAS messages become times, base-frame bearings and flags (``odas::OdasConfig``)."""

    hop_size: int = 128
    """ODAS ``general.size.hopSize``: t = timeStamp * hop_size / sample_rate."""
    sample_rate: float = 16000.0
    """ODAS processing rate in Hz (``general.samplerate.mu``)."""
    max_message_bytes: int = 64 * 1024
    """A message longer than this is an error (bounded memory)."""
    array_translation: tuple[float, float, float] = (-0.25, 0.0, 0.30)
    """Array centre in base_link, metres (paper robot: 0.25 m behind, 0.30 m above)."""
    array_roll: float = 0.0
    array_pitch: float = 0.0
    array_yaw: float = math.pi
    """Array-to-base rotation, radians (paper robot: 180 deg in yaw)."""
    near_vertical_elevation: float = math.radians(70.0)
    """Base-frame elevation above which a direction is flagged near-vertical."""
    min_activity: float = 0.5
    """SST slots below this activity are flagged inactive."""
    min_energy: float = 0.15
    """SSL potentials below this energy are flagged inactive (idle noise peaks sit near 0.08)."""

    @classmethod
    def from_toml(cls, path: str | Path, section: str = "odas") -> OdasConfig:
        return tomlconfig.load(cls, path, section)

    def core_dict(self) -> dict[str, Any]:
        """The keyword dict the compiled core takes (``config=``)."""
        tx, ty, tz = self.array_translation
        return {
            "hop_size": self.hop_size,
            "sample_rate": self.sample_rate,
            "max_message_bytes": self.max_message_bytes,
            "extrinsic": (tx, ty, tz, self.array_roll, self.array_pitch, self.array_yaw),
            "near_vertical_elevation": self.near_vertical_elevation,
            "min_activity": self.min_activity,
            "min_energy": self.min_energy,
        }

    def time_of(self, timestamp: int) -> float:
        return timestamp * self.hop_size / self.sample_rate


ARRAY_FRAME = OdasConfig(array_translation=(0.0, 0.0, 0.0), array_yaw=0.0)
"""Identity extrinsic: bearings in the ODAS array frame."""


@dataclasses.dataclass(frozen=True)
class ListenerSettings:
    """Where the listener waits for ODAS. A port of -1 disables a stream, 0 picks a free one."""

    host: str = "127.0.0.1"
    ssl_port: int = 9001
    sst_port: int = 9000
    separated_port: int = 10000
    postfiltered_port: int = 10010
    channels: int = 4
    """Channels of the audio streams (= SST slots, ``sst.N_inactive`` entries)."""
    sample_bits: int = 16
    """16 or 32 (the ``nBits`` of ODAS's separated/postfiltered sinks)."""
    queue_capacity: int = 8192
    join_window: int = 1024

    @classmethod
    def from_toml(cls, path: str | Path, section: str = "odas_listener") -> ListenerSettings:
        return tomlconfig.load(cls, path, section)

    def port_or_none(self, port: int) -> int | None:
        return None if port < 0 else port
