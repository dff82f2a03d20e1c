"""flight_tracker: the vehicle's state from GNSS, its instantaneous impact point (IIP)
and where that stands against the range's limit lines.

It filters GNSS fixes (``tracking/gnss_fix``, sensor_msgs/NavSatFix with its covariance)
and velocities (``tracking/gnss_velocity``, geometry_msgs/TwistWithCovarianceStamped:
east/north/up in the local axes at the receiver) one at a time in the EKF of
``sounding_ros.tracking.filter`` (process model: the rocket's point mass with its
a-priori thrust, mass and drag, in the Environment of the latest ``wind/profile``; US
1976 and calm air at the site parameters until one comes). Times count from lift-off:
``liftoff_time_s`` (POSIX s), or, when 0, found from the first fixes off the launcher
(``tracking.filter.LiftoffDetector``). At every used measurement it publishes, latched:
``tracking/impact_prediction`` (ImpactPrediction: the IIP with drag, its ellipse, the
time to impact, its ground velocity, the vacuum IIP beside it, the state),
``tracking/range_safety`` (RangeSafetyStatus: inside or outside the range file's
polygons, the distance to the nearest limit line, the time to crossing it),
``tracking/iip_fix`` and ``tracking/vacuum_iip_fix`` (NavSatFix), ``tracking/markers``
(MarkerArray, frame ``launcher_enu``) and ``tracking/iip_geojson`` (foxglove_msgs/GeoJSON,
when installed); and "<node>: range safety" on ``/diagnostics``, ERROR when the IIP is
outside or will cross a limit within the range file's ``alarm_lead_time_s`` (an alarm to
a person, not an action). The IIP with drag (the 6-DoF fall, 12-100 ms) is computed by
a worker, in a process of its own (``worker_process``), at most every
``drag_iip_period_s`` and carried to each update through the state's change since
(``ros/tracker_core.py``), so an update costs milliseconds and shares no interpreter
lock with the falls. On the same worker, at most every ``landing_period_s``, each
body's landing under the planned sequence is forecast from the state
(``tracking/landing.py``) and published latched on ``tracking/landing_forecast``
(LandingForecast); the plan is the nominal mission at the launcher setting of the
latest ``mission/launch_solution`` taken before lift-off, else of
``nominal_elevation_deg``/``nominal_azimuth_deg`` (said on ~/status).
Every fault is reported on ``~/status`` and counted on /diagnostics, and the node goes
on: a NaN fix, one from the future, a jump (gated), a late or duplicate stamp, a gap
(bridged), a source silent for ``silence_timeout_s``, a bad wind profile.
"""

from __future__ import annotations

import math
import sys
import time
from dataclasses import replace

from geometry_msgs.msg import TwistWithCovarianceStamped
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from sensor_msgs.msg import NavSatFix
from sounding_ros_interfaces.msg import LaunchSolution, RadarTrack, Status
from sounding_ros_interfaces.msg import WindProfile as WindProfileMsg

from sounding_ros.env.environment import Environment, earth_from_parameters
from sounding_ros.env.site import LaunchSite
from sounding_ros.env.wind import WindError
from sounding_ros.paths import config_dir
from sounding_ros.ros.convert import environment_from_msg
from sounding_ros.ros.impact_msgs import measurement_from_fix, measurement_from_twist, stamp_s
from sounding_ros.ros.params import declare_parameters
from sounding_ros.ros.qos import LATCHED, LAUNCH_SOLUTION_TOPIC, WIND, WIND_TOPIC
from sounding_ros.ros.radar_input import (
    load_stations,
    measurement_from_radar_track,
    radar_source,
    radar_topics,
    station_paths,
    stations_text,
)
from sounding_ros.ros.run import run_node
from sounding_ros.ros.stamp_order import StampOrder
from sounding_ros.ros.status import StatusReporter
from sounding_ros.ros.tracker_core import TrackerCore, TrackerUpdate
from sounding_ros.ros.tracker_params import PARAMS
from sounding_ros.ros.tracker_publish import SourceWatch, TrackerPublishers
from sounding_ros.ros.tracker_worker import (
    LandingForecaster,
    LauncherSetting,
    TrackerWorker,
    take_launch_solution,
)
from sounding_ros.tracking.filter import LiftoffDetector, Measurement, Outcome, SeparatedBody
from sounding_ros.tracking.range_safety import load_range
from sounding_ros.vehicle.rocket import load_rocket

FIX_TOPIC = "tracking/gnss_fix"
#: measurements kept while the lift-off is not yet found, filtered once it is (the
#: fixes of the second before the one that finds it, at 10 Hz from two sources)
_WAITING = 20
VELOCITY_TOPIC = "tracking/gnss_velocity"


class FlightTracker(Node):

    def __init__(self) -> None:
        super().__init__("flight_tracker")
        self.p = p = declare_parameters(self, PARAMS)
        self.earth = earth_from_parameters(p["earth"], p["earth_radius_m"],
                                           source=self.get_name())
        self.rocket = load_rocket(p["rocket"])
        self.range = load_range(p["range"] or config_dir() / "range.yaml")
        site = LaunchSite(p["site_latitude_deg"], p["site_longitude_deg"],
                          p["site_altitude_m"], "tracker site")
        env = Environment.standard(site, earth=self.earth)
        setting = LauncherSetting(p["nominal_elevation_deg"], p["nominal_azimuth_deg"],
                                  "the node's parameters: assumed, no launch solution yet")
        self.core = TrackerCore(self.rocket, env, self.range,
                                future_tolerance_s=p["future_tolerance_s"],
                                launcher_deg=(setting.elevation_deg, setting.azimuth_deg))
        self.radar_stations = load_stations(station_paths(p["radar_stations"]))
        self.core.filter.set_stations(self.radar_stations.values())
        self.epoch = p["liftoff_time_s"] or math.nan
        self.detector = None if math.isfinite(self.epoch) else LiftoffDetector(
            self.rocket, env, p["nominal_elevation_deg"])
        self.status = StatusReporter(self)
        self.status.values["range file"] = self.range.source
        self.status.values["environment"] = "US 1976, calm (no wind profile yet)"
        self.status.values["radar stations"] = stations_text(self.radar_stations)
        self.pubs = TrackerPublishers(self, self.status, self.range)
        self.watch = SourceWatch(self.status, self.get_logger(), p["silence_timeout_s"])
        # reliable: keep all (a keep-last history overwrote unread samples when an
        # update outlasted the arrival interval: 79-203 of ~1,760 measurements untaken
        # in accelerated rehearsals, unsaid); best effort: a lost sample is counted
        sensor = (QoSProfile(depth=1, history=HistoryPolicy.KEEP_ALL,
                             reliability=ReliabilityPolicy.RELIABLE)
                  if p["reliable_inputs"] else qos_profile_sensor_data)
        def lost(source: str) -> SubscriptionEventCallbacks:
            return SubscriptionEventCallbacks(message_lost=lambda ev: self._fault(
                "lost", f"{source}: {ev.total_count_change} sample(s) lost in transport "
                f"({ev.total_count} in all)"))
        self.order = order = StampOrder()       # what waits is taken by stamp
        # what one callback held past its bound goes on at this guard's wake (the
        # default group: never beside a measurement's callback)
        order.wake = self.create_guard_condition(order.resume).trigger
        order.add(lambda cb: self.create_subscription(
            NavSatFix, FIX_TOPIC, cb, sensor, event_callbacks=lost("gnss")), self._on_fix)
        order.add(lambda cb: self.create_subscription(
            TwistWithCovarianceStamped, VELOCITY_TOPIC, cb, sensor,
            event_callbacks=lost("velocity")), self._on_twist)
        for topic, name in radar_topics(self.radar_stations).items():
            order.add(lambda cb, t=topic, n=name: self.create_subscription(
                RadarTrack, t, cb, sensor, event_callbacks=lost(radar_source(n))),
                lambda msg, n=name: self._on_radar(msg, n))
        self.create_subscription(WindProfileMsg, WIND_TOPIC, self._on_wind, WIND)
        self.create_subscription(LaunchSolution, LAUNCH_SOLUTION_TOPIC, self._on_solution,
                                 LATCHED)
        self.create_timer(0.5, self._tick)
        self._waiting: list[tuple[Measurement, object, float]] = []
        self.forecaster = LandingForecaster(self, self.status, setting)
        self.worker = TrackerWorker(self.core, self.status, self.forecaster, self.rocket,
                                    p["tracked_body"], lambda: self.epoch,
                                    p["drag_iip_period_s"], p["landing_period_s"],
                                    p["fall_spread_period_s"],
                                    in_process=not p["worker_process"],
                                    logger=self.get_logger(), on_plan=self._on_plan)
        self.status.set("waiting", "waiting for lift-off" if self.detector else
                        f"waiting for fixes (lift-off at {self.epoch:.3f} s POSIX)")

    def destroy_node(self) -> None:
        self.worker.stop()
        super().destroy_node()

    # -- inputs ---------------------------------------------------------------------
    def _on_wind(self, msg: WindProfileMsg) -> None:
        self.status.received("wind profile")
        try:
            env = environment_from_msg(msg, earth=self.earth)
            self.core.set_environment(env)
        except (WindError, ValueError) as exc:
            self.status.error("bad_wind", f"wind profile rejected, the last one kept: {exc}")
            return
        self.status.values["environment"] = f"wind profile {msg.provenance}"
        self.get_logger().info(f"process model in the wind profile {msg.provenance}")

    def _on_solution(self, msg: LaunchSolution) -> None:
        """The launcher setting of a launch solution (before lift-off only)."""
        flying = math.isfinite(self.epoch) and time.time() >= self.epoch
        take_launch_solution(msg, self.core, self.forecaster, self.status,
                             self.get_logger(), flying)

    def _on_plan(self, body: SeparatedBody | None) -> None:
        """A plan flown (by the worker): the tracked body after its separation for the
        process model, said (none: the rocket's model throughout, said too)."""
        self.core.set_separated(body)
        # exact (repr), for the replay of a recording (app/track_replay.py)
        self.get_logger().info(f"process model after the separation: {body!r}")
        self.status.values["after the separation"] = (
            f"the {body.name} from {body.time_s:.1f} s ({body.mass_kg:.3g} kg, C_D S "
            f"{body.drag_area_m2:.3g} m^2)" if body is not None else
            f"the rocket's model ({self.p['tracked_body']}: no body of the plan to fly)")

    def _on_radar(self, msg: RadarTrack, station: str) -> None:
        t0 = time.perf_counter()
        self.status.received("radar track")
        self.watch.heard_from(radar_source(station))     # the topic's station
        m, why = measurement_from_radar_track(msg, 0.0)
        if m is None:
            self._fault("bad_radar", why)
            return
        self._take(m, msg.header.stamp, t0)

    def _on_fix(self, msg: NavSatFix) -> None:
        t0 = time.perf_counter()
        self.status.received("gnss fix")
        self.watch.heard_from("gnss")
        m, why = measurement_from_fix(msg, 0.0)
        if m is None:
            self._fault("no_fix", f"gnss: {why}")
            return
        if self.detector is not None and self.detector.offer(
                stamp_s(msg.header.stamp), position_lla=m.position_lla):
            self._liftoff()
        self._take(m, msg.header.stamp, t0)

    def _on_twist(self, msg: TwistWithCovarianceStamped) -> None:
        t0 = time.perf_counter()
        self.status.received("gnss velocity")
        self.watch.heard_from("velocity")
        m, _ = measurement_from_twist(msg, 0.0)
        assert m is not None and m.velocity_local_mps is not None
        if self.detector is not None and self.detector.offer(
                stamp_s(msg.header.stamp),
                speed_mps=math.hypot(*m.velocity_local_mps)):
            self._liftoff()
        self._take(m, msg.header.stamp, t0)

    def _liftoff(self) -> None:
        """The epoch is found: the measurements kept while waiting for it are filtered
        first, in time order (those before lift-off are refused as such)."""
        assert self.detector is not None
        self.epoch = self.detector.epoch_s
        self.status.values["lift-off"] = self.detector.reason
        self.get_logger().info(self.detector.reason)
        waiting, self._waiting = sorted(self._waiting, key=lambda w: stamp_s(w[1])), []
        for m, stamp, _ in waiting:
            self._take(m, stamp, math.nan)          # waited: no latency of its own

    def _take(self, m: Measurement, stamp, t0: float) -> None:
        """Filter one measurement and publish what it gives; a failure is said, the
        node goes on."""
        if not math.isfinite(self.epoch):
            self._waiting = [*self._waiting[-(_WAITING - 1):], (m, stamp, t0)]
            self.status.set("waiting", "waiting for lift-off: no fix off the launcher yet; "
                            + self.watch.tally())
            return
        t = stamp_s(stamp) - self.epoch
        head = f"at {t:.3f} s: "          # every status of a measurement names it
        self.watch.took(m.source)
        try:
            out = self.core.update(replace(m, time_s=t), now_s=time.time() - self.epoch)
        except Exception as exc:  # noqa: BLE001 - a node never dies on a bad message
            self.status.error("update_failed", f"{head}{m.source}: {exc!r}")
            return
        if not isinstance(out, TrackerUpdate):
            self._fault(out.outcome.value, head + out.reason)
            return
        try:
            self.pubs.publish(stamp, self.epoch, out, self.core.env, t0,
                              self.forecaster.last)
        except Exception as exc:  # noqa: BLE001 - a value a message cannot hold
            self.status.error("publish_failed", f"{head}{m.source}: {exc!r}")
            return
        self.status.requests_served += 1
        if out.result.outcome is Outcome.REINITIALISED:
            self.status.values["re-initialisations"] = str(
                self.core.filter.reinitialisations)
            self.get_logger().warning(head + out.result.reason)
            self.watch.fault("reinitialised", head + out.result.reason)
        if out.result.bridged_gap:
            self.watch.fault("gap", head + out.result.reason)
        self.status.values["update latency"] = self.pubs.latency_summary(
            self.pubs.latencies_s)
        self.status.values["update latency, displays too"] = self.pubs.latency_summary(
            self.pubs.display_latencies_s)
        s = out.safety
        near = getattr(s.nearest, "name", "-")
        text = (f"{head}{m.source}: {out.result.outcome.value}"
                + (f" ({out.result.reason})" if out.result.reason else "")
                + f"; IIP ({out.iip.method}) {s.status.value}, {s.distance_m:,.0f} m from "
                f"{near}; {self.watch.tally()}")
        self.status.set("tracking", text, Status.WARN if self.watch.silent else Status.OK)
        self.worker.wake()

    def _fault(self, kind: str, reason: str, level: int = Status.WARN) -> None:
        self.watch.fault(kind, reason)
        if level != Status.OK:
            self.get_logger().warning(f"{kind}: {reason}")
        self.status.set(kind, f"{reason}; {self.watch.tally()}",
                        max(level, Status.WARN if self.watch.silent else Status.OK))

    def _tick(self) -> None:
        new = self.watch.check()
        if new:
            self.status.set("source_silent", f"{', '.join(new)} silent for more than "
                            f"{self.watch.timeout_s:g} s; {self.watch.tally()}",
                            Status.WARN)
        self.status.values["taken by stamp"] = f"{self.order.reordered} reordered"
        self.pubs.republish()


def main(args: list[str] | None = None) -> int:
    return run_node(FlightTracker, "flight_tracker", args=args)


if __name__ == "__main__":
    sys.exit(main())
