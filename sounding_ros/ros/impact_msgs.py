"""The flight tracker's values as messages: ImpactPrediction, RangeSafetyStatus, the
IIPs as NavSatFix (with their ground covariance), the GeoJSON for Foxglove's Map panel and
the MarkerArray for 3-D tools (frame ``launcher_enu``); and the two measurement messages
(sensor_msgs/NavSatFix, geometry_msgs/TwistWithCovarianceStamped) as filter
measurements, their damage said."""

from __future__ import annotations

import json
import math

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import TwistWithCovarianceStamped
from sensor_msgs.msg import NavSatFix, NavSatStatus
from sounding_ros_interfaces.msg import ImpactPrediction, RangeSafetyStatus
from std_msgs.msg import Header
from visualization_msgs.msg import Marker, MarkerArray

from sounding_ros.env.environment import Environment
from sounding_ros.planning.dispersion import ellipse_points
from sounding_ros.ros.geo import FRAME_ID, body_colour, landing_fix, make_marker, points_of
from sounding_ros.ros.tracker_core import TrackerUpdate
from sounding_ros.tracking.filter import Measurement
from sounding_ros.tracking.iip import ImpactPoint
from sounding_ros.tracking.landing import LandingForecast
from sounding_ros.tracking.range_safety import RangeFile, RangeSafety

__all__ = ["measurement_from_fix", "measurement_from_twist", "prediction_to_msg",
           "safety_to_msg", "iip_fix", "tracker_geojson", "tracker_markers",
           "stamp_s"]

COLOURS = {"drag": (0.95, 0.20, 0.20), "vacuum": (0.95, 0.75, 0.10),
           "safety_area": (0.90, 0.10, 0.10), "destruct_line": (0.95, 0.55, 0.10),
           "track": (0.20, 0.45, 0.95)}


def stamp_s(t: Time) -> float:
    """A stamp as POSIX seconds (NaN: none)."""
    if t.sec == 0 and t.nanosec == 0:
        return math.nan
    return t.sec + t.nanosec * 1e-9


def _cov3(flat, what: str) -> np.ndarray | None:
    """A 3x3 covariance, or None when the message says unknown (all zero)."""
    c = np.asarray(flat, float).reshape(3, 3)
    if not np.any(c):
        return None
    return c


def measurement_from_fix(msg: NavSatFix, time_s: float) -> tuple[Measurement | None, str]:
    """A NavSatFix as a position measurement at ``time_s`` since lift-off (its
    covariance when known, in the local ENU axes at the receiver, as REP 145 has it);
    (None, why) for a fix the receiver says it has not (STATUS_NO_FIX)."""
    if msg.status.status < NavSatStatus.STATUS_FIX:
        return None, f"status {msg.status.status}: the receiver has no fix"
    cov = None
    if msg.position_covariance_type != NavSatFix.COVARIANCE_TYPE_UNKNOWN:
        cov = _cov3(msg.position_covariance, "position_covariance")
        if cov is not None and msg.position_covariance_type == \
                NavSatFix.COVARIANCE_TYPE_DIAGONAL_KNOWN:
            cov = np.diag(np.diag(cov))
    return Measurement(time_s, "gnss", (float(msg.latitude), float(msg.longitude),
                                        float(msg.altitude)), cov), ""


def measurement_from_twist(msg: TwistWithCovarianceStamped,
                           time_s: float) -> tuple[Measurement | None, str]:
    """A velocity measurement: ``twist.twist.linear`` east/north/up in the local axes at
    the receiver (m/s), its covariance the 6x6's linear block (all zero: unknown)."""
    lin = msg.twist.twist.linear
    c6 = np.asarray(msg.twist.covariance, float).reshape(6, 6)
    cov = c6[:3, :3] if np.any(c6[:3, :3]) else None
    return Measurement(time_s, "velocity", None, None,
                       (float(lin.x), float(lin.y), float(lin.z)), cov), ""


def _f(x) -> float:
    return float(x) if x is not None else math.nan


def prediction_to_msg(stamp: Time, liftoff_s: float, u: TrackerUpdate) -> ImpactPrediction:
    m = ImpactPrediction(header=Header(stamp=stamp, frame_id=FRAME_ID))
    m.liftoff_stamp_s = float(liftoff_s)
    m.time_since_liftoff_s = float(u.state.time_s)
    m.update_source, m.update_outcome = u.result.source, u.result.outcome.value
    d = u.iip
    m.status, m.reason, m.method = d.status.value, d.reason, d.method
    m.latitude_deg, m.longitude_deg = _f(d.latitude_deg), _f(d.longitude_deg)
    m.east_m, m.north_m, m.range_m = _f(d.east_m), _f(d.north_m), _f(d.range_m)
    m.impact_time_since_liftoff_s = _f(d.impact_time_s)
    m.time_to_impact_s = _f(d.impact_time_s) - float(u.state.time_s)
    m.drag_fall_age_s = float(u.fall_age_s)
    m.fall_spread_age_s = float(u.spread_age_s)
    m.carry_sigma_m = float(u.carry_sigma_m)
    el = u.ellipse
    if el is not None:
        m.sigma_major_m, m.sigma_minor_m = el.sigma_major_m, el.sigma_minor_m
        m.major_azimuth_deg = el.major_azimuth_deg
        m.covariance_en_m2 = [float(v) for v in np.asarray(el.covariance_m2).reshape(-1)]
    else:
        m.sigma_major_m = m.sigma_minor_m = m.major_azimuth_deg = math.nan
        m.covariance_en_m2 = [math.nan] * 4
    m.ground_velocity_east_mps, m.ground_velocity_north_mps = u.ground_velocity_en_mps
    m.ground_speed_mps = math.hypot(*u.ground_velocity_en_mps)
    v = u.vacuum
    m.vacuum_status, m.vacuum_reason = v.status.value, v.reason
    m.vacuum_latitude_deg, m.vacuum_longitude_deg = _f(v.latitude_deg), _f(v.longitude_deg)
    m.vacuum_east_m, m.vacuum_north_m = _f(v.east_m), _f(v.north_m)
    m.vacuum_range_m = _f(v.range_m)
    m.vacuum_time_to_impact_s = _f(v.impact_time_s) - float(u.state.time_s)
    m.vacuum_ground_velocity_east_mps, m.vacuum_ground_velocity_north_mps = \
        u.vacuum_ground_velocity_en_mps
    m.position_enu_m = [float(c) for c in u.state.position_enu_m]
    m.velocity_enu_mps = [float(c) for c in u.state.velocity_enu_mps]
    m.state_covariance = [float(c) for c in np.asarray(u.covariance).reshape(-1)]
    return m


def safety_to_msg(stamp: Time, rng: RangeFile, s: RangeSafety, judged: ImpactPoint,
                  ground_velocity_en_mps: tuple[float, float]) -> RangeSafetyStatus:
    m = RangeSafetyStatus(header=Header(stamp=stamp, frame_id=FRAME_ID))
    m.range_name, m.range_source = rng.name, rng.source
    m.iip_method = judged.method
    m.iip_latitude_deg, m.iip_longitude_deg = _f(judged.latitude_deg), \
        _f(judged.longitude_deg)
    m.iip_ground_velocity_east_mps, m.iip_ground_velocity_north_mps = \
        (float(c) for c in ground_velocity_en_mps)
    m.status, m.reason, m.inside = s.status.value, s.reason, s.inside
    m.alarm, m.alarm_reason = s.alarm, s.alarm_reason()
    m.alarm_lead_time_s = float(s.alarm_lead_time_s)
    near = s.nearest
    m.nearest_limit = "" if near is None else near.name
    m.distance_to_limit_m = float(s.distance_m)
    m.time_to_crossing_s = float(s.time_to_crossing_s)
    m.limit_names = [x.name for x in s.limits]
    m.limit_kinds = [x.kind for x in s.limits]
    m.limit_inside = [bool(x.inside) for x in s.limits]
    m.limit_distance_m = [float(x.distance_m) for x in s.limits]
    m.limit_time_to_crossing_s = [float(x.time_to_crossing_s) for x in s.limits]
    return m


def iip_fix(stamp: Time, p: ImpactPoint, env: Environment, cov_en_m2=None,
            frame_id: str = "iip") -> NavSatFix:
    """An IIP as a fix at the ground height (NO_FIX when it has none)."""
    return landing_fix(stamp, _f(p.latitude_deg) if p.ok else math.nan,
                       _f(p.longitude_deg) if p.ok else math.nan, env.site.altitude_m,
                       cov_en_m2, frame_id=frame_id)


def _ring(lonlat) -> list[list[float]]:
    pts = [[float(lo), float(la)] for lo, la in lonlat]
    return pts + pts[:1]


def tracker_geojson(u: TrackerUpdate, rng: RangeFile, env: Environment,
                    track_lonlat: list[tuple[float, float]],
                    landings: LandingForecast | None = None) -> str:
    """The IIPs, the ellipse, the limit polygons, the ground track and each body's
    forecast landing (the last forecast: ok or held, its status and the time it is
    from), as GeoJSON (RFC 7946: [lon, lat]) for Foxglove's Map panel; NaN-free (a value
    GeoJSON cannot hold raises ValueError)."""
    feats = []
    for b in () if landings is None else landings.bodies:
        if b.ok:
            feats.append({"type": "Feature", "properties": {
                "name": f"landing: {b.body}", "status": b.status.value,
                "from_time_since_liftoff_s": round(float(b.from_time_s), 3)},
                "geometry": {"type": "Point", "coordinates": [b.longitude_deg,
                                                              b.latitude_deg]}})

    def point(p: ImpactPoint, name: str) -> None:
        if p.ok:
            feats.append({"type": "Feature", "properties": {"name": name,
                                                            "method": p.method},
                          "geometry": {"type": "Point", "coordinates": [
                              p.longitude_deg, p.latitude_deg]}})
    point(u.iip, "IIP")
    point(u.vacuum, "vacuum IIP")
    if u.ellipse is not None and u.iip.ok:
        c = np.asarray(u.ellipse.covariance_m2, float)
        if np.all(np.isfinite(c)):
            ring = ellipse_points((u.iip.east_m, u.iip.north_m), c, 3.0)
            if len(ring):
                from sounding_ros.planning.geometry import ground_geodetic
                lat, lon = ground_geodetic(env.site_frame(), ring[:, 0], ring[:, 1],
                                           env.site.altitude_m)
                feats.append({"type": "Feature", "properties": {"name": "IIP 3-sigma"},
                              "geometry": {"type": "Polygon", "coordinates": [
                                  _ring(zip(lon.tolist(), lat.tolist()))]}})
    for a in rng.areas:
        feats.append({"type": "Feature", "properties": {"name": a.name, "kind": a.kind},
                      "geometry": {"type": "Polygon",
                                   "coordinates": [_ring(a.lonlat(env))]}})
    if len(track_lonlat) >= 2:
        feats.append({"type": "Feature", "properties": {"name": "IIP track"},
                      "geometry": {"type": "LineString", "coordinates": [
                          [float(a), float(b)] for a, b in track_lonlat]}})
    return json.dumps({"type": "FeatureCollection", "features": feats}, allow_nan=False)


def tracker_markers(stamp: Time, u: TrackerUpdate, rng: RangeFile,
                    env: Environment, landings: LandingForecast | None = None
                    ) -> MarkerArray:
    """The vehicle, the IIPs, the 1/2/3-sigma ellipses, the limit polygons and each
    body's forecast landing (namespace ``landing/<body>``), in the launcher's ENU
    frame."""
    from sounding_ros.env.earth import geodetic_to_enu
    out = MarkerArray()
    out.markers.append(Marker(header=Header(stamp=stamp, frame_id=FRAME_ID),
                              action=Marker.DELETEALL))
    veh = make_marker(stamp, "vehicle", 0, Marker.SPHERE, COLOURS["track"], scale=300.0)
    veh.pose.position.x, veh.pose.position.y, veh.pose.position.z = \
        (float(c) for c in u.state.position_enu_m)
    out.markers.append(veh)
    for i, (p, key) in enumerate(((u.iip, "drag"), (u.vacuum, "vacuum"))):
        if p.ok:
            mk = make_marker(stamp, f"iip/{key}", i, Marker.SPHERE, COLOURS[key], scale=500.0)
            mk.pose.position.x, mk.pose.position.y = float(p.east_m), float(p.north_m)
            out.markers.append(mk)
    if u.ellipse is not None and u.iip.ok and np.all(np.isfinite(u.ellipse.covariance_m2)):
        for j, sigma in enumerate((1.0, 2.0, 3.0)):
            ring = ellipse_points((u.iip.east_m, u.iip.north_m),
                                  np.asarray(u.ellipse.covariance_m2, float), sigma)
            if len(ring):
                mk = make_marker(stamp, "iip/ellipses", j, Marker.LINE_STRIP, COLOURS["drag"],
                             width=60.0, alpha=1.0 - 0.25 * j)
                mk.points = points_of(np.column_stack([ring, np.zeros(len(ring))]))
                out.markers.append(mk)
    for k, bl in enumerate(() if landings is None else landings.bodies):
        if bl.ok:
            mk = make_marker(stamp, f"landing/{bl.body}", k, Marker.CYLINDER,
                             body_colour(bl.body, [x.body for x in landings.bodies]),
                             scale=400.0)
            mk.pose.position.x, mk.pose.position.y = float(bl.east_m), float(bl.north_m)
            out.markers.append(mk)
    sf = env.site_frame()
    for k, a in enumerate(rng.areas):
        if a.frame == "geodetic":
            v = np.asarray(a.vertices, float)
            e, n, _ = geodetic_to_enu(sf, v[:, 0], v[:, 1], env.site.altitude_m)
            xy = np.column_stack([e, n])
        else:
            xy = np.asarray(a.vertices, float)
        xy = np.vstack([xy, xy[:1]])
        mk = make_marker(stamp, f"range/{a.kind}", k, Marker.LINE_STRIP, COLOURS[a.kind],
                     width=150.0)
        mk.points = points_of(np.column_stack([xy, np.zeros(len(xy))]))
        out.markers.append(mk)
    return out
