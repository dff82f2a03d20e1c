"""The flight tracker's worker thread: off the measurement path, the IIP with drag (at
most every ``drag_iip_period_s``) and each body's landing forecast under the planned
sequence (at most every ``landing_period_s`` of wall time: an accelerated rehearsal does
not multiply its cost), published latched on
``tracking/landing_forecast`` (docs/tracking.md, sections 9 and 10).

The plan the forecast follows is the nominal mission at the launcher setting: the
graph's latest launch solution when one came before lift-off, else the node's
parameters (said on ``~/status`` as assumed). It is flown again in each new
environment (a new wind profile) before the next forecast.
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable

from rclpy.node import Node
from sounding_ros_interfaces.msg import BodyLandingForecast, LandingPoint, LaunchSolution
from sounding_ros_interfaces.msg import LandingForecast as LandingForecastMsg
from std_msgs.msg import Header

from sounding_ros.env.environment import Environment
from sounding_ros.errors import ConfigError, FlightError
from sounding_ros.ros.convert import stamp_ns, stamp_to_msg
from sounding_ros.ros.geo import FRAME_ID
from sounding_ros.ros.qos import LATCHED
from sounding_ros.ros.status import StatusReporter
from sounding_ros.ros.tracker_core import TrackerCore, compute_fall
from sounding_ros.sim.mission import simulate_mission
from sounding_ros.tracking.fall_spread import SpreadAccumulator
from sounding_ros.tracking.iip import TrackState
from sounding_ros.tracking.landing import (
    LandingForecast,
    PlannedSequence,
    forecast_landings,
    separated_iip,
)
from sounding_ros.vehicle.rocket import Rocket

__all__ = ["LANDING_TOPIC", "LauncherSetting", "LandingForecaster", "TrackerWorker",
           "forecast_to_msg", "take_launch_solution"]

LANDING_TOPIC = "tracking/landing_forecast"


class LauncherSetting:
    """The launcher setting the plan follows, and where it came from."""

    def __init__(self, elevation_deg: float, azimuth_deg: float, source: str) -> None:
        self.elevation_deg, self.azimuth_deg = float(elevation_deg), float(azimuth_deg)
        self.source = source

    def describe(self) -> str:
        return (f"{self.elevation_deg:.2f} deg elevation, {self.azimuth_deg:.2f} deg "
                f"azimuth ({self.source})")


def forecast_to_msg(f: LandingForecast, liftoff_s: float,
                    setting: LauncherSetting) -> LandingForecastMsg:
    """A forecast as its message (NaN where unknown)."""
    msg = LandingForecastMsg(
        header=Header(stamp=stamp_to_msg(liftoff_s + f.time_s), frame_id=FRAME_ID),
        liftoff_stamp_s=float(liftoff_s), time_since_liftoff_s=float(f.time_s),
        reason=f.reason, compute_s=float(f.compute_s),
        elevation_deg=setting.elevation_deg, azimuth_deg=setting.azimuth_deg,
        plan_source=setting.source)
    for b in f.bodies:
        msg.bodies.append(BodyLandingForecast(
            body=b.body, status=b.status.value, reason=b.reason, descent_mode=b.mode,
            from_time_since_liftoff_s=float(b.from_time_s),
            landing=LandingPoint(time_s=float(b.landing_time_s), east_m=float(b.east_m),
                                 north_m=float(b.north_m),
                                 latitude_deg=float(b.latitude_deg),
                                 longitude_deg=float(b.longitude_deg))))
    return msg


class LandingForecaster:
    """The plan (flown once per environment and setting) and the forecasts from it."""

    def __init__(self, node: Node, status: StatusReporter, rocket: Rocket,
                 setting: LauncherSetting, tracked_body: str,
                 on_plan: Callable[[PlannedSequence], None] | None = None) -> None:
        self._status, self.rocket, self.tracked_body = status, rocket, tracked_body
        self._on_plan = on_plan
        self.setting = setting
        self.pub = node.create_publisher(LandingForecastMsg, LANDING_TOPIC, LATCHED)
        #: (the environment, its plan; None: it could not be flown)
        self._plan: tuple[Environment, PlannedSequence | None] | None = None
        self.last: LandingForecast | None = None
        status.values["landing plan"] = setting.describe()

    def set_setting(self, setting: LauncherSetting) -> None:
        self.setting, self._plan = setting, None
        self._status.values["landing plan"] = setting.describe()

    def plan(self, env: Environment) -> PlannedSequence | None:
        """The planned mission's timeline in ``env`` (None: it cannot be flown, said)."""
        if self._plan is not None and self._plan[0] is env:
            return self._plan[1]
        s = self.setting
        try:
            mission = simulate_mission(self.rocket, env, elevation_deg=s.elevation_deg,
                                       azimuth_deg=s.azimuth_deg)
        except (FlightError, ConfigError, ValueError, RuntimeError) as exc:
            self._status.error("landing_plan_failed", f"the planned mission at "
                               f"{s.describe()} cannot be flown: {exc}; no landing "
                               "forecast")
            self._plan = (env, None)
            return None
        plan = PlannedSequence.of(mission)
        self._plan = (env, plan)
        if self._on_plan is not None:
            self._on_plan(plan)
        return plan

    def run(self, state: TrackState, env: Environment, liftoff_s: float) -> None:
        plan = self.plan(env)
        if plan is None:
            return
        f = forecast_landings(self.rocket, env, state, plan, previous=self.last,
                              tracked_body=self.tracked_body)
        self.last = f
        self.pub.publish(forecast_to_msg(f, liftoff_s, self.setting))
        self._status.values["landing forecast"] = f"at {f.time_s:.2f} s: " + "; ".join(
            f"{b.body} {b.status.value}" + (f" ({b.reason})" if b.reason else "")
            for b in f.bodies)


def take_launch_solution(msg: LaunchSolution, core: TrackerCore,
                         forecaster: LandingForecaster, status: StatusReporter, logger,
                         flying: bool) -> None:
    """A launch solution's launcher setting for the process model's rail axis and the
    plan: taken before lift-off only (a flying vehicle has its setting), said on
    ``~/status`` either way."""
    if not msg.success:
        status.values["launch solution"] = f"not taken (no solution: {msg.message})"
        return
    stamp = f"{stamp_ns(msg.header.stamp) / 1e9:.3f} s POSIX"
    setting = LauncherSetting(msg.elevation_deg, msg.azimuth_deg,
                              f"the launch solution of {stamp}")
    if flying or not core.set_launcher((setting.elevation_deg, setting.azimuth_deg)):
        status.values["launch solution"] = f"of {stamp} came after lift-off: not taken"
        return
    forecaster.set_setting(setting)
    status.values["launch solution"] = f"taken: {setting.describe()}"
    logger.info(f"launcher setting {setting.describe()}")


class TrackerWorker:
    """One thread: the newest state's fall with drag, and its landing forecast when
    due; each failure said on ``~/status``, the thread goes on."""

    def __init__(self, core: TrackerCore, status: StatusReporter,
                 forecaster: LandingForecaster, liftoff_s: Callable[[], float],
                 drag_period_s: float, landing_period_s: float,
                 spread_period_s: float = 5.0, logger=None) -> None:
        self.core, self.status, self.forecaster = core, status, forecaster
        self.logger = logger
        self.liftoff_s = liftoff_s
        self.drag_period_s, self.landing_period_s = drag_period_s, landing_period_s
        self.spread_period_s = spread_period_s
        self.acc = SpreadAccumulator()
        status.values["ellipse"] = "the state's alone (no spread of the fall's model yet)"
        self._wake, self._stop = threading.Event(), threading.Event()
        self._thread = threading.Thread(target=self._loop, name="tracker_worker",
                                        daemon=True)
        self._thread.start()

    def _separated_fall(self, st: TrackState):
        """``fly(rocket, env, state)``: the tracked body's IIP after its separation (its
        planned descent), or None while the vehicle is whole (or no plan is had)."""
        body = self.core.filter.separated
        if body is None or st.time_s < body.time_s:
            return None
        plan = self.forecaster.plan(self.core.env)
        if plan is None:
            return None
        return lambda rocket, env, s: separated_iip(rocket, plan, body.name, s, env)

    def _spread_draw(self, fall, fly) -> bool:
        """One draw of the fall model's spread from the fall's state; when it is the
        last of the spread, the spread set and said. True: a spread was completed."""
        try:
            sp = self.acc.add(self.core.rocket, fall.state, self.core.env, fall.drag,
                              None if fly is None else (
                                  lambda r, e: fly(r, e, fall.state)))
        except Exception as exc:  # noqa: BLE001 - the worker reports and goes on
            self.acc.restart()
            self.status.error("fall_spread_failed", f"the fall model's spread at "
                              f"{fall.time_s:.2f} s: {exc!r}")
            return True
        if self.acc.next_draw != 0:
            return False
        self.core.set_spread(sp)
        if sp is not None and self.logger is not None:   # exact, for a replay
            self.logger.info(f"fall spread of {sp.time_s!r} s: "
                             f"{[float(x) for x in sp.covariance_en_m2.ravel()]!r}")
        self.status.values["ellipse"] = (
            "the state's alone: the fall model's spread could not be had (fewer than 3 "
            f"of its draws landed at {fall.time_s:.2f} s)" if sp is None else
            f"the state's and the fall model's ({sp.draws} draws of the uncertainty "
            f"model by {sp.time_s:.2f} s, {sp.compute_s:.2f} s"
            + (f"; {sp.reason}" if sp.reason else "") + ")")
        return True

    def wake(self) -> None:
        self._wake.set()

    def stop(self) -> None:
        self._stop.set()
        self._wake.set()
        self._thread.join(timeout=5.0)

    def _loop(self) -> None:
        # (flight time; monotonic wall times)
        done, forecast_at, spread_at = -math.inf, -math.inf, -math.inf
        spread_mode = None        # the body the last spread's fall flew (None: whole)
        while not self._stop.is_set():
            self._wake.wait(timeout=1.0)
            self._wake.clear()
            if self._stop.is_set():
                return
            st = self.core.latest_state()
            if st is None or st.time_s <= done:
                continue
            fall, fly = None, self._separated_fall(st)
            try:
                fall = compute_fall(self.core.rocket, self.core.env, st,
                                    None if fly is None else (lambda s: fly(
                                        self.core.rocket, self.core.env, s)))
                self.core.set_fall(fall)
            except Exception as exc:  # noqa: BLE001 - the worker reports and goes on
                self.status.error("drag_iip_failed", f"the IIP with drag at "
                                  f"{st.time_s:.2f} s: {exc!r}")
            mode = None if fly is None else self.core.filter.separated
            if mode is not spread_mode:
                # the fall's body changed (the separation): the draws so far are of
                # another fall; the spread in force stays until the new one is in
                # (ImpactPrediction.fall_spread_age_s says how old it is)
                self.acc.restart()
                spread_at, spread_mode = -math.inf, mode
            if fall is not None and fall.drag.ok and (
                    self.acc.next_draw > 0
                    or time.monotonic() - spread_at >= self.spread_period_s):
                # one draw after each fall: a spread never holds up the next fall
                if self._spread_draw(fall, fly):
                    spread_at = time.monotonic()
            if time.monotonic() - forecast_at >= self.landing_period_s:
                try:
                    self.forecaster.run(st, self.core.env, self.liftoff_s())
                except Exception as exc:  # noqa: BLE001 - the worker reports, goes on
                    self.status.error("landing_forecast_failed", f"the landing forecast "
                                      f"at {st.time_s:.2f} s: {exc!r}")
                forecast_at = time.monotonic()
            done = st.time_s
            self._stop.wait(self.drag_period_s)
