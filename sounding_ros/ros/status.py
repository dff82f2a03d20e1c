"""A node's status topic (``~/status``, sounding_ros_interfaces/msg/Status)."""

from __future__ import annotations

import math

from rclpy.node import Node
from sounding_ros_interfaces.msg import Status

from sounding_ros.ros.qos import STATUS

LEVEL_NAMES = {Status.OK: "OK", Status.WARN: "WARN", Status.ERROR: "ERROR",
               Status.STALE: "STALE"}


class StatusReporter:
    """Publishes the node's state on ``~/status`` when it changes and every period."""

    def __init__(self, node: Node, period_s: float = 1.0) -> None:
        self._node = node
        self._pub = node.create_publisher(Status, "~/status", STATUS)
        self.level = Status.OK
        self.state = "starting"
        self.message = ""
        self.progress = math.nan
        self.requests_served = 0
        self.errors = 0
        self._timer = node.create_timer(period_s, self.publish)

    def set(self, state: str, message: str = "", level: int = Status.OK,
            progress: float = math.nan) -> None:
        changed = (state, message, level) != (self.state, self.message, self.level)
        self.state, self.message, self.level, self.progress = state, message, level, progress
        if level == Status.ERROR:
            self.errors += 1
        if changed or not math.isnan(progress):
            self.publish()

    def error(self, state: str, message: str) -> None:
        """Report a rejected input or a failed computation; the node keeps serving."""
        self._node.get_logger().warning(f"{state}: {message}")
        self.set(state, message, Status.ERROR)

    def publish(self) -> None:
        if not self._node.context.ok():
            return  # shutting down: a worker thread's last word goes nowhere
        msg = Status()
        msg.header.stamp = self._node.get_clock().now().to_msg()
        msg.node = self._node.get_fully_qualified_name()
        msg.level = self.level
        msg.state = self.state
        msg.message = self.message
        msg.progress = float(self.progress)
        msg.requests_served = self.requests_served
        msg.errors = self.errors
        try:
            self._pub.publish(msg)
        except Exception:  # noqa: BLE001 - the context may end between check and publish
            if self._node.context.ok():
                raise
