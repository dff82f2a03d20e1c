"""The wind compensation's evaluator on the graph: each simulation the method needs
(``sounding_ros.planning.compensation``) is a request to the trajectory simulator's
service (``/trajectory/simulate``).

Each wind crosses to the simulator once per solution (then it is named by the
``wind_id`` answered); a ``busy`` answer is asked again after a growing pause; a
simulator that leaves the graph mid-request fails over at once (its requests are sent
again, with their wind, once one serves and has answered a handshake request); a goal's
cancel, a newer wind waiting while the simulator is away, or the node's shutdown end the
work at the next request. The ``wind_compensator`` node runs its solutions through it.
"""

from __future__ import annotations

import copy
import math
import threading
import time
import weakref
from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np
import rclpy
from rclpy.client import Client
from rclpy.node import Node
from sounding_ros_interfaces.msg import WindProfile as WindProfileMsg
from sounding_ros_interfaces.srv import SimulateTrajectory

from sounding_ros.env.environment import Environment
from sounding_ros.env.wind import WindProfile
from sounding_ros.planning.compensation import CompensationSettings, curve_environment
from sounding_ros.ros.convert import wind_to_msg
from sounding_ros.ros.service_match import (
    HANDSHAKE_FIRST_PAUSE_S,
    HANDSHAKE_MAX_PAUSE_S,
    all_answered,
    handshake_request,
    servers_of,
)
from sounding_ros.sim.mission import MissionOptions

if TYPE_CHECKING:
    from sounding_ros.planning.compensation import Evaluator

__all__ = ["ServiceEvaluator", "SimulatorUnavailable", "Cancelled", "Superseded"]


class SimulatorUnavailable(RuntimeError):
    pass


class Cancelled(RuntimeError):
    """The goal this computation serves was cancelled."""


class Superseded(RuntimeError):
    """A newer wind (or new settings) came while the simulator was away: the solution
    it was computing is dropped for that one."""


#: Said, not decided: after this many handshake requests unanswered (about 16 s of
#: growing pauses), a warning names the wait; and after a request unanswered for this
#: long (a flight takes well under a second; seconds on a loaded machine), another.
#: Neither ends the wait, which ``service_timeout_s`` bounds.
HANDSHAKE_SAY_AFTER = 10
REQUEST_SAY_AFTER_S = 30.0


class _ServerGone(Exception):
    """Every simulator a request was sent to has left the graph: no answer will come."""


# The servers (endpoint ids, ServiceEvaluator._servers) that have answered each client:
# a request to them needs no handshake. Per client, so that the node's later solutions
# (each an evaluator of its own) and its threads share it.
_answered_by: weakref.WeakKeyDictionary[Client, set[bytes]] = weakref.WeakKeyDictionary()
_answered_lock = threading.Lock()


class ServiceEvaluator:
    """The compensation's evaluator, running each simulation on the service.

    ``env`` is the solution's environment, ``msg`` the wind profile it came from, as
    received (T, p, rho and all); ``running()`` false (the node is shutting down) ends
    the work at the next request."""

    def __init__(self, node: Node, client: Client, settings: CompensationSettings,
                 timeout_s: float, env: Environment, msg: WindProfileMsg, *,
                 running: Callable[[], bool] = lambda: True) -> None:
        self.node, self.client, self.s, self.timeout_s = node, client, settings, timeout_s
        self.env, self.msg, self.running = env, msg, running
        self.count = 0
        self.busy_answers = 0
        self._lock = threading.Lock()
        self._rocket_id: str | None = None
        self.cancelled: Callable[[], bool] = lambda: False   # a goal's cancel ends the work
        self.on_simulation: Callable[[int], None] | None = None   # with the count, after each
        # each wind crosses to the simulator once per solution: after the first answer,
        # requests name it by the wind_id the simulator gave. Keyed by content:
        # "solution" (self.msg) or an environment's fingerprint (the weighting curve's
        # standard-air winds, each message built once)
        self._msgs: dict[str, WindProfileMsg] = {}
        self._wind_ids: dict[str, str] = {}
        self.winds_resent = 0               # unknown_wind answers (a restarted simulator)
        # fail-over: ``superseded`` says a newer wind waits (checked while the simulator
        # is away); ``on_lost`` and ``on_back`` are told when requests fail over and
        # when a simulator serves again
        self.superseded: Callable[[], bool] = lambda: False
        self.on_lost: Callable[[], None] | None = None
        self.on_back: Callable[[], None] | None = None
        self._abandoned = False             # superseded: every call ends at once

    def _call(self, req: SimulateTrajectory.Request, wind: str
              ) -> SimulateTrajectory.Response:
        """One simulation on the service. A ``busy`` answer (the simulator's queue is full,
        other clients are using it) is asked again after a growing pause, up to the
        service timeout; each busy answer is counted. ``wind`` is the key of the
        request's wind (:meth:`_request`): an ``unknown_wind`` answer is asked again with
        the wind itself, and the id answered is kept for the next requests."""
        deadline = time.monotonic() + self.timeout_s
        pause = 0.02
        while True:
            try:
                resp = self._call_once(req, deadline)
            except _ServerGone:
                self._fail_over(req, wind)
                deadline = time.monotonic() + self.timeout_s   # afresh, on the new one
                continue
            if resp.unknown_wind and req.wind_id:
                with self._lock:
                    self._wind_ids.pop(wind, None)
                    self.winds_resent += 1
                req.wind, req.wind_id = self._wind_msg(wind), ""
                continue
            if not resp.busy:
                break
            with self._lock:
                self.busy_answers += 1
            if time.monotonic() + pause > deadline:
                raise SimulatorUnavailable(f"{self.client.service_name} stayed busy for "
                                           f"{self.timeout_s:g} s ({resp.message})")
            if self._stopping():
                raise self._stop_reason()
            time.sleep(pause)
            pause = min(2 * pause, 1.0)
        with self._lock:
            if resp.rocket_id and self._rocket_id and resp.rocket_id != self._rocket_id:
                # a simulator that came back with another rocket: nothing flown so far
                # holds for it
                raise SimulatorUnavailable(
                    f"{self.client.service_name} now flies {resp.rocket_id}, not "
                    f"{self._rocket_id} as when the solution began: solving again")
            self.count += 1
            self._rocket_id = resp.rocket_id or self._rocket_id
            if resp.wind_id:
                self._wind_ids[wind] = resp.wind_id
            n = self.count
        if self.on_simulation is not None:
            self.on_simulation(n)
        return resp

    def _stopping(self) -> bool:
        return (self._abandoned or self.cancelled()
                or not rclpy.ok(context=self.node.context) or not self.running())

    def _stop_reason(self) -> Exception:
        if self._abandoned:
            return Superseded("a newer wind came while the simulator was away")
        return Cancelled("cancelled") if self.cancelled() else \
            SimulatorUnavailable("shutting down")

    def _servers(self) -> frozenset[bytes] | None:
        """The endpoint ids of the service's servers in the graph now (:func:`servers_of`)."""
        return servers_of(self.node, self.client.service_name)

    def _gone(self, sent_to: frozenset[bytes] | None) -> bool:
        """Every server that was there when the request was sent has left the graph
        (none is left, or only others that never saw it: a simulator restarted before
        the old one's lease ran out)."""
        if not self.client.service_is_ready():
            return True
        if sent_to is None:
            return False
        now = self._servers()
        return now is not None and not (sent_to & now)

    def _check_superseded(self) -> None:
        if self.superseded():
            self._abandoned = True          # the other threads' calls end too
            raise self._stop_reason()

    def _wait_for_server(self, deadline: float, why: str = "") -> None:
        """Returns once the service has a server; a newer wind waiting meanwhile ends
        the solution (Superseded)."""
        while not self.client.service_is_ready():
            if self._stopping():
                raise self._stop_reason()
            self._check_superseded()
            if time.monotonic() > deadline:
                raise SimulatorUnavailable(f"{self.client.service_name} is not available"
                                           + why)
            time.sleep(0.05)

    def _fail_over(self, req: SimulateTrajectory.Request, wind: str) -> None:
        """A request whose simulator is gone: reported, then, once one serves again
        (the newer wind waiting being solved instead, if one came), made ready to be
        sent again with its wind (a restarted simulator keeps none)."""
        with self._lock:
            self._wind_ids.clear()
        req.wind, req.wind_id = self._wind_msg(wind), ""
        if self.on_lost is not None:
            self.on_lost()
        self._check_superseded()
        deadline = time.monotonic() + self.timeout_s
        why = f": it went away mid-solution and did not come back in {self.timeout_s:g} s"
        self._wait_for_server(deadline, why)
        self._handshake(deadline, why)
        self._check_superseded()

    def _answered(self, servers: frozenset[bytes] | None) -> None:
        """``servers`` have answered this client: matched both ways."""
        if servers:
            with _answered_lock:
                _answered_by.setdefault(self.client, set()).update(servers)

    def _known(self, servers: frozenset[bytes] | None, *, strict: bool = False) -> bool:
        """Whether every one of ``servers`` has answered this client (one killed stays
        listed beside its successor for its lease: :func:`all_answered`). Taken as yes
        before any server has answered this client: the handshake is for a server that
        replaced one (its first request at the node's start goes unchecked, as before:
        lost, it waits out ``service_timeout_s`` and the solution is tried again). When
        the graph lists no server (None: the client can see one that the graph's
        endpoint list does not name yet, or an rmw that names a service's topics
        otherwise) nothing is known, and after a replacement that means a handshake.
        ``strict``: answers from ``servers`` themselves, nothing taken."""
        with _answered_lock:
            seen = _answered_by.get(self.client)
            if servers is None:
                return not strict and not seen
            return (not seen and not strict) or all_answered(servers, seen)

    def _handshake(self, deadline: float, why: str) -> None:
        """Returns once a simulator has answered this client: after a fail-over, and
        before the first request to a server that replaced one (:meth:`_known`).

        A simulator the graph lists may not yet have matched this client both ways:
        DDS discovery is per direction, and a request, or its answer, sent before the
        match is lost (ros2/rmw_connextdds#132 describes the race). The request sent
        again would then wait out ``service_timeout_s`` on a simulator that is serving
        (a clean-clone CI pass saw it: 240 s, no answer). So a request that costs
        nothing (:func:`handshake_request`) is sent, and sent again after a growing
        pause, until any of them is answered; every one sent stays awaited."""
        probe = handshake_request(SimulateTrajectory)
        answered = threading.Event()
        futures: list = []
        pause = HANDSHAKE_FIRST_PAUSE_S
        t0 = time.monotonic()
        try:
            while not answered.is_set():
                if self._stopping():
                    raise self._stop_reason()
                self._wait_for_server(deadline, why)
                future = self.client.call_async(probe)
                future.add_done_callback(lambda _f: answered.set())
                futures.append(future)
                if len(futures) == HANDSHAKE_SAY_AFTER:
                    servers = self._servers()
                    self.node.get_logger().warning(
                        f"{self.client.service_name}: {len(futures) - 1} handshake "
                        f"requests unanswered in {time.monotonic() - t0:.1f} s "
                        f"({len(servers) if servers else 'no'} server(s) listed); "
                        "still asking")
                until = time.monotonic() + pause
                while not answered.wait(0.05) and time.monotonic() < until:
                    if len(futures) > 1 and self._known(self._servers(), strict=True):
                        answered.set()      # another thread's handshake, or request
                        break
                    if self._stopping():
                        raise self._stop_reason()
                    self._check_superseded()
                    if time.monotonic() > deadline:
                        raise SimulatorUnavailable(f"{self.client.service_name} answered "
                                                   f"no request" + why)
                pause = min(2 * pause, HANDSHAKE_MAX_PAUSE_S)
            self._answered(self._servers())
            if len(futures) > 1:        # said: the race above, or a queue ahead of it
                self.node.get_logger().info(
                    f"{self.client.service_name}: a handshake answered after "
                    f"{len(futures)} requests in {time.monotonic() - t0:.1f} s (the first "
                    "not answered within its pause)")
        finally:
            for future in futures:
                if not future.done():
                    self.client.remove_pending_request(future)

    def _call_once(self, req: SimulateTrajectory.Request, deadline: float
                   ) -> SimulateTrajectory.Response:
        if self._stopping():       # cancelled or shutting down: send nothing new
            raise self._stop_reason()
        self._wait_for_server(deadline)
        sent_to = self._servers()
        shaken = not self._known(sent_to)
        if shaken:                          # a server new to this client: matched first
            self._handshake(deadline, "")
            sent_to = self._servers()
        done = threading.Event()
        future = self.client.call_async(req)
        future.add_done_callback(lambda _f: done.set())
        # wait in short slices: a shutdown must not wait out the service timeout (the
        # pattern search's worker threads are joined when the process exits), nor a
        # request the simulator it was sent to will never answer (killed)
        t_sent, said = time.monotonic(), False
        while not done.wait(0.1):
            if self._stopping():
                self.client.remove_pending_request(future)
                raise self._stop_reason()
            if not said and time.monotonic() - t_sent > REQUEST_SAY_AFTER_S:
                said = True
                self.node.get_logger().warning(
                    f"a request to {self.client.service_name} unanswered for "
                    f"{REQUEST_SAY_AFTER_S:g} s (sent to "
                    f"{len(sent_to) if sent_to else 'an unlisted'} server(s), "
                    f"{'handshaken' if shaken else 'no handshake'}); still waiting, up "
                    f"to {self.timeout_s:g} s")
            if time.monotonic() > deadline:
                self.client.remove_pending_request(future)
                raise SimulatorUnavailable(f"{self.client.service_name} did not answer in "
                                           f"{self.timeout_s:g} s")
            if self._gone(sent_to):
                self.client.remove_pending_request(future)
                if future.done():
                    break                   # answered after all
                raise _ServerGone()
        resp = future.result()
        if resp is None:
            raise SimulatorUnavailable(f"{self.client.service_name} call failed")
        self._answered(sent_to)
        if self.on_back is not None:
            self.on_back()                  # a simulator answers (said once after a loss)
        return resp

    def _wind_msg(self, wind: str) -> WindProfileMsg:
        if wind == "solution":
            return self.msg
        with self._lock:
            return self._msgs[wind]

    def _request(self, elev: float, az: float, env: Environment | None, *,
                 ascent_only: bool) -> tuple[SimulateTrajectory.Request, str]:
        """The request to fly ``env`` and the key of its wind: the received message for
        the solution's own environment ("solution"), else the environment's wind over its
        site in standard air (the weighting curve's flights, ``curve_environment`` for
        None; keyed by the environment's fingerprint); by its ``wind_id`` once the
        simulator gave one."""
        req = SimulateTrajectory.Request()
        req.elevation_deg = float(elev)
        req.azimuth_deg = float(az)
        if env is self.env:
            wind = "solution"
        else:
            env = env or curve_environment(self.env)
            if math.isfinite(env.atmosphere.top_m):
                raise ValueError("only the solution's own environment may carry a "
                                 "measured atmosphere")
            wind = env.fingerprint()
            with self._lock:
                if wind not in self._msgs:
                    self._msgs[wind] = wind_to_msg(env.wind or WindProfile.calm(), env.site)
        return self._request_for(req, wind, ascent_only=ascent_only), wind

    def _request_for(self, req: SimulateTrajectory.Request, wind: str, *,
                     ascent_only: bool) -> SimulateTrajectory.Request:
        """``req`` flying the wind kept under the key ``wind``: by its ``wind_id`` once
        the simulator gave one, else the message itself."""
        with self._lock:
            wid = self._wind_ids.get(wind)
        if wid:
            req.wind_id = wid
        else:
            req.wind = self._wind_msg(wind)
        req.ascent_only = ascent_only
        if ascent_only:
            req.separation_trigger = SimulateTrajectory.Request.TRIGGER_DYNAMIC_PRESSURE
            req.separation_value = float(self.s.target_q_pa)
        return req

    def fingerprint(self) -> str:
        if self._rocket_id is None:
            req, wind = self._request(85.0, 0.0, None, ascent_only=True)
            req.separation_trigger = SimulateTrajectory.Request.TRIGGER_TIME
            req.separation_value = 1.0
            self._call(req, wind)
        return self._rocket_id or "unknown"

    def at_target_q(self, elev: float, az: float, env: Environment | None) -> dict:
        resp = self._call(*self._request(elev, az, env, ascent_only=True))
        s = resp.summary
        if not resp.success or math.isnan(s.separation_altitude_m):
            return {"altitude_m": math.nan, "gamma_deg": math.nan, "psi_deg": math.nan}
        return {"altitude_m": s.separation_altitude_m,
                "gamma_deg": s.separation_flight_path_deg, "psi_deg": s.separation_heading_deg}

    def impact(self, elev: float, az: float, env: Environment | None) -> np.ndarray:
        resp = self._call(*self._request(elev, az, env, ascent_only=False))
        p = (resp.summary.sonde_landing if self.s.impact_body == "sonde"
             else resp.summary.motor_landing)
        return np.array([p.east_m, p.north_m])

    def mission(self, elev: float, az: float, env: Environment, *,
                with_history: bool = False) -> SimulateTrajectory.Response:
        """The mission flown at the setting (the landing points, the summary; its record
        with ``with_history``)."""
        req, wind = self._request(elev, az, env, ascent_only=False)
        req.with_history = with_history
        return self._call(req, wind)

    def reference(self, elev: float, az: float, *, calm: bool
                  ) -> SimulateTrajectory.Response:
        """The simulator's answer (with its record) for a reference ascent of the report:
        the setting to apogee in the solution's wind, or in its air with every layer's
        wind set to zero (``calm``), the target q among the reported crossings."""
        wind: str
        if calm:
            wind = "solution_calm"
            with self._lock:
                if wind not in self._msgs:
                    m = copy.deepcopy(self.msg)
                    for layer in m.layers:
                        layer.wind_east_mps = layer.wind_north_mps = 0.0
                        layer.wind_up_mps = 0.0
                    self._msgs[wind] = m
            req = self._request_for(SimulateTrajectory.Request(
                elevation_deg=float(elev), azimuth_deg=float(az)), wind, ascent_only=True)
        else:
            req, wind = self._request(elev, az, self.env, ascent_only=True)
        req.separation_trigger = SimulateTrajectory.Request.TRIGGER_DEFAULT
        req.separation_value = math.nan
        req.q_crossings_pa = sorted(set(MissionOptions().flight.q_crossings_pa)
                                    | {float(self.s.target_q_pa)}, reverse=True)
        req.with_history = True
        return self._call(req, wind)


if TYPE_CHECKING:   # mypy: the service's evaluator is the compensation's Evaluator
    _AN_EVALUATOR: type[Evaluator] = ServiceEvaluator
