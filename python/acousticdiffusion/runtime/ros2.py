"""ROS 2 adapter: nav_msgs/Odometry in, nav_msgs/Path out (used when ``transport = "ros2"``).

rclpy comes with a ROS 2 installation (``source /opt/ros/<distro>/setup.bash``), not from PyPI, so
this module imports it only when asked and says what is missing otherwise. Odometry samples are
stamped on arrival like the JSON feed; each plan is published as a Path in ``frame_id`` (base_link at
the plan's tick) with one pose per waypoint, oriented along the path.
"""

from __future__ import annotations

import importlib.util
import logging
import math
import queue
import threading
import time
from typing import Any

from acousticdiffusion.runtime.odometry import OdomSample
from acousticdiffusion.runtime.queues import drain

log = logging.getLogger(__name__)


class Ros2Unavailable(RuntimeError):
    pass


def available() -> bool:
    return importlib.util.find_spec("rclpy") is not None


def yaw_of(qx: float, qy: float, qz: float, qw: float) -> float:
    """Yaw (rad) of a quaternion (rotation about z of a planar robot)."""
    return math.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))


def path_poses(path: list[list[float]]) -> list[tuple[float, float, float, float]]:
    """(x, y, qz, qw) per waypoint, heading along the path (the last keeps the previous heading)."""
    out = []
    yaw = 0.0
    for i, (x, y) in enumerate(path):
        if i + 1 < len(path):
            nx, ny = path[i + 1]
            if math.hypot(nx - x, ny - y) > 1e-6:
                yaw = math.atan2(ny - y, nx - x)
        out.append((x, y, math.sin(yaw / 2.0), math.cos(yaw / 2.0)))
    return out


class Ros2Bridge:
    def __init__(self, odom_topic: str, path_topic: str, frame_id: str, node_name: str = "acousticdiffusion") -> None:
        if not available():
            raise Ros2Unavailable("transport 'ros2' needs rclpy, nav_msgs and geometry_msgs from a ROS 2 installation "
                                  "(source /opt/ros/<distro>/setup.bash); rclpy is not importable here. "
                                  "Use transport = 'udp' or 'tcp' (JSON lines) instead.")
        import rclpy
        from geometry_msgs.msg import PoseStamped
        from nav_msgs.msg import Odometry, Path

        self._rclpy, self._Path, self._PoseStamped = rclpy, Path, PoseStamped
        self.frame_id = frame_id
        if not rclpy.ok():
            rclpy.init()
        self.node = rclpy.create_node(node_name)
        self._q: queue.Queue[OdomSample] = queue.Queue()
        self.node.create_subscription(Odometry, odom_topic, self._on_odom, 10)
        self._pub = self.node.create_publisher(Path, path_topic, 10)
        self._thread = threading.Thread(target=rclpy.spin, args=(self.node,), name="ros2", daemon=True)
        self._thread.start()
        log.info("ROS 2: odometry from %s, paths to %s (%s)", odom_topic, path_topic, frame_id)

    def _on_odom(self, msg: Any) -> None:
        p = msg.pose.pose
        q = p.orientation
        self._q.put(OdomSample(time.monotonic(), float(p.position.x), float(p.position.y), yaw_of(q.x, q.y, q.z, q.w)))

    def drain(self) -> list[OdomSample]:
        return drain(self._q)

    def publish(self, msg: dict[str, Any]) -> None:
        path = self._Path()
        path.header.frame_id = self.frame_id
        path.header.stamp = self.node.get_clock().now().to_msg()
        for x, y, qz, qw in path_poses(msg["path"]):
            ps = self._PoseStamped()
            ps.header = path.header
            ps.pose.position.x, ps.pose.position.y = float(x), float(y)
            ps.pose.orientation.z, ps.pose.orientation.w = qz, qw
            path.poses.append(ps)
        self._pub.publish(path)  # a hold is an empty Path

    def close(self) -> None:
        self.node.destroy_node()
        if self._rclpy.ok():
            self._rclpy.shutdown()
