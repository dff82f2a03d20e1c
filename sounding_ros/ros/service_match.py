"""A service's servers in the graph, and how long a handshake waits for an answer.

A server the graph lists may not yet have matched a client both ways: DDS discovery is
per direction, and a request, or its answer, sent before the match is lost
(ros2/rmw_connextdds#132 describes the race; rclpy's server logs "failed to send
response (timeout)"). The wind compensator (``ServiceEvaluator._handshake``) and the
graph probe (``GraphProbe.handshake``) send a request that costs nothing, again after a
growing pause, until a server answers; then a request that does work is sent once.
"""

from __future__ import annotations

from rclpy.node import Node

__all__ = ["HANDSHAKE_FIRST_PAUSE_S", "HANDSHAKE_MAX_PAUSE_S", "servers_of"]

#: The first pause before the handshake's request is sent once more; doubled each time
#: up to the cap. Not a tolerance: every request sent stays awaited, so a slow answer
#: only costs a few more handshake requests.
HANDSHAKE_FIRST_PAUSE_S = 0.25
HANDSHAKE_MAX_PAUSE_S = 2.0


def servers_of(node: Node, service_name: str) -> frozenset[bytes] | None:
    """The endpoint ids of ``service_name``'s servers in ``node``'s graph now: the readers
    of the DDS topic they take requests on (rmw's naming, ``rq<name>Request``). None when
    the graph lists none (an rmw that names a service's topics otherwise: then only
    whether one is there is known, ``Client.service_is_ready``)."""
    try:
        found = node.get_subscriptions_info_by_topic(f"rq{service_name}Request",
                                                     no_mangle=True)
    except Exception:  # noqa: BLE001 - a graph query during shutdown
        return None
    return frozenset(bytes(i.endpoint_gid) for i in found) or None
