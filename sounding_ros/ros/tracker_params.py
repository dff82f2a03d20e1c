"""flight_tracker's parameter table (``sounding_ros.ros.params.Param``), kept beside the
node so that the node module stays a thin adapter; the generated reference
(docs/reference.md) reads it as the node's ``PARAMS``."""

from __future__ import annotations

from sounding_ros.ros.params import Param
from sounding_ros.ros.radar_input import RADAR_STATIONS_HELP
from sounding_ros.tracking.filter import FUTURE_TOLERANCE_S

__all__ = ["PARAMS"]

PARAMS = [
    Param("rocket", "paper", "Rocket YAML or built-in name (its a-priori thrust, mass and "
          "drag are the process model's).", read_only=True),
    Param("earth", "wgs84", "Earth model: wgs84, flat, sphere or sphere_inertial.",
          read_only=True),
    Param("earth_radius_m", 0.0, "The round Earth's radius, m (0: the model's own).",
          read_only=True),
    Param("range", "", "Range file of the limit lines (empty: config/range.yaml).",
          read_only=True),
    Param("liftoff_time_s", 0.0, "Lift-off epoch, POSIX s (0: found from the first fixes "
          "off the launcher).", (0.0, 1.0e10), read_only=True),
    Param("nominal_elevation_deg", 80.0, "Launcher elevation of the nominal flight (the "
          "lift-off is found on it; the plan's until a launch solution comes), deg.",
          (1.0, 90.0), read_only=True),
    Param("nominal_azimuth_deg", 0.0, "Launcher azimuth until a launch solution comes, deg "
          "clockwise from north.", (-360.0, 360.0), read_only=True),
    Param("fall_spread_period_s", 5.0, "The fall model's spread (16 falls of the "
          "uncertainty model's draws, about 1 s) is added to the IIP ellipse at most "
          "this often (wall time), s.", (0.1, 3600.0), read_only=True),
    Param("landing_period_s", 1.0, "Each body's landing is forecast at most this often "
          "(wall time), s.", (0.05, 3600.0), read_only=True),
    Param("tracked_body", "sonde", "The body carrying the tracked receiver after the "
          "separation.", read_only=True),
    Param("site_latitude_deg", 40.0, "Launcher latitude until a wind profile gives the "
          "site, deg.", (-90.0, 90.0), read_only=True),
    Param("site_longitude_deg", 100.0, "Launcher longitude until a wind profile, deg.",
          (-180.0, 180.0), read_only=True),
    Param("site_altitude_m", 1000.0, "Launcher altitude above MSL until a wind profile, m.",
          (-500.0, 9000.0), read_only=True),
    Param("drag_iip_period_s", 0.5, "The IIP with drag is computed at most this often, s "
          "(by the worker; carried to every update).", (0.0, 60.0), read_only=True),
    Param("worker_process", True, "Fly the falls, the spread and the landing forecasts "
          "in a process of their own (false: on a thread of the node's, sharing its "
          "interpreter lock with the updates).", read_only=True),
    Param("silence_timeout_s", 2.0, "A source heard from and then silent this long is "
          "reported, s.", (0.1, 3600.0), read_only=True),
    Param("reliable_inputs", False, "Subscribe to the fixes and velocities reliably (false: "
          "rclpy's sensor-data QoS, best effort, which takes best-effort and reliable "
          "publishers alike, and may drop a sample under load).", read_only=True),
    Param("future_tolerance_s", FUTURE_TOLERANCE_S, "A measurement stamped later than the "
          "node's clock by more than this is refused, s.", (0.0, 3600.0), read_only=True),
    Param("radar_stations", "", RADAR_STATIONS_HELP, read_only=True, dynamic_typing=True),
]
