"""The runtime's configuration: the shipped ``robot.toml``, one table per part (every key optional).

``[runtime]`` models, threads, replanning and staleness limits, the run log; ``[odometry]`` where
odometry comes from; ``[publish]`` where paths go; ``[odas_listener]`` the ports ODAS connects to;
``[odas]`` the array extrinsic and flag thresholds; ``[windows]`` the belief field of the window;
``[obstacles]`` the local occupancy grid; ``[candidates]`` how a path is chosen among sampled ones.
"""

from __future__ import annotations

import dataclasses
import errno
import socket
from pathlib import Path

from acousticdiffusion import _core
from acousticdiffusion.odas.link_config import ListenerSettings, OdasConfig
from acousticdiffusion.policy.sampler import SamplerSpec
from acousticdiffusion.runtime.candidates import CandidateConfig
from acousticdiffusion.tomlconfig import ConfigError, check_int, check_numbers, load_tables
from acousticdiffusion.windows.builder import WindowConfig

TRANSPORTS = ("udp", "tcp", "ros2")


def check_host(table: str, host: str) -> None:
    """An IP address or a host name, checked without a lookup (the ODAS listener's rule)."""
    try:
        _core.check_host(host)
    except _core.OdasConfigError as exc:
        raise ConfigError(f"[{table}] {exc}") from None


def check_port(table: str, key: str, port: object, disable: bool = False) -> None:
    lo = -1 if disable else 0
    if isinstance(port, bool) or not isinstance(port, int) or not lo <= port <= 65535:
        also = ", -1 disables the stream" if disable else ""
        raise ConfigError(f"[{table}] `{key}` = {port!r}: must be an integer in 0..65535 (0: any free port{also})")


def bind_error(table: str, host: str, port: int, exc: OSError) -> ConfigError:
    """A socket that cannot be bound, as a config error naming the key and value to change."""
    if isinstance(exc, socket.gaierror) or exc.errno == errno.EADDRNOTAVAIL:
        return ConfigError(f"[{table}] `host` = {host!r}: cannot listen there ({exc.strerror or exc})")
    return ConfigError(f"[{table}] `port` = {port}: cannot listen on {host}:{port} ({exc.strerror or exc})")


def listen_socket(table: str, transport: str, host: str, port: int, backlog: int) -> socket.socket:
    """A bound input socket (UDP, or a listening TCP one), 0.1 s timeout; a port or host that cannot be
    bound is a ``ConfigError`` naming the table's key."""
    kind = socket.SOCK_DGRAM if transport == "udp" else socket.SOCK_STREAM
    sock = socket.socket(socket.AF_INET, kind)
    if transport == "tcp":  # (for UDP it would let a second runtime share the port silently)
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    try:
        sock.bind((host, port))
    except OSError as exc:
        sock.close()
        raise bind_error(table, host, port, exc) from None
    sock.settimeout(0.1)
    if transport == "tcp":
        sock.listen(backlog)
    return sock


@dataclasses.dataclass(frozen=True)
class LoopConfig:
    """TOML ``[runtime]``."""

    policy: str = "policy"
    """Exported policy folder (``acousticdiffusion export``), relative to the current directory, or the
    name of a shipped model (``policy``: the blind x0 model, the default; ``policy-occ``: the same recipe
    reading the ``[obstacles]`` grid, opt-in, docs/policy.md; ``policy-eps``; see
    ``acousticdiffusion.resources``). The default ``sampler`` needs a one-step student attached to it
    (``policy`` and ``policy-occ`` have one; ``policy-eps`` only runs ``ddimN``)."""
    sampler: str = "onestep"
    """How the policy draws its paths: ``onestep`` (the distilled one-step student attached to the policy,
    the default) or ``ddimN`` (N DDIM steps of the diffusion teacher; ``ddim16`` is the paper's sampler).
    docs/policy.md "Samplers"."""
    recognizer: str = "recognizer/embedded-odas3"
    """Recognizer checkpoint folder or shipped model name; empty: ``$AD_RECOGNIZER_CHECKPOINT`` or the
    synthesized-set fit (``recognizer/embedded``, the one the dataset and the policies' training use).
    The default is fitted on real ODAS-separated tracks and the emulator's (docs/recognizer.md)."""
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
    recognizer_first_s: float = 0.25
    """A track's first recognition after this much of its audio (0: after ``recognizer_hop_s``, as the
    later ones). Earlier than a hop it can only open the gate: read as non-speech it is reported but
    left out of the track's speech evidence (docs/recognizer.md)."""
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
        check_numbers("runtime", self, "inherit_within_deg", "inherit_for_s", "recognizer_first_s", strict=False)
        if self.recognizer_first_s > self.recognizer_hop_s:
            raise ConfigError(f"[runtime] `recognizer_first_s` = {self.recognizer_first_s!r}: must be at most "
                              f"`recognizer_hop_s` ({self.recognizer_hop_s}); 0 means one hop")
        check_numbers("runtime", self, "policy_threads", "recognizer_threads", "replan_period_s", "min_replan_s",
                  "recognizer_hop_s", "odom_stale_s", "odas_stale_s", "status_every_s")
        try:
            SamplerSpec.parse(self.sampler, "[runtime] sampler")
        except ValueError as exc:
            raise ConfigError(str(exc)) from None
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
    max_line_bytes: int = 4096
    """A longer line is dropped unread (a sample is about 50 bytes)."""
    sender_timeout_s: float = 0.2
    """One sender feeds odometry; another one's samples are taken after this long without a sample
    from it (UDP: per source address; TCP: per connection, at once when it closes)."""

    def __post_init__(self) -> None:
        if self.transport not in TRANSPORTS:
            raise ConfigError(f"[odometry] `transport` = {self.transport!r}: must be one of {TRANSPORTS}")
        check_host("odometry", self.host)
        check_port("odometry", "port", self.port)
        check_int("odometry", self, "max_line_bytes", 64, 1 << 20)
        check_numbers("odometry", self, "sender_timeout_s")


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
        check_host("publish", self.host)
        check_port("publish", "port", self.port)
        if self.transport == "udp" and self.port == 0:
            raise ConfigError("[publish] `port` = 0: UDP paths are sent to this port; give the receiver's port")


OBSTACLE_TRANSPORTS = ("none", "udp", "tcp", "ros2")


@dataclasses.dataclass(frozen=True)
class ObstacleConfig:
    """TOML ``[obstacles]``: the local occupancy grid (docs/runtime.md "Obstacles in"): JSON lines or the
    binary message of ``occupancy.wire`` over UDP (datagrams to host:port) or TCP (the runtime listens),
    or nav_msgs/OccupancyGrid over ROS 2; ``none``: no grid, space is free."""

    transport: str = "none"
    host: str = "127.0.0.1"
    port: int = 9102
    topic: str = "/local_costmap/occupancy"
    max_message_bytes: int = 1 << 22
    """A longer JSON line or datagram is dropped unread (an 80 x 80 binary grid is 6.4 kB)."""
    max_age_s: float = 1.0
    """A grid older than this (from its arrival) is stale: the robot holds until a fresh one comes."""
    robot_radius_m: float = 0.25
    """Candidate paths passing closer than this to an occupied cell are rejected."""

    def __post_init__(self) -> None:
        if self.transport not in OBSTACLE_TRANSPORTS:
            raise ConfigError(f"[obstacles] `transport` = {self.transport!r}: must be one of {OBSTACLE_TRANSPORTS}")
        check_host("obstacles", self.host)
        check_port("obstacles", "port", self.port)
        check_int("obstacles", self, "max_message_bytes", 64, 1 << 24)
        check_numbers("obstacles", self, "max_age_s", "robot_radius_m")

    @property
    def required(self) -> bool:
        """A grid source is configured: plan only with a fresh grid."""
        return self.transport != "none"


@dataclasses.dataclass(frozen=True)
class RuntimeConfig:
    runtime: LoopConfig = LoopConfig()
    odometry: OdometryConfig = OdometryConfig()
    publish: PublishConfig = PublishConfig()
    odas_listener: ListenerSettings = ListenerSettings()
    odas: OdasConfig = OdasConfig()
    windows: WindowConfig = WindowConfig()
    obstacles: ObstacleConfig = ObstacleConfig()
    candidates: CandidateConfig = CandidateConfig()

    def __post_init__(self) -> None:
        for key in ("ssl_port", "sst_port"):
            if getattr(self.odas_listener, key) == -1:
                raise ConfigError(f"[odas_listener] `{key}` = -1: the runtime needs both JSON streams (a tick "
                                  "closes once SSL and SST have passed it)")

    @classmethod
    def from_toml(cls, path: str | Path) -> RuntimeConfig:
        return load_tables(cls, path)
