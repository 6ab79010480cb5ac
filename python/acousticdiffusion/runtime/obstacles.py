"""Obstacles in: the local occupancy grid, from the socket to the window (docs/runtime.md "Obstacles in").

``ObstacleFeed`` receives grids (``occupancy.wire``: JSON lines or the binary message) over UDP or TCP
on a thread, like ``OdometryFeed``; a malformed message is logged with its reason and sender
(rate-limited) and skipped; the newest valid grid wins, whoever sent it. The service stamps each
grid with the ODAS time of its arrival. ``ObstacleState`` (inside the deterministic core) anchors a
``base_link`` grid in odom with the pose at its stamp and decides when the robot must hold: a grid
older than ``max_age_s`` is stale; with a grid source configured (``required``) the robot also holds
until the first grid. Without a source and without a grid, space is free.
"""

from __future__ import annotations

import dataclasses
import logging
import queue
import time
from typing import Any

from acousticdiffusion.errors import OccupancyError
from acousticdiffusion.occupancy.grid import OccupancyGrid
from acousticdiffusion.occupancy.wire import StreamDecoder, decode_datagram
from acousticdiffusion.runtime.config import ObstacleConfig
from acousticdiffusion.runtime.queues import drain
from acousticdiffusion.runtime.ratelog import RateLimitedLog
from acousticdiffusion.runtime.sockfeed import Connection, SocketServer, sender_name
from acousticdiffusion.runtime.timebase import TimeBase
from acousticdiffusion.windows.assembler import OdomHistory

log = logging.getLogger(__name__)
MAX_TCP_SENDERS = 8


class ObstacleState:
    """The core's view of the obstacle input: the newest grid (odom frame) and whether it is too old."""

    def __init__(self, max_age_s: float, required: bool) -> None:
        self.max_age_s = max_age_s
        self.required = required
        self.grid: OccupancyGrid | None = None
        self.dropped = 0

    def push(self, grid: OccupancyGrid, odom: OdomHistory) -> OccupancyGrid | None:
        """Take a grid; returns the grid the windows should render now (odom frame), or the previous one
        when this one cannot be placed (a base_link grid before any odometry)."""
        if grid.frame != "odom":
            pose = odom.at(grid.stamp)
            if pose is None:
                self.dropped += 1
                log.warning("occupancy grid at t = %.3f s dropped: base_link grid before any odometry", grid.stamp)
                return self.grid
            grid = grid.in_odom(pose)
        if self.grid is not None and grid.stamp < self.grid.stamp:
            self.dropped += 1
            return self.grid  # an older grid arriving late never replaces a newer one
        self.grid = grid
        return grid

    def hold_reason(self, t: float) -> str | None:
        """Why the robot must hold at tick time ``t`` (None: plan)."""
        if self.grid is None:
            return "waiting for an occupancy grid" if self.required else None
        age = t - self.grid.stamp
        if age > self.max_age_s:
            return f"occupancy grid stale: {age:.2f} s old (max_age_s = {self.max_age_s:g})"
        return None


@dataclasses.dataclass(frozen=True)
class GridArrival:
    wall: float  # time.monotonic() at arrival
    grid: OccupancyGrid
    sender: str


class ObstacleFeed:
    """Receives occupancy grids on a thread (``sockfeed.SocketServer``); ``drain()`` returns those since the
    last call."""

    def __init__(self, cfg: ObstacleConfig) -> None:
        if cfg.transport not in ("udp", "tcp"):
            raise ValueError(f"ObstacleFeed handles udp and tcp, not {cfg.transport!r}")
        self.cfg = cfg
        self._q: queue.Queue[GridArrival] = queue.Queue()
        self.bad = RateLimitedLog(log, every_s=10.0, burst=3)
        self._server = SocketServer("obstacles", cfg.transport, cfg.host, cfg.port, self, self.bad, log, MAX_TCP_SENDERS)
        self.port = self._server.port
        log.info("obstacles: occupancy grids over %s on %s:%d", cfg.transport.upper(), cfg.host, self.port)

    @property
    def errors(self) -> int:
        return sum(self.bad.counts.values())

    def _take(self, items: list[OccupancyGrid | OccupancyError], sender: str) -> None:
        now = time.monotonic()
        for it in items:
            if isinstance(it, OccupancyError):
                self.bad.report("bad-grid", "obstacles: bad grid from %s skipped: %s", sender, it)
            else:
                self._q.put(GridArrival(now, it, sender))

    # --- sockfeed.Handlers

    def datagram(self, data: bytes, peer: tuple[str, int]) -> None:
        if len(data) > self.cfg.max_message_bytes:
            self.bad.report("too-long", "obstacles: datagram from %s of %d bytes exceeds max_message_bytes",
                            sender_name(peer), len(data))
            return
        self._take(decode_datagram(data), sender_name(peer))

    def connected(self, peer: tuple[str, int], now: float) -> StreamDecoder:
        return StreamDecoder(self.cfg.max_message_bytes)

    def received(self, conn: Connection, data: bytes) -> None:
        self._take(conn.state.feed(data), sender_name(conn.peer))

    def disconnected(self, conn: Connection) -> None:
        return None

    def make_room(self, conns: list[Connection]) -> Connection | None:
        return None  # full: a new grid sender is refused (the newest grid wins, whoever sends it)

    def drain(self) -> list[GridArrival]:
        return drain(self._q)

    def close(self) -> None:
        self._server.close()


def open_obstacle_feed(cfg: ObstacleConfig) -> Any:
    """The configured grid source (``ObstacleFeed``, the ROS 2 subscriber) or None for ``transport = "none"``."""
    if cfg.transport in ("udp", "tcp"):
        return ObstacleFeed(cfg)
    if cfg.transport == "ros2":
        from acousticdiffusion.runtime.ros2_grid import Ros2GridFeed

        return Ros2GridFeed(cfg.topic)
    return None


def stamped_grids(feed: Any, timebase: TimeBase) -> list[OccupancyGrid]:
    """The grids that arrived since the last call, stamped with the ODAS time of their arrival (none
    before ODAS anchors the time base: nothing is planned then anyway)."""
    if feed is None:
        return []
    arrivals = feed.drain()
    if not timebase.anchored:
        return []
    return [dataclasses.replace(a.grid, stamp=timebase.now(a.wall)) for a in arrivals]
