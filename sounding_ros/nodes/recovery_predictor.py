"""recovery_predictor: landing dispersion for each launch solution.

On every ``/mission/launch_solution`` (latched) it runs the Monte Carlo landing
dispersion of the full phase model (``sounding_ros.planning.dispersion``) at the solution's
launcher setting in the solution's wind, and publishes
``/recovery/landing_dispersion`` (latched) for every body that lands (``bodies``: the
sonde and the spent motor, or the rocket recovered whole, and each jettisoned stage): mean,
covariance, 1/2/3-sigma ellipses, CEP50/90, the probability of landing outside the
range-safety area and the sample points. For map and 3D tools (Foxglove's Map and 3D
panels, RViz) it also publishes, latched, ``recovery/<body>/nominal_fix`` and
``recovery/<body>/mean_fix`` (sensor_msgs/NavSatFix; the mean's with the dispersion's
ENU covariance) and ``recovery/markers`` (visualization_msgs/MarkerArray in the fixed
frame ``launcher_enu``: trajectories, ellipses, samples, safety area, launcher; see
``sounding_ros.ros.geo``) and ``recovery/landing_geojson`` (foxglove_msgs/msg/GeoJSON,
the type Foxglove's Map panel draws: samples, means, nominal landings, ellipses, the
safety area and, when the solution carries its record, the compensated flight's paths,
as the main job's ``landing.geojson``; only when foxglove_msgs is installed). Once it
has the solution and its dispersion it decides the launch (``sounding_ros.decision``,
against the ``launch_criteria`` file) and publishes the verdict, latched, on
``recovery/launch_verdict`` (LaunchVerdict: GO or NO-GO with every criterion's value,
limit and outcome) and as the DiagnosticStatus "<node>: launch decision" on
``/diagnostics`` (OK for GO, ERROR for NO-GO, each criterion a key), every second; the
verdict is decided again as the wind ages and published again when a criterion changes
state. A newer solution makes it NO-GO (unresolved) until its dispersion is done; an
unusable one, NO-GO. Names are relative to the node's namespace. The action
``recovery/disperse`` does the same on request (a solution, samples, seed), with
feedback of the samples done, the ETA and the running statistics (mean, covariance,
ellipses, CEP of each body so far), and can be cancelled. Progress goes
out on ``~/status``; a newer
solution cancels the run in progress and starts over. The samples run on all cores (a
pool of worker processes started with the node and kept), or on a Dask cluster when
``scheduler`` names one.
"""

from __future__ import annotations

import sys
import threading
import time

from rclpy.action import ActionServer, CancelResponse
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.node import Node
from sounding_ros_interfaces.action import Disperse
from sounding_ros_interfaces.msg import LandingDispersion, LaunchSolution, Status

from sounding_ros.decision import LaunchCriteria
from sounding_ros.env.environment import earth_from_parameters
from sounding_ros.env.wind import WindError
from sounding_ros.planning.dispersion import (
    UncertaintyModel,
    run_dispersion,
    run_dispersion_until_resolved,
)
from sounding_ros.planning.dispersion.runner import shutdown_pools, warm_pool
from sounding_ros.ros.actions import OneGoalAtATime
from sounding_ros.ros.convert import dispersion_to_msg, environment_from_msg
from sounding_ros.ros.disperse_goal import DisperseGoal
from sounding_ros.ros.landing_maps import LandingMaps
from sounding_ros.ros.params import Param, declare_parameters
from sounding_ros.ros.qos import DISPERSION_TOPIC, FEEDBACK, LATCHED, LAUNCH_SOLUTION_TOPIC
from sounding_ros.ros.run import run_node
from sounding_ros.ros.status import PeerWatch, StatusReporter
from sounding_ros.ros.verdict_publisher import DECISION_PERIOD_S, VerdictPublisher
from sounding_ros.vehicle.rocket import load_rocket

PARAMS = [
    Param("rocket", "paper", "Rocket YAML or built-in name (the simulator's).",
          read_only=True),
    Param("earth", "wgs84", "Earth model of every sample: wgs84, flat, sphere or "
          "sphere_inertial (the "
          "simulator's).", read_only=True),
    Param("earth_radius_m", 0.0, "The round Earth's radius, m, with earth sphere or "
          "sphere_inertial (0: the model's own, the mean radius; the simulator's; a "
          "radius with another earth is refused).", read_only=True),
    Param("samples", 200, "Monte Carlo samples per solution (per batch, with "
          "max_samples).", (1, 20_000)),
    Param("max_samples", 0, "With > 0: fly batches of `samples` (one seeded stream) "
          "until every body's P(outside) is resolved against launch_criteria, or this "
          "many are flown, and say which (0: a fixed `samples`; a model without a safety "
          "area flies the fixed number).", (0, 20_000)),
    Param("seed", 1, "Random seed (the same seed gives the same samples).", (0, 2**31 - 1)),
    Param("workers", 0, "Local worker processes (0: all cores).", (0, 1024)),
    Param("scheduler", "", "Dask scheduler address (empty: run locally)."),
    Param("uncertainty", "", "Uncertainty model YAML (empty: config/uncertainty.yaml)."),
    Param("launch_criteria", "", "Launch criteria YAML of the Go/No-Go verdict (empty: "
          "config/launch_criteria.yaml).", read_only=True),
]

class RecoveryPredictor(Node):

    def __init__(self) -> None:
        super().__init__("recovery_predictor")
        self.p = declare_parameters(self, PARAMS)
        # the Earth of every sample (checked here, at start, not at the first solution)
        self.earth = earth_from_parameters(self.p["earth"], self.p["earth_radius_m"],
                                           source=self.get_name())
        self.rocket = load_rocket(self.p["rocket"])
        self.model = (UncertaintyModel.from_yaml(self.p["uncertainty"])
                      if self.p["uncertainty"] else UncertaintyModel.default())
        self.criteria = (LaunchCriteria.from_yaml(self.p["launch_criteria"])
                         if self.p["launch_criteria"] else LaunchCriteria.default())
        self.status = StatusReporter(self)
        self.status.set("waiting", "waiting for a launch solution")
        self.pub = self.create_publisher(LandingDispersion, DISPERSION_TOPIC, LATCHED)
        # the launch decision: latched, and on /diagnostics every period
        self.verdicts = VerdictPublisher(self, self.status, self.criteria,
                                         DECISION_PERIOD_S)
        # the same, for map and 3D tools: fixes per body, markers, GeoJSON
        self.maps = LandingMaps(self, self.status, self.rocket, self.model.safety_area)
        sub = self.create_subscription(LaunchSolution, LAUNCH_SOLUTION_TOPIC,
                                       self._on_solution, LATCHED)
        self.peers = PeerWatch(self, self.status, {
            f"a publisher of {sub.topic_name}":
                lambda: self.count_publishers(sub.topic_name) > 0})
        self._lock = threading.Lock()
        self._cancel: threading.Event | None = None
        self._job: threading.Thread | None = None
        self._closing = False
        self._last: LaunchSolution | None = None
        if not self.p["scheduler"]:
            # the worker processes start now and stay, so that no dispersion waits for
            # them (~1.3 s a worker, each time, before)
            warm_pool(self.p["workers"] or None)
        self._goal_gate = OneGoalAtATime(self, "disperse")
        self._action = ActionServer(
            self, Disperse, "recovery/disperse",
            execute_callback=self._goal_gate.run(self._execute),
            goal_callback=self._goal_gate.on_goal,
            cancel_callback=lambda goal: CancelResponse.ACCEPT,
            callback_group=ReentrantCallbackGroup(), feedback_pub_qos_profile=FEEDBACK)

    @property
    def _verdict(self):
        """The verdict published last (None before the first)."""
        return self.verdicts.verdict

    def _on_solution(self, sol: LaunchSolution) -> None:
        self.status.received("launch solution")
        if not sol.success:
            self.status.error("bad_solution", f"launch solution not usable: {sol.message}")
            self.verdicts.unusable(
                sol, f"the newest launch solution is not usable: {sol.message}")
            return
        try:
            env = environment_from_msg(sol.wind, earth=self.earth)
        except (WindError, ValueError) as exc:
            self.status.error("bad_solution", f"launch solution's wind rejected: {exc}")
            self.verdicts.unusable(
                sol, f"the newest launch solution's wind is rejected: {exc}")
            return
        self._last = sol
        if self._verdict is not None:       # the verdict on the older solution is void
            self.verdicts.pending(sol, "the dispersion of a newer launch solution "
                                  f"(elevation {sol.elevation_deg:.4f} deg) is being computed")
        with self._lock:
            if self._closing:               # destroy_node has begun: nothing new starts
                return
            if self._cancel is not None:
                self._cancel.set()          # a newer solution supersedes the running one
            cancel = threading.Event()
            self._cancel = cancel
            job = threading.Thread(target=self._run, args=(sol, env, cancel), daemon=True)
            # started under the lock: destroy_node, on another thread, joins the job it
            # finds there, and a job not yet started cannot be joined (a clean-clone
            # pass's predictor died so at a SIGINT, 25 Dec: "cannot join thread before
            # it is started")
            job.start()
            self._job = job

    def _run(self, sol: LaunchSolution, env, cancel: threading.Event, samples: int = 0,
             seed: int = 0, feedback=None) -> LandingDispersion | None:
        """Fly the samples, publish the dispersion (latched) and return it; None when
        cancelled or failed (said on ~/status)."""
        n = samples or self.p["samples"]
        t_start = time.monotonic()
        self.status.set("computing", f"{n} samples at elevation {sol.elevation_deg:.4f} deg",
                        Status.OK, progress=0.0)

        latest: dict = {}

        def keep_running(done: int, total: int, stats: dict) -> None:
            latest.clear()
            latest.update(stats)

        def progress(done: int, total: int) -> None:
            if not cancel.is_set():
                self.status.set("computing", f"{done}/{total} samples", Status.OK,
                                progress=done / total)
                if feedback is not None:
                    feedback(done, total, time.monotonic() - t_start, latest)
        common = dict(elevation_deg=sol.elevation_deg, azimuth_deg=sol.azimuth_deg,
                      model=self.model, seed=seed or self.p["seed"],
                      workers=self.p["workers"] or None,
                      scheduler=self.p["scheduler"] or None, progress=progress,
                      cancel=cancel, running=keep_running if feedback is not None else None)
        cap = self.p["max_samples"]
        try:
            if cap and not samples and self.model.safety_area is not None:
                res = run_dispersion_until_resolved(self.rocket, env, criteria=self.criteria,
                                                    batch=n, max_samples=max(cap, n),
                                                    **common)
            else:
                res = run_dispersion(self.rocket, env, samples=n, **common)
        except Exception as exc:  # noqa: BLE001 - report, keep serving
            if not self.context.ok():
                return  # the node is shutting down: nothing to report to
            self.get_logger().error(f"dispersion failed: {exc!r}")
            self.status.set("failed", f"dispersion failed: {exc!r}", Status.ERROR)
            return None
        if res.cancelled or cancel.is_set():
            if self.context.ok():
                self.status.set("cancelled", "superseded by a newer launch solution, "
                                "cancelled or shut down")
            return None
        s = res.summary(include_samples=True)
        out = dispersion_to_msg(s, site=env.site, elevation_deg=sol.elevation_deg,
                                azimuth_deg=sol.azimuth_deg,
                                stamp=self.get_clock().now().to_msg())
        if not self.context.ok():
            return None
        try:
            self.pub.publish(out)
            self.maps.publish(out.header.stamp, sol, env, s, res)
        except Exception:  # noqa: BLE001 - rclpy's RCLError once the context is gone
            if not self.context.ok():
                return None     # shut down while publishing: nothing to report to
            raise
        self.status.requests_served += 1
        first = out.bodies[0]
        self.status.set("published", f"{out.samples} samples ({out.failed_samples} failed) "
                        f"in {out.wall_time_s:.1f} s; {first.body} CEP90 "
                        f"{first.cep90_m:.0f} m", Status.OK, progress=1.0)
        self.get_logger().info(
            f"dispersion: {out.samples} samples in {out.wall_time_s:.1f} s, " + ", ".join(
                f"{b.body} CEP50 {b.cep50_m:.0f} m" for b in out.bodies))
        if not cancel.is_set():     # superseded meanwhile: the newer one's is pending
            self.verdicts.decide(sol, env, s)
        return out

    # -- the action: recovery/disperse -------------------------------------------------------
    def _execute(self, goal_handle) -> Disperse.Result:
        goal = goal_handle.request
        g = DisperseGoal(self, goal_handle)
        sol = goal.solution if goal.solution.wind.layers else self._last
        if sol is None:
            return g.refuse("no launch solution: the goal gives none and none has been "
                            "received on mission/launch_solution yet")
        if not (0 <= goal.samples <= 20_000):
            return g.refuse(f"samples = {goal.samples}: must be within [1, 20,000] (0: the "
                            "parameter)")
        try:
            env = environment_from_msg(sol.wind, earth=self.earth)
        except (WindError, ValueError) as exc:
            return g.refuse(f"bad goal: the solution's wind: {exc}")
        with g:
            out = self._run(sol, env, g.cancel, goal.samples, goal.seed, g.feedback)
        if out is None:
            if g.cancel.is_set():
                return g.refuse("cancelled on request", cancelled=True)
            return g.refuse(f"the dispersion failed: {self.status.message}")
        return g.succeed(out)

    def destroy_node(self) -> None:
        with self._lock:
            self._closing = True
            if self._cancel is not None:
                self._cancel.set()
            job = self._job
        if job is not None:
            job.join(timeout=8.0)         # in-flight chunks finish in ~1 s
        shutdown_pools()
        super().destroy_node()


def main(args: list[str] | None = None) -> int:
    return run_node(RecoveryPredictor, "recovery_predictor", args=args, threads=3)


if __name__ == "__main__":
    sys.exit(main())
