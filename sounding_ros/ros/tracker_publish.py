"""The flight tracker's outputs: every topic it publishes at an update, the range-safety
DiagnosticStatus on /diagnostics, and the measurement sources' bookkeeping (the faults
counted, a source gone silent and back)."""

from __future__ import annotations

import math
import time
from collections import deque

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.node import Node
from sensor_msgs.msg import NavSatFix
from sounding_ros_interfaces.msg import ImpactPrediction, RangeSafetyStatus, Status
from visualization_msgs.msg import MarkerArray

from sounding_ros.env.environment import Environment
from sounding_ros.ros.impact_msgs import (
    iip_fix,
    prediction_to_msg,
    safety_to_msg,
    tracker_geojson,
    tracker_markers,
)
from sounding_ros.ros.qos import DIAGNOSTICS, DIAGNOSTICS_TOPIC, LATCHED
from sounding_ros.ros.status import StatusReporter
from sounding_ros.ros.tracker_core import TrackerUpdate
from sounding_ros.tracking.landing import LandingForecast
from sounding_ros.tracking.range_safety import RangeFile

__all__ = ["TOPICS", "TrackerPublishers", "SourceWatch"]

#: the tracker's topics (relative: resolved in the node's namespace)
TOPICS = {"prediction": "tracking/impact_prediction", "safety": "tracking/range_safety",
          "iip_fix": "tracking/iip_fix", "vacuum_fix": "tracking/vacuum_iip_fix",
          "geojson": "tracking/iip_geojson", "markers": "tracking/markers"}
#: the IIP track drawn on the map keeps this many points (one per update, decimated by 2
#: when full: the whole flight at a resolution that halves as it grows)
_TRACK_POINTS = 400
_LATENCIES = 1000


class TrackerPublishers:
    """Every output of an update; the range-safety status on /diagnostics (ERROR on an
    alarm), again every period with its age."""

    def __init__(self, node: Node, status: StatusReporter, rng: RangeFile) -> None:
        self._node, self._status, self.range = node, status, rng
        self.prediction = node.create_publisher(ImpactPrediction, TOPICS["prediction"],
                                                LATCHED)
        self.safety = node.create_publisher(RangeSafetyStatus, TOPICS["safety"], LATCHED)
        self.iip_fix = node.create_publisher(NavSatFix, TOPICS["iip_fix"], LATCHED)
        self.vacuum_fix = node.create_publisher(NavSatFix, TOPICS["vacuum_fix"], LATCHED)
        self.markers = node.create_publisher(MarkerArray, TOPICS["markers"], LATCHED)
        self._diag = node.create_publisher(DiagnosticArray, DIAGNOSTICS_TOPIC, DIAGNOSTICS)
        self.geojson = None
        try:        # Foxglove's Map panel draws foxglove_msgs/msg/GeoJSON (no other type)
            from foxglove_msgs.msg import GeoJSON
            self._geojson_type = GeoJSON
            self.geojson = node.create_publisher(GeoJSON, TOPICS["geojson"], LATCHED)
        except ImportError:
            node.get_logger().warning(
                "foxglove_msgs is not installed: no GeoJSON of the IIP on "
                f"{TOPICS['geojson']} (apt install ros-jazzy-foxglove-msgs)")
        self.track: list[tuple[float, float]] = []
        self.latencies_s: deque[float] = deque(maxlen=_LATENCIES)
        self.display_latencies_s: deque[float] = deque(maxlen=_LATENCIES)
        self._last_diag: tuple[int, str, list[KeyValue]] | None = None
        self._last_time = math.nan

    def publish(self, stamp, liftoff_s: float, u: TrackerUpdate, env: Environment,
                t0: float = math.nan, landings: LandingForecast | None = None) -> None:
        """Everything of an update; ``t0`` (perf_counter when its measurement came in,
        NaN: not timed) times it to the IIP's topics (ImpactPrediction,
        RangeSafetyStatus, the two fixes: ``latencies_s``) and to the displays too
        (markers, GeoJSON, /diagnostics: ``display_latencies_s``)."""
        self.prediction.publish(prediction_to_msg(stamp, liftoff_s, u))
        judged = u.iip if u.iip.ok else u.vacuum
        gv = u.ground_velocity_en_mps if u.iip.ok else u.vacuum_ground_velocity_en_mps
        self.safety.publish(safety_to_msg(stamp, self.range, u.safety, judged, gv))
        cov = None if u.ellipse is None else u.ellipse.covariance_m2
        self.iip_fix.publish(iip_fix(stamp, u.iip, env, cov, "iip"))
        self.vacuum_fix.publish(iip_fix(stamp, u.vacuum, env, None, "vacuum_iip"))
        if math.isfinite(t0):
            self.latencies_s.append(time.perf_counter() - t0)
        if judged.ok:
            self.track.append((judged.longitude_deg, judged.latitude_deg))
            if len(self.track) > _TRACK_POINTS:
                self.track = self.track[::2]
        self.markers.publish(tracker_markers(stamp, u, self.range, env, landings))
        if self.geojson is not None:
            try:
                text = tracker_geojson(u, self.range, env, self.track, landings)
            except (ValueError, TypeError) as exc:      # a value GeoJSON cannot hold
                self._status.error("geojson_failed", f"no GeoJSON published: {exc}")
            else:
                self.geojson.publish(self._geojson_type(geojson=text))
        self._safety_diag(u)
        if math.isfinite(t0):
            self.display_latencies_s.append(time.perf_counter() - t0)

    def _safety_diag(self, u: TrackerUpdate) -> None:
        s = u.safety
        level = Status.ERROR if s.alarm else Status.OK
        msg = s.alarm_reason() if s.alarm else (
            f"IIP inside; {s.distance_m:,.0f} m from {s.nearest.name if s.nearest else '-'}")
        values = [KeyValue(key=k, value=v) for k, v in (
            ("status", s.status.value), ("iip_method", u.iip.method),
            ("time_since_liftoff_s", f"{u.state.time_s:.3f}"),
            ("distance_to_limit_m", f"{s.distance_m:.1f}"),
            ("time_to_crossing_s", f"{s.time_to_crossing_s:.2f}"),
            ("alarm_lead_time_s", f"{s.alarm_lead_time_s:g}"))]
        values += [KeyValue(key=f"{x.name}: inside", value=str(x.inside)) for x in s.limits]
        self._last_diag = (level, msg, values)
        self._last_time = time.time()
        self.republish()

    def republish(self) -> None:
        """The last range-safety status again (every period), with its age."""
        if self._last_diag is None or not self._node.context.ok():
            return
        level, msg, values = self._last_diag
        age = KeyValue(key="age_s", value=f"{time.time() - self._last_time:.1f}")
        st = DiagnosticStatus(level=bytes([int(level)]),
                              name=f"{self._node.get_fully_qualified_name()}: range safety",
                              message=msg, hardware_id="sounding_ros",
                              values=[*values, age])
        arr = DiagnosticArray(status=[st])
        arr.header.stamp = self._node.get_clock().now().to_msg()
        self._diag.publish(arr)

    @staticmethod
    def latency_summary(latencies_s) -> str:
        if not latencies_s:
            return "-"
        ms = np.asarray(latencies_s) * 1e3
        return (f"median {np.median(ms):.2f} ms, 95 % {np.percentile(ms, 95):.2f} ms over "
                f"{ms.size}")


class SourceWatch:
    """The measurement sources: when each was last heard, the faults counted, a source
    silent beyond ``timeout_s`` said (and its return)."""

    def __init__(self, status: StatusReporter, logger, timeout_s: float) -> None:
        self._status, self._log, self.timeout_s = status, logger, float(timeout_s)
        self.heard: dict[str, float] = {}
        self.silent: set[str] = set()
        self.faults: dict[str, int] = {}
        self.taken: dict[str, int] = {}
        self.last_fault = ""

    def took(self, source: str) -> None:
        """A measurement of ``source`` went to the filter (whatever came of it)."""
        self.taken[source] = self.taken.get(source, 0) + 1

    def tally(self) -> str:
        """The measurements taken and the faults, per kind: every status ends with it,
        so that a status lost to a newer one loses no count."""
        taken = ", ".join(f"{k} {n}" for k, n in sorted(self.taken.items())) or "none"
        return f"taken: {taken}; faults: {self.fault_text()}"

    def heard_from(self, source: str) -> None:
        self.heard[source] = time.monotonic()
        if source in self.silent:
            self.silent.discard(source)
            self._log.info(f"source back: {source}")
            self._status.values["silent sources"] = ", ".join(sorted(self.silent)) or "none"

    def fault(self, kind: str, reason: str) -> None:
        self.faults[kind] = self.faults.get(kind, 0) + 1
        self.last_fault = reason
        self._status.values["faults"] = self.fault_text()
        self._status.values["last fault"] = reason

    def fault_text(self) -> str:
        return ", ".join(f"{k} {n}" for k, n in sorted(self.faults.items())) or "none"

    def check(self) -> list[str]:
        """The sources newly silent (each said on ~/status as WARN)."""
        now = time.monotonic()
        new = [s for s, t in self.heard.items()
               if now - t > self.timeout_s and s not in self.silent]
        for s in new:
            self.silent.add(s)
            self.fault("silent", f"{s}: nothing heard for {now - self.heard[s]:.1f} s")
            self._log.warning(f"source silent: {s} (nothing for {self.timeout_s:g} s); "
                              "the filter goes on with the others, the IIP from its "
                              "prediction")
        if new:
            self._status.values["silent sources"] = ", ".join(sorted(self.silent))
        return new
