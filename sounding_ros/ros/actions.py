"""Helpers of the graph's action servers (``mission/compensate``, ``recovery/disperse``)."""

from __future__ import annotations

import threading
from collections.abc import Callable

from rclpy.action import ActionClient, GoalResponse
from rclpy.node import Node

__all__ = ["OneGoalAtATime", "SafeActionClient"]


class SafeActionClient(ActionClient):
    """An ``rclpy.action.ActionClient`` whose requests sent from one thread are safe from
    an executor spinning in another. Jazzy's client registers a request's future only
    after the request is sent, so a fast server's response can be taken first and is
    dropped ("Ignoring unexpected goal response"), leaving the future unfinished for
    ever (ros2/rclpy#1123, fixed upstream by #1308 with a lock; the Jazzy wheels here
    predate it). Here each send and its registration, and the executor's taking of the
    responses, hold one lock."""

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self._request_lock = threading.Lock()

    def send_goal_async(self, *args, **kwargs):
        with self._request_lock:
            return super().send_goal_async(*args, **kwargs)

    def _cancel_goal_async(self, goal_handle):
        with self._request_lock:
            return super()._cancel_goal_async(goal_handle)

    def _get_result_async(self, goal_handle):
        with self._request_lock:
            return super()._get_result_async(goal_handle)

    def take_data(self):
        with self._request_lock:
            return super().take_data()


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
