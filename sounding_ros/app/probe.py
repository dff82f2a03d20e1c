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

from sounding_ros.ros.service_match import (
    HANDSHAKE_FIRST_PAUSE_S,
    HANDSHAKE_MAX_PAUSE_S,
    all_answered,
    handshake_request,
    servers_of,
)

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
        # per client: the servers (endpoint ids) that have answered it
        self._answered: dict[Any, set[bytes]] = {}
        self._lock = threading.Lock()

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
        with self._lock:
            if key not in self._subs:
                self._subs[key] = self.node.create_client(srv_type, name,
                                                          qos_profile=SERVICE)
            return self._subs[key]

    def handshake(self, srv_type: Any, name: str, timeout: float = 30.0,
                  request: Any = None) -> int:
        """Returns once this probe's client of the service has been answered by every
        server the graph lists (after this, a request reaches them and its answer comes
        back); the number of handshake requests sent (0: all had answered already).

        A server the graph lists may not yet have matched the client both ways: DDS
        discovery is per direction, and an answer sent before the server's side has
        matched the client's is dropped (rclpy logs "failed to send response (timeout)";
        a clean-clone CI pass lost a test's only request so, 25 Dec). So ``request``
        (default :func:`~sounding_ros.ros.service_match.handshake_request`, which costs
        the server nothing) is sent, and sent again after a growing pause, until any of
        them is answered; every one sent stays awaited. The wind compensator's handshake
        (``ServiceEvaluator._handshake``) is the same."""
        client = self.client(srv_type, name)
        deadline = time.monotonic() + timeout
        if not client.wait_for_service(timeout_sec=timeout):
            raise TimeoutError(f"service {name} not available in {timeout} s")
        servers = servers_of(self.node, client.service_name)
        if self._known(client, servers):
            return 0
        request = handshake_request(srv_type) if request is None else request
        answered = threading.Event()
        futures: list = []
        pause = HANDSHAKE_FIRST_PAUSE_S
        try:
            while not answered.is_set():
                future = client.call_async(request)
                future.add_done_callback(lambda _f: answered.set())
                futures.append(future)
                answered.wait(min(pause, max(0.0, deadline - time.monotonic())))
                if not answered.is_set() and time.monotonic() >= deadline:
                    raise TimeoutError(f"service {name} answered none of {len(futures)} "
                                       f"handshake requests in {timeout} s")
                pause = min(2 * pause, HANDSHAKE_MAX_PAUSE_S)
        finally:
            for future in futures:
                if not future.done():
                    client.remove_pending_request(future)
        with self._lock:
            # all those listed when it began: a killed one (listed for its lease) had
            # answered before; two new ones at once would be taken on one's answer
            self._answered.setdefault(client, set()).update(servers or ())
        return len(futures)

    def _known(self, client, servers: frozenset[bytes] | None) -> bool:
        """Whether every one of ``servers`` has answered this client (:func:`all_answered`).
        When the graph lists none (the client sees one the endpoint list does not name
        yet, or an rmw that names a service's topics otherwise), nothing is known: a
        handshake, which costs a round trip."""
        if servers is None:
            return False
        with self._lock:
            seen = self._answered.get(client)
        return all_answered(servers, seen)

    def call(self, srv_type: Any, name: str, request: Any, timeout: float = 30.0) -> Any:
        """``request``'s answer. Sent once, after a :meth:`handshake` with servers new to
        this client (each within ``timeout``): a request that does work is never sent
        twice."""
        client = self.client(srv_type, name)
        self.handshake(srv_type, name, timeout=timeout)
        done = threading.Event()
        future = client.call_async(request)
        future.add_done_callback(lambda _f: done.set())
        if not done.wait(timeout):
            client.remove_pending_request(future)
            raise TimeoutError(f"service {name} did not answer in {timeout} s")
        return future.result()
