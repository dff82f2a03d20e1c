"""Helpers of the graph's action servers (``mission/compensate``, ``recovery/disperse``)."""

from __future__ import annotations

import threading
from collections.abc import Callable

from rclpy.action import GoalResponse
from rclpy.node import Node

__all__ = ["OneGoalAtATime"]


class OneGoalAtATime:
    """Accept one goal at a time; a second one is rejected at once (the client sees it)
    until the first ends. A running goal holds an executor thread while it waits (for
    the simulator's answers, for the samples), so goals in parallel could starve the
    callbacks they wait on.

    ``goal_callback=gate.on_goal, execute_callback=gate.run(execute)``."""

    def __init__(self, node: Node, action: str) -> None:
        self._node, self._action = node, action
        self._lock = threading.Lock()
        self._running = False

    def on_goal(self, goal) -> GoalResponse:
        with self._lock:
            if self._running:
                self._node.get_logger().warning(
                    f"{self._action} goal rejected: another is running")
                return GoalResponse.REJECT
            self._running = True
        return GoalResponse.ACCEPT

    def run(self, execute: Callable) -> Callable:
        def wrapped(goal_handle):
            try:
                return execute(goal_handle)
            finally:
                with self._lock:
                    self._running = False
        return wrapped
