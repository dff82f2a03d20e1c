"""A node's status topic (``~/status``, sounding_ros_interfaces/msg/Status), and the
peers it depends on.

A node states its peers (a service it calls, a topic it needs a publisher of) to a
:class:`PeerWatch`. While one is missing, every status the node publishes says so (its
level at least WARN, its message ending in "waiting for: ..."), and the moment it goes
away or comes back is logged and published at once, whatever the node is doing.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable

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
        self.missing: dict[str, float | None] = {}  # peer -> gone since (None: not seen yet)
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
        if self.missing:
            msg.level = max(int(self.level), int(Status.WARN))
            now = time.time()
            msg.message = (self.message + ("; " if self.message else "") + "waiting for: "
                           + ", ".join(f"{p} (not seen yet)" if t is None
                                       else f"{p} (gone {now - t:.0f} s)"
                                       for p, t in sorted(self.missing.items())))
        msg.progress = float(self.progress)
        msg.requests_served = self.requests_served
        msg.errors = self.errors
        try:
            self._pub.publish(msg)
        except Exception:  # noqa: BLE001 - the context may end between check and publish
            if self._node.context.ok():
                raise


class PeerWatch:
    """Watches the peers a node depends on, every ``period_s``.

    ``peers``: a description (``"service /trajectory/simulate"``) -> a check that is true
    while the peer is there. A peer never seen yet counts as missing too: a node that
    starts before its peers says what it waits for."""

    def __init__(self, node: Node, status: StatusReporter,
                 peers: dict[str, Callable[[], bool]], period_s: float = 0.5) -> None:
        self._node, self._status, self._peers = node, status, dict(peers)
        self._seen: set[str] = set()
        self.check()
        self._timer = node.create_timer(period_s, self.check)

    def check(self) -> None:
        changed = False
        for name, present in self._peers.items():
            try:
                here = bool(present())
            except Exception:  # noqa: BLE001 - a graph query during shutdown
                return
            gone = name in self._status.missing
            if here and (gone or name not in self._seen):
                if name in self._seen:
                    self._node.get_logger().info(f"peer back: {name}")
                self._seen.add(name)
                self._status.missing.pop(name, None)
                changed = True
            elif not here and not gone:
                if name in self._seen:
                    self._node.get_logger().warning(f"peer gone: {name}")
                self._status.missing[name] = time.time() if name in self._seen else None
                changed = True
        if changed:
            self._status.publish()
