"""A service's servers in the graph, and how long a handshake waits for an answer.

A server the graph lists may not yet have matched a client both ways: DDS discovery is
per direction, and a request, or its answer, sent before the match is lost
(ros2/rmw_connextdds#132 describes the race; rclpy's server logs "failed to send
response (timeout)"). The wind compensator (``ServiceEvaluator._handshake``) and the
graph probe (``GraphProbe.handshake``) send a request that costs nothing, again after a
growing pause, until a server answers; then a request that does work is sent once.
"""

from __future__ import annotations

from typing import Any

from rclpy.node import Node
from sounding_ros_interfaces.srv import SimulateTrajectory

__all__ = ["HANDSHAKE_FIRST_PAUSE_S", "HANDSHAKE_MAX_PAUSE_S", "HANDSHAKE_WIND_ID",
           "handshake_request", "servers_of", "all_answered"]

#: The simulator's handshake request (:func:`handshake_request`): a valid setting naming
#: a wind no simulator keeps, answered with ``unknown_wind``, nothing flown, no error said.
HANDSHAKE_WIND_ID = "handshake"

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


def handshake_request(srv_type: Any) -> Any:
    """A request to ``srv_type``'s servers that costs nothing: for the trajectory
    simulator, a valid setting with the wind :data:`HANDSHAKE_WIND_ID` (a default request,
    elevation 0, would be refused as a bad request and said as an error on its status);
    for any other service its default request (for the parameter services, an empty
    list)."""
    if srv_type is SimulateTrajectory:
        return SimulateTrajectory.Request(elevation_deg=45.0, ascent_only=True,
                                          wind_id=HANDSHAKE_WIND_ID)
    return srv_type.Request()


def all_answered(servers: frozenset[bytes], answered: set[bytes] | None) -> bool:
    """Whether every server listed has answered the client. Not any one: a server
    killed (``kill -9``) stays listed beside its successor until its discovery lease runs
    out, and its answers would vouch for a successor that has not matched yet."""
    return bool(answered) and servers <= answered
