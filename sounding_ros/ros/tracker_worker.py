"""The flight tracker's worker, ROS side: off the measurement path, the IIP with drag (at
most every ``drag_iip_period_s``), the fall model's spread and each body's landing
forecast under the planned sequence (at most every ``landing_period_s`` of wall time: an
accelerated rehearsal does not multiply its cost), published latched on
``tracking/landing_forecast`` (docs/tracking.md, sections 9 and 10). The loop is
``ros/tracker_loop.py``'s; its work is done in a process of its own
(``tracking/worker_kernel.py``; ``worker_process: false``, in the node's).

The plan the forecast follows is the nominal mission at the launcher setting: the
graph's latest launch solution when one came before lift-off, else the node's
parameters (said on ``~/status`` as assumed). It is flown again in each new
environment (a new wind profile) before the next forecast.
"""

from __future__ import annotations

from collections.abc import Callable

from rclpy.node import Node
from sounding_ros_interfaces.msg import BodyLandingForecast, LandingPoint, LaunchSolution
from sounding_ros_interfaces.msg import LandingForecast as LandingForecastMsg
from std_msgs.msg import Header

from sounding_ros.ros.convert import stamp_ns, stamp_to_msg
from sounding_ros.ros.geo import FRAME_ID
from sounding_ros.ros.qos import LATCHED
from sounding_ros.ros.status import StatusReporter
from sounding_ros.ros.tracker_core import TrackerCore
from sounding_ros.ros.tracker_loop import FallWorker
from sounding_ros.tracking.filter import SeparatedBody
from sounding_ros.tracking.landing import LandingForecast
from sounding_ros.tracking.worker_kernel import (
    DragFall,
    KernelProcess,
    LocalKernel,
    PlanInfo,
    SpreadStep,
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
    """The plan's launcher setting and the forecasts' publisher (the plan is flown, and
    the forecasts made, in the worker's kernel)."""

    def __init__(self, node: Node, status: StatusReporter, setting: LauncherSetting) -> None:
        self._status = status
        self.setting = setting
        self.pub = node.create_publisher(LandingForecastMsg, LANDING_TOPIC, LATCHED)
        self.last: LandingForecast | None = None
        status.values["landing plan"] = setting.describe()

    def set_setting(self, setting: LauncherSetting) -> None:
        self.setting = setting
        self._status.values["landing plan"] = setting.describe()

    def publish(self, f: LandingForecast, liftoff_s: float) -> None:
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
    """The worker loop (``FallWorker``) with the node as its sink: each result
    published or set, each failure said on ``~/status``; the loop goes on."""

    def __init__(self, core: TrackerCore, status: StatusReporter,
                 forecaster: LandingForecaster, rocket: Rocket, tracked_body: str,
                 liftoff_s: Callable[[], float], drag_period_s: float,
                 landing_period_s: float, spread_period_s: float = 5.0,
                 in_process: bool = False, logger=None,
                 on_plan: Callable[[SeparatedBody | None], None] | None = None) -> None:
        self.status, self.forecaster, self.logger = status, forecaster, logger
        self.liftoff_s, self._on_plan = liftoff_s, on_plan
        kernel = (LocalKernel if in_process else KernelProcess)(rocket, tracked_body)
        status.values["worker"] = ("in the node's process" if in_process else
                                   f"a process of its own (pid {kernel.process_id})")
        status.values["ellipse"] = "the state's alone (no spread of the fall's model yet)"
        self.loop = FallWorker(core, kernel, self, drag_period_s, landing_period_s,
                               spread_period_s)
        self.loop.start()

    def wake(self) -> None:
        self.loop.wake()

    def stop(self) -> None:
        self.loop.stop()

    # -- the loop's sink --------------------------------------------------------------
    def setting(self) -> tuple[float, float]:
        s = self.forecaster.setting
        return (s.elevation_deg, s.azimuth_deg)

    def error(self, kind: str, text: str) -> None:
        self.status.error(kind, text)
        if kind == "worker_process_died":
            self.status.values["worker"] = text

    def plan(self, info: PlanInfo) -> None:
        pid = self.loop.kernel.process_id        # the kernel's first plan, or a restart's
        died = self.loop.deaths
        self.status.values["worker"] = (
            f"a process of its own (pid {pid}" + (
                f"; started {self.loop.kernel.starts} times: {died} died" if died else "")
            + ")" if pid is not None else "in the node's process" + (
                f" (its own process died {died} times)" if died else ""))
        if not info.ok:
            self.status.error("landing_plan_failed", f"the planned mission at "
                              f"{self.forecaster.setting.describe()} cannot be flown: "
                              f"{info.reason}; no landing forecast")
            return
        if self._on_plan is not None:
            self._on_plan(info.separated)

    def spread(self, step: SpreadStep, fall: DragFall) -> None:
        sp = step.spread
        if sp is not None and self.logger is not None:   # exact, for a replay
            self.logger.info(f"fall spread of {sp.time_s!r} s: "
                             f"{[float(x) for x in sp.covariance_en_m2.ravel()]!r}")
        self.status.values["ellipse"] = (
            "the state's alone: the fall model's spread could not be had (fewer than 3 "
            f"of its draws landed at {fall.time_s:.2f} s)" if sp is None else
            f"the state's and the fall model's ({sp.draws} draws of the uncertainty "
            f"model by {sp.time_s:.2f} s, {sp.compute_s:.2f} s"
            + (f"; {sp.reason}" if sp.reason else "") + ")")

    def forecast(self, forecast: LandingForecast) -> None:
        self.forecaster.publish(forecast, self.liftoff_s())
