"""ROS 2 occupancy input: nav_msgs/OccupancyGrid -> ``OccupancyGrid`` (``[obstacles] transport = "ros2"``).

The mapping: ``info.resolution`` -> ``resolution``; ``info.width`` / ``info.height`` -> the data's
shape (row-major, as ROS); ``info.origin`` (position x, y and the quaternion's yaw) -> ``origin``;
``header.frame_id`` -> ``frame`` (``odom`` or ``base_link``: a grid in any other frame, e.g. ``map``,
is refused with the frame named, since the runtime has no transform to it); ``data`` (int8, -1..100)
as is. The grid is stamped on arrival like the JSON feed. **Not run against a real ROS 2 here** (none
can be installed on the development machine): ``grid_from_msg`` is tested with stand-in message
objects only.
"""

from __future__ import annotations

import logging
import queue
import threading
import time
from typing import Any

import numpy as np

from acousticdiffusion.errors import OccupancyError
from acousticdiffusion.occupancy.grid import FRAMES, MAX_SIDE, OccupancyGrid
from acousticdiffusion.runtime.obstacles import GridArrival
from acousticdiffusion.runtime.queues import drain
from acousticdiffusion.runtime.ratelog import RateLimitedLog
from acousticdiffusion.runtime.ros2 import Ros2Unavailable, available, yaw_of

log = logging.getLogger(__name__)


def grid_from_msg(msg: Any, stamp: float = 0.0) -> OccupancyGrid:
    """A nav_msgs/OccupancyGrid (or anything with its fields) as a validated grid; ``OccupancyError`` otherwise."""
    try:
        info = msg.info
        frame = str(msg.header.frame_id).lstrip("/")
        w, h = int(info.width), int(info.height)
        o = info.origin
        q = o.orientation
        origin = (float(o.position.x), float(o.position.y), yaw_of(float(q.x), float(q.y), float(q.z), float(q.w)))
        res = float(info.resolution)
        raw = msg.data
    except (AttributeError, TypeError, ValueError) as exc:
        raise OccupancyError(f"ROS grid: not a nav_msgs/OccupancyGrid ({exc})") from None
    if frame not in FRAMES:
        raise OccupancyError(f"ROS grid: header.frame_id = {frame!r} must be one of {list(FRAMES)}")
    if not (1 <= w <= MAX_SIDE and 1 <= h <= MAX_SIDE):
        raise OccupancyError(f"ROS grid: size {w} x {h} must be 1..{MAX_SIDE} cells per side")
    data = np.asarray(raw, dtype=np.int64).reshape(-1)
    if data.size != w * h:
        raise OccupancyError(f"ROS grid: {data.size} cells, info.width x info.height = {w * h}")
    if data.size and (data.min() < -1 or data.max() > 100):
        raise OccupancyError(f"ROS grid: a `data` value is outside -1..100 ({int(data.min())}..{int(data.max())})")
    return OccupancyGrid(float(stamp), frame, res, origin, data.astype(np.int8).reshape(h, w))


class Ros2GridFeed:
    """Subscribes to nav_msgs/OccupancyGrid on ``topic``; ``drain()`` like ``ObstacleFeed``."""

    def __init__(self, topic: str, node_name: str = "acousticdiffusion_obstacles") -> None:
        if not available():
            raise Ros2Unavailable("[obstacles] transport 'ros2' needs rclpy and nav_msgs from a ROS 2 installation "
                                  "(source /opt/ros/<distro>/setup.bash); use 'udp' or 'tcp' otherwise")
        import rclpy
        from nav_msgs.msg import OccupancyGrid as RosGrid

        self._rclpy = rclpy
        if not rclpy.ok():
            rclpy.init()
        self.node = rclpy.create_node(node_name)
        self._q: queue.Queue[GridArrival] = queue.Queue()
        self.bad = RateLimitedLog(log, every_s=10.0, burst=3)
        self.node.create_subscription(RosGrid, topic, self._on_grid, 2)
        self._thread = threading.Thread(target=rclpy.spin, args=(self.node,), name="ros2-grid", daemon=True)
        self._thread.start()

    def _on_grid(self, msg: Any) -> None:
        try:
            self._q.put(GridArrival(time.monotonic(), grid_from_msg(msg), "ros2"))
        except OccupancyError as exc:
            self.bad.report("bad-grid", "obstacles: bad ROS grid skipped: %s", exc)

    def drain(self) -> list[GridArrival]:
        return drain(self._q)

    def close(self) -> None:
        self.node.destroy_node()
