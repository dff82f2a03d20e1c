"""A node's health: ``~/status`` (sounding_ros_interfaces/msg/Status) and the standard
``/diagnostics`` (diagnostic_msgs/DiagnosticArray), and the peers it depends on.

Both carry the same state, published when it changes and every period: the level
(OK/WARN/ERROR/STALE, the same numbers in both messages), the state and message, the
counters, the last error and when it happened, the age of each input the node lives on
(the wind, the launch solution ...) and the peers it waits for. ``/diagnostics`` is what
rqt_robot_monitor, diagnostic_aggregator and Foxglove's diagnostics panels read; its
status is named after the node's fully qualified name, so two pads in two namespaces
stay apart.

A node states its peers (a service it calls, a topic it needs a publisher of) to a
:class:`PeerWatch`. While one is missing, every status the node publishes says so (its
level at least WARN, its message ending in "waiting for: ..."), and the moment it goes
away or comes back is logged and published at once, whatever the node is doing.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.node import Node
from sounding_ros_interfaces.msg import Status

from sounding_ros.ros.qos import DIAGNOSTICS, DIAGNOSTICS_TOPIC, STATUS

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
        self.inputs: dict[str, float] = {}      # input -> time.time() it last arrived
        self.values: dict[str, str] = {}        # more key/values for /diagnostics
        self.last_error = ""
        self.last_error_time = math.nan
        self._diag = node.create_publisher(DiagnosticArray, DIAGNOSTICS_TOPIC, DIAGNOSTICS)
        self._timer = node.create_timer(period_s, self.publish)

    def set(self, state: str, message: str = "", level: int = Status.OK,
            progress: float = math.nan) -> None:
        changed = (state, message, level) != (self.state, self.message, self.level)
        self.state, self.message, self.level, self.progress = state, message, level, progress
        if level == Status.ERROR:
            self.errors += 1
            self.last_error, self.last_error_time = f"{state}: {message}", time.time()
        if changed or not math.isnan(progress):
            self.publish()

    def error(self, state: str, message: str) -> None:
        """Report a rejected input or a failed computation; the node keeps serving."""
        self._node.get_logger().warning(f"{state}: {message}")
        self.set(state, message, Status.ERROR)

    def received(self, name: str) -> None:
        """An input arrived now (its age on /diagnostics restarts from 0)."""
        self.inputs[name] = time.time()

    def publish(self) -> None:
        if not self._node.context.ok():
            return  # shutting down: a worker thread's last word goes nowhere
        msg = Status()
        msg.header.stamp = self._node.get_clock().now().to_msg()
        msg.node = self._node.get_fully_qualified_name()
        level, message = self.level, self.message
        if self.missing:
            level = max(int(level), int(Status.WARN))
            now = time.time()
            message = (message + ("; " if message else "") + "waiting for: "
                       + ", ".join(f"{p} (not seen yet)" if t is None
                                   else f"{p} (gone {now - t:.0f} s)"
                                   for p, t in sorted(self.missing.items())))
        msg.level = level
        msg.state = self.state
        msg.message = message
        msg.progress = float(self.progress)
        msg.requests_served = self.requests_served
        msg.errors = self.errors
        try:
            self._pub.publish(msg)
            self._diag.publish(self._diagnostics(msg))
        except Exception:  # noqa: BLE001 - the context may end between check and publish
            if self._node.context.ok():
                raise

    def _diagnostics(self, msg: Status) -> DiagnosticArray:
        now = time.time()
        values = [("state", msg.state), ("requests_served", str(msg.requests_served)),
                  ("errors", str(msg.errors))]
        if not math.isnan(msg.progress):
            values.append(("progress", f"{msg.progress:.3f}"))
        if self.last_error:
            values += [("last_error", self.last_error),
                       ("last_error_age_s", f"{now - self.last_error_time:.1f}")]
        for name, t in sorted(self.inputs.items()):
            values.append((f"age of {name} (s)", f"{now - t:.1f}"))
        for peer, t in sorted(self.missing.items()):
            values.append((f"waiting for {peer}",
                           "not seen yet" if t is None else f"gone {now - t:.0f} s"))
        values += sorted(self.values.items())
        st = DiagnosticStatus(level=bytes([int(msg.level)]), name=msg.node,
                              message=msg.message or msg.state,
                              hardware_id="sounding_ros",
                              values=[KeyValue(key=k, value=v) for k, v in values])
        arr = DiagnosticArray(status=[st])
        arr.header.stamp = msg.header.stamp
        return arr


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
