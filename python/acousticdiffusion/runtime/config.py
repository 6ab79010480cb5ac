"""The runtime's configuration: the shipped ``robot.toml``, one table per part (every key optional).

``[runtime]`` models, threads, replanning and staleness limits, the run log; ``[odometry]`` where
odometry comes from; ``[publish]`` where paths go; ``[odas_listener]`` the ports ODAS connects to;
``[odas]`` the array extrinsic and flag thresholds; ``[windows]`` the belief field of the window.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

from acousticdiffusion.odas.link_config import ListenerSettings, OdasConfig
from acousticdiffusion.tomlconfig import ConfigError, load_tables
from acousticdiffusion.windows.builder import WindowConfig

TRANSPORTS = ("udp", "tcp", "ros2")


def _positive(table: str, obj: object, *names: str) -> None:
    for name in names:
        v = getattr(obj, name)
        if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
            raise ConfigError(f"[{table}] `{name}` = {v!r}: must be a finite number > 0")


@dataclasses.dataclass(frozen=True)
class LoopConfig:
    """TOML ``[runtime]``."""

    policy: str = "policy"
    """Exported policy folder (``acousticdiffusion export``), relative to the current directory, or the
    name of a shipped model (``policy``, ``policy-eps``; see ``acousticdiffusion.resources``)."""
    recognizer: str = ""
    """Recognizer checkpoint folder; empty: ``$AD_RECOGNIZER_CHECKPOINT`` or the shipped embedded one."""
    policy_threads: int = 2
    recognizer_threads: int = 1
    replan_period_s: float = 0.65
    """The paper requests replanning at about 1.5 Hz."""
    replan_on_new_target: bool = True
    """Replan at the next tick (not waiting for the period) when the preferred ATTRACT track changes to
    another track, e.g. when a caller is first recognized as distressed; at most every ``min_replan_s``."""
    min_replan_s: float = 0.3
    recognizer_hop_s: float = 0.5
    """Each active track is recognized every this many seconds of its audio, off the tick thread."""
    align: bool = True
    """Post-sampling heading alignment onto the nearest eligible ODAS bearing."""
    inherit_within_deg: float = 20.0
    """A new ODAS track this close (odom frame) to one that ended with a recognition inherits it."""
    inherit_for_s: float = 3.0
    """... if that track ended at most this long ago (0 disables track continuity)."""
    seed: int = 0
    """Seed of the sampling noise (plan n uses [seed, n]: replays draw the same noise)."""
    odom_stale_s: float = 0.3
    """Hold when no odometry arrived for this long."""
    odas_stale_s: float = 0.5
    """Hold when no ODAS message arrived for this long."""
    log_dir: str = "runs/runtime"
    """Each run writes a folder here (inputs, paths, latency); empty: no run log."""
    status_every_s: float = 5.0

    def __post_init__(self) -> None:
        for name in ("inherit_within_deg", "inherit_for_s"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise ConfigError(f"[runtime] `{name}` = {v!r}: must be a finite number >= 0")
        _positive("runtime", self, "policy_threads", "recognizer_threads", "replan_period_s", "min_replan_s",
                  "recognizer_hop_s", "odom_stale_s", "odas_stale_s", "status_every_s")
        if self.min_replan_s > self.replan_period_s:
            raise ConfigError(f"[runtime] `min_replan_s` = {self.min_replan_s!r}: must not exceed "
                              f"`replan_period_s` = {self.replan_period_s!r}")


@dataclasses.dataclass(frozen=True)
class OdometryConfig:
    """TOML ``[odometry]``: JSON lines ``{"x": m, "y": m, "yaw": rad}`` (odom frame) over UDP or TCP,
    or nav_msgs/Odometry over ROS 2."""

    transport: str = "udp"
    host: str = "127.0.0.1"
    port: int = 9100
    """UDP: the port datagrams are sent to; TCP: the port the runtime listens on (0: any free port)."""
    topic: str = "/odom"

    def __post_init__(self) -> None:
        if self.transport not in TRANSPORTS:
            raise ConfigError(f"[odometry] `transport` = {self.transport!r}: must be one of {TRANSPORTS}")
        if not 0 <= self.port <= 65535:
            raise ConfigError(f"[odometry] `port` = {self.port}: must be in 0..65535")


@dataclasses.dataclass(frozen=True)
class PublishConfig:
    """TOML ``[publish]``: JSON lines of paths (robot frame) over UDP (sent to host:port) or TCP (the
    runtime listens; every connected client gets every line), or nav_msgs/Path over ROS 2."""

    transport: str = "udp"
    host: str = "127.0.0.1"
    port: int = 9101
    topic: str = "/acousticdiffusion/path"
    frame_id: str = "base_link"

    def __post_init__(self) -> None:
        if self.transport not in TRANSPORTS:
            raise ConfigError(f"[publish] `transport` = {self.transport!r}: must be one of {TRANSPORTS}")
        if not 0 <= self.port <= 65535:
            raise ConfigError(f"[publish] `port` = {self.port}: must be in 0..65535")


@dataclasses.dataclass(frozen=True)
class RuntimeConfig:
    runtime: LoopConfig = LoopConfig()
    odometry: OdometryConfig = OdometryConfig()
    publish: PublishConfig = PublishConfig()
    odas_listener: ListenerSettings = ListenerSettings()
    odas: OdasConfig = OdasConfig()
    windows: WindowConfig = WindowConfig()

    @classmethod
    def from_toml(cls, path: str | Path) -> RuntimeConfig:
        return load_tables(cls, path)
