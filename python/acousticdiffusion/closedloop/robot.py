"""The simulated robot of the end-to-end demo: a closed-loop world streamed as ODAS would stream it.

``SimulatedRobot.hops()`` is an iterable of per-hop ODAS writes for ``odas.emulate``: between chunks of
``chunk_hops`` hops it reads the paths the runtime published (JSON lines over UDP), hands the newest to
the path follower, advances the world with the follower's commands, and sends the new pose as a JSON
odometry line over UDP; with ``grid_addr`` it also sends what the simulated 2-D lidar sees (the binary
grid format of docs/runtime.md "Obstacles in") every ``lidar_period_s`` of simulated time.
``truth()`` is what the report needs: the scene, the robot's poses and the plans it received.
"""

from __future__ import annotations

import dataclasses
import json
import logging
import socket
from collections.abc import Iterator
from typing import Any

import numpy as np

from acousticdiffusion.occupancy.lidar import scan_grid
from acousticdiffusion.occupancy.wire import encode_binary
from acousticdiffusion.odas.emulate import Hop
from acousticdiffusion.closedloop.follower import PathFollower
from acousticdiffusion.closedloop.world import ClosedLoopWorld

log = logging.getLogger(__name__)


class SimulatedRobot:
    def __init__(self, world: ClosedLoopWorld, follower: PathFollower, odom_addr: tuple[str, int],
                 path_addr: tuple[str, int], duration_s: float, chunk_hops: int = 5,
                 grid_addr: tuple[str, int] | None = None, lidar_period_s: float = 0.1) -> None:
        self.world = world
        self.follower = follower
        self.odom_addr = odom_addr
        self.duration_s = duration_s
        self.chunk_hops = chunk_hops
        self._odom = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._paths = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._paths.bind(path_addr)
        self._paths.setblocking(False)
        self.path_port = self._paths.getsockname()[1]
        self.poses: list[tuple[float, float, float, float]] = []  # (t, x, y, yaw)
        self.received: list[dict[str, Any]] = []
        self.streams = (True, True, world.with_audio)
        self.grid_addr = grid_addr
        self.lidar_period_s = lidar_period_s
        self.grids_sent = 0
        self._next_scan = 0.0
        self._circles = np.array([(o.x, o.y, o.radius) for o in world.scene.obstacles], dtype=np.float64).reshape(-1, 3)

    def _send_grid(self) -> None:
        if self.grid_addr is None or self.world.t < self._next_scan:
            return
        grid = scan_grid(self.world.cfg.lidar, self.world.pose, self._circles, self.world.t)
        self._odom.sendto(encode_binary(grid), self.grid_addr)
        self.grids_sent += 1
        self._next_scan = self.world.t + self.lidar_period_s

    def _read_paths(self) -> None:
        while True:
            try:
                data = self._paths.recv(1 << 16)
            except (BlockingIOError, InterruptedError):
                return
            for line in data.splitlines():
                try:
                    msg = json.loads(line)
                except json.JSONDecodeError:
                    log.warning("simulated robot: not a JSON path line: %r", line[:60])
                    continue
                if msg.get("type") not in ("path", "hold", "stay", "rotate"):
                    continue
                if self.received and msg.get("seq") == self.received[-1].get("seq"):
                    continue  # a re-sent hold
                self.received.append({"t_world": self.world.t, **{k: msg.get(k) for k in ("type", "seq", "t", "pose", "path", "reason")}})
                pose = tuple(msg["pose"]) if msg.get("pose") else self.world.pose
                if msg["type"] == "rotate" and isinstance(msg.get("rotate_rad"), (int, float)):
                    self.follower.set_rotate(float(msg["rotate_rad"]), pose)  # type: ignore[arg-type]
                else:
                    self.follower.set_path(np.asarray(msg["path"], dtype=np.float64).reshape(-1, 2), pose)  # type: ignore[arg-type]

    def hops(self) -> Iterator[Hop]:
        total = int(round(self.duration_s / self.world.hop_s))
        while self.world.hop < total:
            self._read_paths()
            chunk = self.world.advance(min(self.chunk_hops, total - self.world.hop), self.follower.command)
            x, y, yaw = self.world.pose
            self.poses.append((self.world.t, x, y, yaw))
            self._odom.sendto(json.dumps({"x": x, "y": y, "yaw": yaw}).encode() + b"\n", self.odom_addr)
            self._send_grid()
            audio = chunk.audio or [None] * len(chunk.ssl)
            yield from zip(chunk.ssl, chunk.sst, audio)
        self._read_paths()

    def truth(self) -> dict[str, Any]:
        sc = self.world.scene
        return {"scene": {"index": sc.index, "seed": sc.seed, "sources": [dataclasses.asdict(s) for s in sc.sources],
                          "obstacles": [dataclasses.asdict(o) for o in sc.obstacles], "start": list(sc.start)},
                "poses": self.poses, "plans": self.received, "blocked_hops": self.world.blocked_hops,
                "distance_m": self.world.distance_m, "track_source": {str(k): v for k, v in self.world.sim.track_source.items()}}

    def close(self) -> None:
        self._odom.close()
        self._paths.close()
