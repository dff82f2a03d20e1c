"""An observer node for the graph: wait on discovery, collect messages, call services.

The main job and the integration tests use it the way launch_testing_ros tests use
their test node: readiness is "the topic has a publisher" or "the service answers
discovery", never a sleep. It owns its own rclpy context (its own domain id), spun by a
background thread, so several can coexist in one process.
"""

from __future__ import annotations

import queue
import threading
import time
from typing import Any

import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import QoSProfile

__all__ = ["GraphProbe"]


class GraphProbe:

    def __init__(self, domain_id: int, name: str = "graph_probe",
                 namespace: str = "") -> None:
        self.context = Context()
        rclpy.init(context=self.context, domain_id=domain_id,
                   signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
        # relative names resolve in ``namespace``, as the graph's nodes do
        self.node = Node(name, namespace=namespace or None, context=self.context)
        # one thread: every callback here is a queue put or a future's done flag, and
        # rclpy's MultiThreadedExecutor (4 threads, before 24 Dec) spun one core in its
        # wait loop and took the lock-step tracker test from 16 s to over 8 min
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()
        self._subs: dict[str, Any] = {}

    def _spin(self) -> None:
        try:
            self.executor.spin()
        except Exception:  # noqa: BLE001 - shutdown races end the spin
            pass

    def close(self) -> None:
        self.executor.shutdown(timeout_sec=2.0)
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)
        self._thread.join(timeout=5.0)

    def __enter__(self) -> GraphProbe:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # -- discovery -----------------------------------------------------------------
    def wait_for_publishers(self, topic: str, count: int = 1, timeout: float = 20.0) -> None:
        self._wait(lambda: self.node.count_publishers(topic) >= count, timeout,
                   f"{count} publisher(s) on {topic}")

    def wait_for_subscribers(self, topic: str, count: int = 1, timeout: float = 20.0) -> None:
        self._wait(lambda: self.node.count_subscribers(topic) >= count, timeout,
                   f"{count} subscriber(s) on {topic}")

    def wait_for_service(self, srv_type: Any, name: str, timeout: float = 20.0) -> None:
        client = self.client(srv_type, name)
        if not client.wait_for_service(timeout_sec=timeout):
            raise TimeoutError(f"service {name} not discovered in {timeout} s")

    def wait_for_node(self, name: str, timeout: float = 20.0) -> None:
        def seen() -> bool:
            names = self.node.get_node_names_and_namespaces()
            return any(n == name.lstrip("/").split("/")[-1] for n, _ in names)
        self._wait(seen, timeout, f"node {name}")

    @staticmethod
    def _wait(cond, timeout: float, what: str) -> None:
        deadline = time.monotonic() + timeout
        while not cond():
            if time.monotonic() > deadline:
                raise TimeoutError(f"timed out after {timeout} s waiting for {what}")
            time.sleep(0.05)

    # -- topics --------------------------------------------------------------------
    def subscribe(self, msg_type: Any, topic: str, qos: QoSProfile | int = 10,
                  raw: bool = False) -> queue.Queue:
        """Start collecting ``topic``; received messages go into the returned queue."""
        q: queue.Queue = queue.Queue()
        sub = self.node.create_subscription(msg_type, topic, q.put, qos, raw=raw)
        self._subs.setdefault(topic, []).append(sub)
        return q

    @staticmethod
    def take(q: queue.Queue, timeout: float = 20.0, where=None) -> Any:
        """The next message of a subscription queue (optionally the next matching one)."""
        deadline = time.monotonic() + timeout
        while True:
            left = deadline - time.monotonic()
            if left <= 0:
                raise TimeoutError(f"no matching message in {timeout} s")
            try:
                msg = q.get(timeout=left)
            except queue.Empty:
                raise TimeoutError(f"no matching message in {timeout} s") from None
            if where is None or where(msg):
                return msg

    def publisher(self, msg_type: Any, topic: str, qos: QoSProfile | int = 10):
        return self.node.create_publisher(msg_type, topic, qos)

    # -- services ------------------------------------------------------------------
    def client(self, srv_type: Any, name: str):
        from sounding_ros.ros.qos import SERVICE
        key = f"client:{name}"
        if key not in self._subs:
            self._subs[key] = self.node.create_client(srv_type, name, qos_profile=SERVICE)
        return self._subs[key]

    def call(self, srv_type: Any, name: str, request: Any, timeout: float = 30.0) -> Any:
        client = self.client(srv_type, name)
        if not client.wait_for_service(timeout_sec=timeout):
            raise TimeoutError(f"service {name} not available in {timeout} s")
        done = threading.Event()
        future = client.call_async(request)
        future.add_done_callback(lambda _f: done.set())
        if not done.wait(timeout):
            client.remove_pending_request(future)
            raise TimeoutError(f"service {name} did not answer in {timeout} s")
        return future.result()
