"""tracking_simulator: the rehearsal's "true" flight and the sensors that watch it.

It waits for a launch solution (``mission/launch_solution``, latched), flies it once
with one dispersion draw of the uncertainty model (``seed``, ``sample``: the thrust,
mass, aerodynamics, launcher and wind errors of that dispersion sample;
``sounding_ros.tracking.truth``), and then publishes, in real time (``rate`` 1),
accelerated (``rate`` > 1) or as fast as it can (``rate`` 0):

* ``tracking/gnss_fix`` (sensor_msgs/NavSatFix with its covariance) and
  ``tracking/gnss_velocity`` (geometry_msgs/TwistWithCovarianceStamped, the velocity in
  the receiver's local east/north/up axes) at ``gnss_rate_hz``;
* ``tracking/radar/<station>`` (RadarTrack) for each station file of
  ``radar_stations`` at its rate (the file's ``rate_hz``, else ``radar_rate_hz``);
* latched, at lift-off: ``tracking/truth/liftoff`` (std_msgs/Header, the lift-off
  stamp) and ``tracking/truth/<body>`` (NavSatFix: where and when each body landed),
  for the review. A display for the range safety officer must not subscribe to them.

Every measurement's stamp is its measurement time, lift-off + flight time (with a
``rate`` other than 1 on the rehearsal's time line, not the wall clock), and it is
published ``latency_s`` later (plus ``latency_jitter_s`` uniform), dropped with
``dropout_probability`` and made an outlier (``outlier_scale`` x the noise) with
``outlier_probability``: all off by default. Fixes start ``pre_liftoff_s`` before
lift-off (on the pad). It flies the first usable solution and ignores later ones
(said on ``~/status``); a solution it cannot fly is reported and it waits for another.
"""

from __future__ import annotations

import math
import sys
import threading
import time

from geometry_msgs.msg import TwistWithCovarianceStamped
from rclpy.node import Node
from sensor_msgs.msg import NavSatFix
from sounding_ros_interfaces.msg import LaunchSolution, RadarTrack, Status
from std_msgs.msg import Header

from sounding_ros.env.environment import earth_from_parameters
from sounding_ros.env.wind import WindError
from sounding_ros.planning.dispersion import UncertaintyModel
from sounding_ros.planning.dispersion.statistics import bodies_of
from sounding_ros.ros import tracking_sim_msgs as tm
from sounding_ros.ros.convert import environment_from_msg
from sounding_ros.ros.params import Param, declare_parameters
from sounding_ros.ros.qos import LATCHED, LAUNCH_SOLUTION_TOPIC
from sounding_ros.ros.run import run_node
from sounding_ros.ros.status import PeerWatch, StatusReporter
from sounding_ros.tracking.radar import RadarStation
from sounding_ros.tracking.truth import (
    DEFAULT_GNSS_SIGMA_POSITION_M,
    DEFAULT_GNSS_SIGMA_VELOCITY_MPS,
    DEFAULT_OUTLIER_SCALE,
    SensorErrors,
    SimulatedFix,
    gnss_fixes,
    publication_order,
    radar_measurements,
    true_flight,
)
from sounding_ros.vehicle.rocket import load_rocket

PARAMS = [
    Param("rocket", "paper", "Rocket YAML or built-in name (the graph's).", read_only=True),
    Param("earth", "wgs84", "Earth model: wgs84, flat, sphere or sphere_inertial (the "
          "graph's).", read_only=True),
    Param("earth_radius_m", 0.0, "The round Earth's radius, m (0: the mean radius).",
          read_only=True),
    Param("uncertainty", "", "Uncertainty model YAML of the draw (empty: "
          "config/uncertainty.yaml).", read_only=True),
    Param("seed", 1, "Seed of the true flight's draw and of the sensors' noise.",
          (0, 2**31 - 1)),
    Param("sample", 0, "Which dispersion sample of the seed is flown.", (0, 999_999)),
    Param("tracked_body", "", "The body the sensors track (empty: the ballistic one, "
          "motor or rocket).", read_only=True),
    Param("rate", 1.0, "Time scale: 1 real time, 10 ten times faster, 0 as fast as "
          "possible.", (0.0, 1000.0)),
    Param("wait_subscribers", 0, "Before the first measurement, wait until each "
          "measurement topic has this many subscribers (0: do not wait; a rehearsal "
          "waits for the tracker and the recorder), at most wait_subscribers_timeout_s.",
          (0, 100), read_only=True),
    Param("wait_subscribers_timeout_s", 30.0, "The longest wait for the subscribers, s "
          "(then the flight goes on, said).", (0.0, 3600.0), read_only=True),
    Param("pre_liftoff_s", 2.0, "Fixes on the pad this long before lift-off, s.",
          (0.0, 600.0)),
    Param("gnss_rate_hz", 10.0, "GNSS fixes per second.", (0.01, 100.0)),
    Param("gnss_sigma_position_m", DEFAULT_GNSS_SIGMA_POSITION_M, "GNSS 1-sigma per axis, "
          "m (assumed 5 m: a single-frequency receiver).", (1e-3, 1e4)),
    Param("gnss_sigma_velocity_mps", DEFAULT_GNSS_SIGMA_VELOCITY_MPS, "GNSS velocity "
          "1-sigma per axis, m/s (assumed 0.1 m/s).", (1e-4, 100.0)),
    Param("gnss_latency_s", 0.1, "From a fix's measurement to its message, s (assumed).",
          (0.0, 60.0)),
    Param("radar_stations", "", "Radar station YAML files, comma-separated (empty: no "
          "radar).", read_only=True),
    Param("radar_rate_hz", 10.0, "Radar measurements per second of a station whose file "
          "gives no rate_hz.", (0.01, 1000.0)),
    Param("radar_latency_s", 0.1, "Radar latency, s, of a station whose file gives none "
          "(assumed).", (0.0, 60.0)),
    Param("latency_jitter_s", 0.0, "Each message's extra latency, uniform in [0, this], "
          "s (0: none).", (0.0, 60.0)),
    Param("dropout_probability", 0.0, "Each measurement is lost with this probability.",
          (0.0, 1.0)),
    Param("outlier_probability", 0.0, "Each measurement is an outlier with this "
          "probability.", (0.0, 1.0)),
    Param("outlier_scale", DEFAULT_OUTLIER_SCALE, "An outlier's noise in multiples of "
          "the sigmas (assumed 20).", (1.0, 1e4)),
]


def _files(text: str) -> list[str]:
    return [f.strip() for f in text.split(",") if f.strip()]


class TrackingSimulator(Node):

    def __init__(self) -> None:
        super().__init__("tracking_simulator")
        self.p = p = declare_parameters(self, PARAMS)
        self.earth = earth_from_parameters(p["earth"], p["earth_radius_m"],
                                           source=self.get_name())
        self.rocket = load_rocket(p["rocket"])
        self.model = (UncertaintyModel.from_yaml(p["uncertainty"]) if p["uncertainty"]
                      else UncertaintyModel.default())
        faults = dict(latency_jitter_s=p["latency_jitter_s"],
                      dropout_probability=p["dropout_probability"],
                      outlier_probability=p["outlier_probability"],
                      outlier_scale=p["outlier_scale"])
        self.gnss = SensorErrors(rate_hz=p["gnss_rate_hz"], latency_s=p["gnss_latency_s"],
                                 **faults)
        self.radars = []
        for f in _files(p["radar_stations"]):
            st = RadarStation.load(f)
            self.radars.append((st, SensorErrors(
                rate_hz=st.rate_hz if math.isfinite(st.rate_hz) else p["radar_rate_hz"],
                latency_s=st.latency_s if math.isfinite(st.latency_s)
                else p["radar_latency_s"], **faults)))
        self.status = StatusReporter(self)
        self.pub_fix = self.create_publisher(NavSatFix, tm.GNSS_FIX_TOPIC, tm.MEASUREMENTS)
        self.pub_vel = self.create_publisher(TwistWithCovarianceStamped,
                                             tm.GNSS_VELOCITY_TOPIC, tm.MEASUREMENTS)
        self.pub_radar = {st.name: self.create_publisher(
            RadarTrack, tm.RADAR_TOPIC_PREFIX + tm.topic_token(st.name), tm.MEASUREMENTS)
            for st, _ in self.radars}
        self.pub_liftoff = self.create_publisher(Header, tm.LIFTOFF_TOPIC, LATCHED)
        self.pub_truth = {b: self.create_publisher(
            NavSatFix, tm.TRUTH_TOPIC_PREFIX + tm.topic_token(b), LATCHED)
            for b in bodies_of(self.rocket)}
        self.ignored = 0
        self._stop = threading.Event()
        self._job: threading.Thread | None = None
        self._lock = threading.Lock()
        sub = self.create_subscription(LaunchSolution, LAUNCH_SOLUTION_TOPIC,
                                       self._on_solution, LATCHED)
        self.peers = PeerWatch(self, self.status, {
            f"a publisher of {sub.topic_name}":
                lambda: self.count_publishers(sub.topic_name) > 0})
        self.status.set("waiting", "waiting for a launch solution to fly")

    def _on_solution(self, sol: LaunchSolution) -> None:
        self.status.received("launch solution")
        with self._lock:
            if self._job is not None:
                self.ignored += 1
                self.status.values["solutions ignored"] = str(self.ignored)
                self.get_logger().info("a newer launch solution ignored: this rehearsal "
                                       "flies one (restart the node for another)")
                return
            if not sol.success:
                self.status.error("bad_solution", f"launch solution not usable: "
                                  f"{sol.message}")
                return
            try:
                env = environment_from_msg(sol.wind, earth=self.earth)
            except (WindError, ValueError) as exc:
                self.status.error("bad_solution", f"launch solution's wind rejected: {exc}")
                return
            if self._stop.is_set():         # destroy_node has begun: nothing starts
                return
            job = threading.Thread(target=self._fly, args=(sol, env), daemon=True)
            # started under the lock, so that destroy_node never finds a job it cannot
            # join (a thread not yet started; the recovery predictor died so, 25 Dec)
            job.start()
            self._job = job

    def _fly(self, sol: LaunchSolution, env) -> None:
        p = self.p
        self.status.set("flying", f"the true flight (seed {p['seed']}, sample "
                        f"{p['sample']}) at elevation {sol.elevation_deg:.4f} deg")
        try:
            truth = true_flight(self.rocket, env, elevation_deg=sol.elevation_deg,
                                azimuth_deg=sol.azimuth_deg, seed=p["seed"],
                                sample=p["sample"], model=self.model,
                                tracked_body=p["tracked_body"] or None)
            start = -p["pre_liftoff_s"]
            sources: list[tuple] = [gnss_fixes(
                truth, self.gnss, seed=p["seed"], sigma_position_m=p["gnss_sigma_position_m"],
                sigma_velocity_mps=p["gnss_sigma_velocity_mps"], start_s=start)]
            sources += [radar_measurements(truth, st, e, seed=p["seed"], start_s=start)
                        for st, e in self.radars]
        except Exception as exc:  # noqa: BLE001 - report it, wait for another solution
            if self.context.ok():
                self.status.error("flight_failed", f"the true flight failed: {exc!r}")
            with self._lock:
                self._job = None
            return
        self._publish(truth, publication_order(*sources))

    def _wait_subscribers(self) -> None:
        """Until each measurement topic has ``wait_subscribers`` subscribers (a
        condition, not a sleep: a recorder that subscribes late loses the first fixes,
        which are volatile), at most the timeout; a timeout is said."""
        want = int(self.p["wait_subscribers"])
        pubs = [self.pub_fix, self.pub_vel, *self.pub_radar.values()]
        deadline = time.monotonic() + float(self.p["wait_subscribers_timeout_s"])
        while want > 0 and not self._stop.is_set():
            short = [p.topic_name for p in pubs if p.get_subscription_count() < want]
            if not short:
                return
            if time.monotonic() > deadline:
                self.status.set("publishing", f"fewer than {want} subscribers of "
                                f"{', '.join(short)} after {self.p['wait_subscribers_timeout_s']:g}"
                                " s: the flight goes on", Status.WARN)
                return
            self._stop.wait(0.05)

    def _publish(self, truth, events: list) -> None:
        self._wait_subscribers()
        rate = float(self.p["rate"])
        first = min([m.publish_time_s for m in events] + [0.0])
        # the wall clock of lift-off: the first message is due now
        t0 = time.monotonic() + (-first / rate if rate > 0 else 0.0)
        liftoff_ns = self.get_clock().now().nanoseconds + int((t0 - time.monotonic()) * 1e9)
        self.pub_liftoff.publish(tm.liftoff_msg(liftoff_ns))
        for body, (land, ground) in truth.landings.items():
            if body not in self.pub_truth:
                self.pub_truth[body] = self.create_publisher(
                    NavSatFix, tm.TRUTH_TOPIC_PREFIX + tm.topic_token(body), LATCHED)
            self.pub_truth[body].publish(tm.truth_msg(body, land.time_s, land.latitude_deg,
                                                      land.longitude_deg, ground,
                                                      liftoff_ns))
        n, last_say = len(events), 0.0
        for i, m in enumerate(events):
            if rate > 0 and self._stop.wait(max(0.0, t0 + m.publish_time_s / rate
                                                - time.monotonic())):
                return
            if self._stop.is_set() or not self.context.ok():
                return
            if isinstance(m, SimulatedFix):
                self.pub_fix.publish(tm.fix_msg(m, liftoff_ns))
                self.pub_vel.publish(tm.velocity_msg(m, liftoff_ns))
            else:
                self.pub_radar[m.station.name].publish(tm.radar_msg(m, liftoff_ns))
            self.status.requests_served += 1
            if time.monotonic() - last_say > 1.0:
                last_say = time.monotonic()
                self.status.set("publishing", f"{i + 1}/{n} measurements, flight time "
                                f"{m.time_s:.1f} s", Status.OK, progress=(i + 1) / max(n, 1))
        land, _ = truth.impact
        self.status.set("done", f"{n} measurements published ({len(self.radars)} radar "
                        f"station(s)); the {truth.tracked_body} landed at "
                        f"{land.time_s:.1f} s, ({land.latitude_deg:.5f}, "
                        f"{land.longitude_deg:.5f})", Status.OK, progress=1.0)

    def destroy_node(self) -> None:
        with self._lock:
            self._stop.set()
            job = self._job
        if job is not None and job is not threading.current_thread():
            job.join(timeout=10.0)
        super().destroy_node()


def main(args: list[str] | None = None) -> int:
    return run_node(TrackingSimulator, "tracking_simulator", args=args)


if __name__ == "__main__":
    sys.exit(main())
