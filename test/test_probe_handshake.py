"""The graph probe's service calls when an answer is lost (app/probe.py): over real DDS
(a server and the probe in contexts of their own, one process, loopback), a server that
never answers a request stands for the answer DDS drops when the server's side has not
yet matched the client (rclpy's "failed to send response (timeout)"; a clean-clone CI
pass lost a test's only request so, 25 Dec). The probe's handshake is answered by a
later request, and the request that does work is sent once."""

from __future__ import annotations

import contextlib
import threading

import pytest

pytestmark = pytest.mark.ros

SERVICE = "/probe_test/list_parameters"


class _Server:
    """A ListParameters server whose first ``drop`` requests are never answered (their
    callbacks wait until the server closes); it keeps every request's prefixes, those it
    took (``taken``, in the order its callbacks ran) and those it dropped."""

    def __init__(self, domain_id: int, name: str, drop: int) -> None:
        import rclpy
        from rcl_interfaces.srv import ListParameters
        from rclpy.callback_groups import ReentrantCallbackGroup
        from rclpy.executors import MultiThreadedExecutor
        self.ctx = rclpy.Context()
        rclpy.init(context=self.ctx, domain_id=domain_id)
        self.node = rclpy.create_node(name, context=self.ctx)
        self.taken: list[list[str]] = []
        self.dropped: list[list[str]] = []
        self._drop, self._closing = drop, threading.Event()
        self._lock = threading.Condition()
        self._waiting = 0
        self.node.create_service(ListParameters, SERVICE, self._serve,
                                 callback_group=ReentrantCallbackGroup())
        self.ex = MultiThreadedExecutor(num_threads=4, context=self.ctx)
        self.ex.add_node(self.node)
        self._thread = threading.Thread(target=self.ex.spin, daemon=True)
        self._thread.start()

    def _serve(self, req, resp):
        with self._lock:
            self.taken.append(list(req.prefixes))
            if len(self.taken) <= self._drop:
                self.dropped.append(list(req.prefixes))
                self._waiting += 1
                self._lock.wait_for(self._closing.is_set)  # not answered while it runs
                self._waiting -= 1
                self._lock.notify_all()
        resp.result.names = [f"answer:{p}" for p in req.prefixes]
        return resp

    def close(self) -> None:
        import rclpy
        with self._lock:
            if self._closing.is_set():
                return
            self._closing.set()
            self._lock.notify_all()
            self._lock.wait_for(lambda: self._waiting == 0, timeout=10.0)
        self.ex.shutdown(timeout_sec=5.0)
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.ctx)
        self._thread.join(timeout=5.0)


@contextlib.contextmanager
def _graph(drop: int):
    from harness import next_domain_id

    from sounding_ros.app.probe import GraphProbe
    domain = next_domain_id()
    server = _Server(domain, "lossy_server", drop)
    try:
        with GraphProbe(domain, name="handshake_probe") as probe:
            yield server, probe, domain
    finally:
        server.close()


def _request(prefix: str):
    from rcl_interfaces.srv import ListParameters
    return ListParameters.Request(prefixes=[prefix])


def test_a_lost_first_answer_is_made_good_by_the_handshake():
    """The server never answers the first request it takes. The old probe sent the one
    request and waited out its timeout; this one's handshake is answered by a later
    request, and the request that does work is sent once and answered."""
    from rcl_interfaces.srv import ListParameters
    with _graph(drop=1) as (server, probe, _):
        resp = probe.call(ListParameters, SERVICE, _request("work"), timeout=60)
        assert list(resp.result.names) == ["answer:work"]
        assert server.taken.count(["work"]) == 1, server.taken
        # the dropped one was a handshake request (no prefixes), and a later one answered
        assert server.dropped == [[]], server.dropped
        assert server.taken.count([]) >= 2, server.taken


def test_a_server_that_answered_gets_no_handshake_and_a_new_one_does():
    """Once a server has answered this client, calls go to it straight; a server that
    replaces it (another endpoint) is handshaken first, even when it drops a request."""
    from rcl_interfaces.srv import ListParameters
    with _graph(drop=0) as (server, probe, domain):
        assert probe.call(ListParameters, SERVICE, _request("a"), timeout=60)
        assert probe.handshake(ListParameters, SERVICE, timeout=60) == 0
        assert probe.call(ListParameters, SERVICE, _request("b"), timeout=60)
        assert [p for p in server.taken if p] == [["a"], ["b"]], server.taken
        assert server.taken.count([]) >= 1, server.taken
        server.close()
        probe._wait(lambda: not probe.client(ListParameters, SERVICE).service_is_ready(),
                    60, "the first server to leave the graph")
        second = _Server(domain, "second_server", drop=1)
        try:
            resp = probe.call(ListParameters, SERVICE, _request("c"), timeout=60)
            assert list(resp.result.names) == ["answer:c"]
            assert second.dropped == [[]], second.dropped
            assert second.taken.count(["c"]) == 1, second.taken
        finally:
            second.close()


_KILLED_SERVER = """
import sys
import rclpy
from rcl_interfaces.srv import ListParameters
rclpy.init()
node = rclpy.create_node("killed_server")
def serve(req, resp):
    resp.result.names = [f"answer:{p}" for p in req.prefixes]
    return resp
node.create_service(ListParameters, sys.argv[1], serve)
print("ready", flush=True)
rclpy.spin(node)
"""


def test_a_killed_server_listed_beside_its_successor_vouches_for_nothing():
    """A server killed (SIGKILL, its own process) stays listed for its discovery lease.
    Its answers must not vouch for its successor: the successor is handshaken first,
    and here it drops that first request, so a probe that took the killed server's word
    (any listed server answered, the old rule) sends the work request unmatched."""
    import subprocess
    import sys

    from rcl_interfaces.srv import ListParameters

    from sounding_ros.app.processes import local_dds_env
    from sounding_ros.ros.service_match import servers_of
    with _graph(drop=0) as (first, probe, domain):
        first.close()                # the in-process one leaves; a process of its own
        probe._wait(lambda: not probe.client(ListParameters, SERVICE).service_is_ready(),
                    60, "the in-process server to leave the graph")
        env = local_dds_env(domain)
        # Fast DDS's default lease (20 s), not the graph's 3 s: the killed server stays
        # listed long after the kill whatever this machine's speed
        env.pop("FASTRTPS_DEFAULT_PROFILES_FILE", None)
        proc = subprocess.Popen([sys.executable, "-c", _KILLED_SERVER, SERVICE],
                                env=env, stdout=subprocess.PIPE, text=True)
        second = None
        try:
            assert proc.stdout is not None and proc.stdout.readline().strip() == "ready"
            resp = probe.call(ListParameters, SERVICE, _request("a"), timeout=60)
            assert list(resp.result.names) == ["answer:a"]
            (killed,) = servers_of(probe.node, probe.client(ListParameters,
                                                            SERVICE).service_name)
            second = _Server(domain, "successor", drop=1)
            probe._wait(lambda: len(servers_of(probe.node, SERVICE) or ()) == 2, 60,
                        "both servers listed")
            proc.kill()
            assert proc.wait(30) == -9
            # the killed one is still listed (its lease has 20 s to run): the case
            assert killed in (servers_of(probe.node, SERVICE) or ())
            resp = probe.call(ListParameters, SERVICE, _request("c"), timeout=60)
            assert list(resp.result.names) == ["answer:c"]
            assert second.dropped == [[]], second.dropped
            assert second.taken.count(["c"]) == 1, second.taken
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.wait(30)
            if second is not None:
                second.close()
