"""The simulated robot of the loop: a unicycle with speed and acceleration limits, and its controllers.

``Unicycle.step(v, w, dt)`` moves toward the commanded speeds no faster than the acceleration caps
allow and never leaves the room or walks into a source (a blocked step is refused and counted).
Controllers give (v, w) from the pose:

* ``PathController``: paths published by a system under test (JSON lines over UDP, as the runtime
  publishes them), tracked by the shared pure-pursuit ``PathFollower``; a hold or a stay stops the robot, a rotate
  turns it in place.
* ``OdasGoalController``: the ODAS-goal baseline of the paper's comparisons: every replanning
  period, a straight 8 s path toward the most active ODAS track (none: hold), same follower.
* ``ScriptedMotion``: the corpus's still, turning and driving arrays (no controller in the loop).
"""

from __future__ import annotations

import dataclasses
import json
import logging
import math
import socket
from collections.abc import Callable
from typing import Any

import numpy as np

from acousticdiffusion.angles import wrap
from acousticdiffusion.closedloop.follower import PathFollower
from acousticdiffusion.odas.observations import SstObs

log = logging.getLogger(__name__)

Pose = tuple[float, float, float]


@dataclasses.dataclass(frozen=True)
class UnicycleLimits:
    v_max: float = 0.35
    """m/s (the paper's robot)."""
    w_max: float = 0.5
    """rad/s."""
    a_max: float = 0.5
    """m/s^2."""
    alpha_max: float = 1.5
    """rad/s^2."""
    wall_margin_m: float = 0.3
    source_margin_m: float = 0.5
    """The robot's centre stays this far from walls and from every source (people and things)."""

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"UnicycleLimits.{f.name} must be finite and > 0, got {v}")


class Unicycle:
    def __init__(self, pose: Pose, room_xy: tuple[float, float], sources_xy: list[tuple[float, float]],
                 limits: UnicycleLimits | None = None) -> None:
        self.limits = limits or UnicycleLimits()
        self.pose = pose
        self.v = 0.0
        self.w = 0.0
        self.room_xy = room_xy
        self.sources_xy = sources_xy
        self.blocked_steps = 0
        self.distance_m = 0.0

    def _free(self, x: float, y: float) -> bool:
        m = self.limits.wall_margin_m
        if not (m <= x <= self.room_xy[0] - m and m <= y <= self.room_xy[1] - m):
            return False
        return all(math.hypot(x - sx, y - sy) >= self.limits.source_margin_m for sx, sy in self.sources_xy)

    def step(self, v_cmd: float, w_cmd: float, dt: float) -> Pose:
        lim = self.limits
        v_cmd = max(-lim.v_max, min(lim.v_max, v_cmd))
        w_cmd = max(-lim.w_max, min(lim.w_max, w_cmd))
        self.v += max(-lim.a_max * dt, min(lim.a_max * dt, v_cmd - self.v))
        self.w += max(-lim.alpha_max * dt, min(lim.alpha_max * dt, w_cmd - self.w))
        x, y, yaw = self.pose
        mid = yaw + 0.5 * self.w * dt
        nx, ny = x + self.v * dt * math.cos(mid), y + self.v * dt * math.sin(mid)
        if self.v != 0.0 and not self._free(nx, ny):
            self.blocked_steps += 1
            self.v = 0.0
            nx, ny = x, y
        self.distance_m += math.hypot(nx - x, ny - y)
        self.pose = (nx, ny, wrap(yaw + self.w * dt))
        return self.pose

    def advance(self, command: Callable[[Pose], tuple[float, float]], duration: float, dt: float = 0.01) -> Pose:
        """Integrate ``duration`` seconds in ``dt`` steps, asking ``command`` at each."""
        for _ in range(int(round(duration / dt))):
            self.step(*command(self.pose), dt)
        return self.pose

    def predict(self, dt: float) -> Pose:
        """The pose ``dt`` seconds ahead at the current speeds (where the array will be mid-block)."""
        x, y, yaw = self.pose
        mid = yaw + 0.5 * self.w * dt
        return (x + self.v * dt * math.cos(mid), y + self.v * dt * math.sin(mid), yaw + self.w * dt)


class PathController:
    """Paths from a system under test over UDP (the runtime's ``[publish]`` JSON lines)."""

    def __init__(self, follower: PathFollower | None = None, host: str = "127.0.0.1") -> None:
        self.follower = follower or PathFollower()
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind((host, 0))
        self.sock.setblocking(False)
        self.port = int(self.sock.getsockname()[1])
        self.received: list[dict[str, Any]] = []

    def poll(self, t: float, pose: Pose) -> None:
        """Take every path that arrived; the newest one is followed (anchored at its own pose)."""
        while True:
            try:
                data = self.sock.recv(1 << 17)
            except (BlockingIOError, InterruptedError):
                return
            for line in data.splitlines():
                try:
                    msg = json.loads(line)
                except json.JSONDecodeError:
                    log.warning("path controller: not a JSON line: %r", line[:60])
                    continue
                if msg.get("type") not in ("path", "hold", "stay", "rotate"):
                    continue
                if self.received and msg.get("seq") == self.received[-1].get("seq"):
                    continue  # a re-sent hold
                path = np.asarray(msg.get("path") or [], dtype=np.float64).reshape(-1, 2)
                anchor = tuple(msg["pose"]) if msg.get("pose") else pose
                self.received.append({"t": t, "type": msg["type"], "seq": msg.get("seq"), "anchor": list(anchor),
                                      "path": path.tolist(), "reason": msg.get("reason", "")})
                if msg["type"] == "rotate" and isinstance(msg.get("rotate_rad"), (int, float)):
                    self.follower.set_rotate(float(msg["rotate_rad"]), anchor)  # type: ignore[arg-type]
                else:  # a path; a hold or a stay (empty path) stops the robot
                    self.follower.set_path(path, anchor)  # type: ignore[arg-type]

    def command(self, pose: Pose) -> tuple[float, float]:
        return self.follower.command(pose)

    def close(self) -> None:
        self.sock.close()


def straight_path(bearing: float, length_m: float, points: int = 80) -> np.ndarray:
    """(points, 2) robot-frame points along ``bearing`` up to ``length_m``."""
    r = np.linspace(length_m / points, length_m, points)
    return np.stack([r * math.cos(bearing), r * math.sin(bearing)], axis=1)


class OdasGoalController:
    """The ODAS-goal baseline: toward the bearing of the most active SST track, replanned every
    ``period_s``; the path is as long as 8 s at full speed. ``latest_sst`` gives the newest SST message
    (``SstObs``: bearings in base_link, the parser's ``accepted`` flag)."""

    def __init__(self, latest_sst: Callable[[], SstObs | None], period_s: float = 0.65,
                 follower: PathFollower | None = None) -> None:
        self.latest_sst = latest_sst
        self.period_s = period_s
        self.follower = follower or PathFollower()
        self.length_m = 8.0 * self.follower.config.v_max
        self._next = 0.0
        self.received: list[dict[str, Any]] = []

    @staticmethod
    def goal_bearing(msg: SstObs | None) -> float | None:
        """Bearing (base frame) of the most active accepted track (active, not near-vertical)."""
        if msg is None or not msg.accepted.any():
            return None
        act = np.where(msg.accepted, msg.activity, -1.0)
        return float(msg.azimuth[int(np.argmax(act))])

    def poll(self, t: float, pose: Pose) -> None:
        if t + 1e-9 < self._next:
            return
        self._next = t + self.period_s
        b = self.goal_bearing(self.latest_sst())
        path = straight_path(b, self.length_m) if b is not None else np.zeros((0, 2))
        self.received.append({"t": t, "type": "path" if b is not None else "hold", "seq": len(self.received),
                              "anchor": list(pose), "path": path.tolist(), "reason": "" if b is not None else "no active track"})
        self.follower.set_path(path, pose)

    def command(self, pose: Pose) -> tuple[float, float]:
        return self.follower.command(pose)

    def close(self) -> None:
        pass


@dataclasses.dataclass(frozen=True)
class ScriptedMotion:
    """Corpus motion: ``still``, ``turn`` (in place at ``w``) or ``drive`` (``v`` forward, turning at ``w``)."""

    kind: str = "still"
    v: float = 0.0
    w: float = 0.0

    def __post_init__(self) -> None:
        if self.kind not in ("still", "turn", "drive"):
            raise ValueError(f"ScriptedMotion.kind = {self.kind!r}: must be still, turn or drive")

    def poll(self, t: float, pose: Pose) -> None:
        pass

    def command(self, pose: Pose) -> tuple[float, float]:
        if self.kind == "still":
            return 0.0, 0.0
        if self.kind == "turn":
            return 0.0, self.w
        return self.v, self.w

    def close(self) -> None:
        pass

