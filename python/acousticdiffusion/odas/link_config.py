"""Configuration of the ODAS link: time base, array extrinsic, flag thresholds, listener ports.

Both are flat frozen dataclasses, loadable from a TOML table with ``from_toml`` (unknown keys and
wrong types are errors). Angles are radians.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

from acousticdiffusion import _core, tomlconfig


def _checked(table: str, check: Callable[[], object]) -> None:
    """Run the compiled core's validation; its error (naming the field and value) as a ConfigError."""
    try:
        check()
    except _core.OdasConfigError as exc:
        raise tomlconfig.ConfigError(f"[{table}] {exc}") from None
    except (TypeError, OverflowError) as exc:
        raise tomlconfig.ConfigError(f"[{table}] a value has the wrong type or range: {exc}") from None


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
    max_timestamp_jump_s: float = 60.0
    """The listener drops a message whose timeStamp is more than this far ahead of the last one of
    its stream (ODAS stamps every hop in turn; a restart goes back near 1, which always passes)."""

    def __post_init__(self) -> None:
        _checked("odas", lambda: _core.check_odas_config(self.core_dict()))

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
            "max_timestamp_jump_s": self.max_timestamp_jump_s,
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
    takeover_idle_s: float = 0.2
    """A waiting connection that sends takes a stream from one that delivered nothing for this long
    (docs/odas.md: connection policy)."""

    def __post_init__(self) -> None:
        for key in ("ssl_port", "sst_port", "separated_port", "postfiltered_port"):
            v = getattr(self, key)
            if isinstance(v, bool) or not isinstance(v, int) or not -1 <= v <= 65535:
                raise tomlconfig.ConfigError(f"[odas_listener] `{key}` = {v!r}: must be -1 (disabled), 0 (any free "
                                             "port) or a port in 1..65535")
        for key in ("channels", "sample_bits", "queue_capacity", "join_window"):
            v = getattr(self, key)
            if isinstance(v, bool) or not isinstance(v, int) or not 0 <= v < 1 << 32:
                raise tomlconfig.ConfigError(f"[odas_listener] `{key}` = {v!r}: must be a positive integer")
        _checked("odas_listener", self.core)

    def core(self, config: OdasConfig | None = None) -> _core.OdasListenerSettings:
        """The compiled listener's settings (validated; ``config`` gives hop size and message cap)."""
        return _core.OdasListenerSettings(
            host=self.host, ssl_port=self.port_or_none(self.ssl_port), sst_port=self.port_or_none(self.sst_port),
            separated_port=self.port_or_none(self.separated_port),
            postfiltered_port=self.port_or_none(self.postfiltered_port), channels=self.channels,
            sample_bits=self.sample_bits, queue_capacity=self.queue_capacity, join_window=self.join_window,
            takeover_idle_s=self.takeover_idle_s, config=(config or OdasConfig()).core_dict())

    @classmethod
    def from_toml(cls, path: str | Path, section: str = "odas_listener") -> ListenerSettings:
        return tomlconfig.load(cls, path, section)

    def port_or_none(self, port: int) -> int | None:
        """-1 (disabled) as None."""
        return None if port == -1 else port

