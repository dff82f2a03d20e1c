"""Flight records: one flight's whole history and summary as plain data.

A report is drawn from records, never from a simulation: the trajectory simulator makes
the record of the flight it flew (``record_of``), the ROS messages carry it
(``FlightRecord``/``HistoryTable``, converted in ``sounding_ros.ros.convert``), and
``sounding_ros.report.html.write_run_records`` writes a run folder from the records of
the launch solution's three flights. The same function makes the records of flights
flown in this process (``write_run``), so the two routes give the same folder.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Mapping

import numpy as np

__all__ = ["FlightRecord", "record_of", "track_columns", "thin_table",
           "TABLE_NAMES", "RUN_FLIGHTS", "STAGE_TRACK_PREFIX", "stage_track_table"]

#: the flights of a launch solution's report, in the order they are recorded
RUN_FLIGHTS = ("compensated", "uncompensated", "nominal_calm")

#: the tables a record may hold, besides one per jettisoned stage (stage_track_table)
TABLE_NAMES = ("rail", "ascent", "distance", "sonde_track", "motor_track")

#: a jettisoned stage's fall, from its separation to the ground: "stage_track:<stage>"
STAGE_TRACK_PREFIX = "stage_track:"


def stage_track_table(stage: str) -> str:
    """The name of the table that holds the fall of the jettisoned stage ``stage``."""
    return STAGE_TRACK_PREFIX + stage


@dataclass(frozen=True)
class FlightRecord:
    """One flight: how it was flown, the phase model's summary, the rail's times, its
    events (name, time_s, altitude_m, east_m, north_m, body) and its history tables
    (name -> columns; every column a 1-D array of the table's rows, "phase" text)."""

    flight: str
    elevation_deg: float
    azimuth_deg: float
    status: str
    mission: bool
    summary: Mapping[str, Any]
    rail: Mapping[str, Any] | None
    events: tuple[Mapping[str, Any], ...]
    tables: Mapping[str, Mapping[str, np.ndarray]] = field(default_factory=dict)
    wall_time_s: float = math.nan
    rocket_id: str = ""
    wind_id: str = ""
    #: the tables sent thinned (name -> (rows kept, rows flown)); empty: every row
    thinned: Mapping[str, tuple[int, int]] = field(default_factory=dict)

    def event(self, name: str, body: str = "rocket") -> Mapping[str, Any] | None:
        """The first event ``name`` of ``body`` ("rocket": the ascent; "motor"), or None."""
        return next((e for e in self.events if e.get("name") == name
                     and e.get("body", "rocket") == body), None)

    def table(self, name: str) -> Mapping[str, np.ndarray] | None:
        return self.tables.get(name)

    @property
    def stages(self) -> tuple[str, ...]:
        """The jettisoned stages whose falls the record holds (stage_track_table)."""
        return tuple(t[len(STAGE_TRACK_PREFIX):] for t in self.tables
                     if t.startswith(STAGE_TRACK_PREFIX))


def track_columns(track, env) -> dict[str, np.ndarray]:
    """A body's track after separation with lat/lon, airspeed and dynamic pressure, in
    the environment it flew (its wind and atmosphere)."""
    from sounding_ros.env.earth import enu_to_geodetic, site_frame
    site = env.site
    p, v, alt = track.position_enu_m, track.velocity_enu_mps, track.altitude_m
    sf = site_frame(site.latitude_deg, site.longitude_deg, site.altitude_m)
    lat, lon, _ = enu_to_geodetic(sf, p[:, 0], p[:, 1], p[:, 2])
    air = v - np.asarray(env.wind_enu(alt))
    airspeed = np.linalg.norm(air, axis=1)
    rho = np.asarray(env.atmosphere.at(alt).density_kgpm3)
    return {"time_s": track.time_s, "phase": track.phase, "east_m": p[:, 0],
            "north_m": p[:, 1], "up_m": p[:, 2], "altitude_m": alt, "lat_deg": lat,
            "lon_deg": lon, "vel_east_mps": v[:, 0], "vel_north_mps": v[:, 1],
            "vel_up_mps": v[:, 2], "airspeed_mps": airspeed,
            "dynamic_pressure_pa": 0.5 * rho * airspeed ** 2}


def _events(res, body: str) -> list[dict]:
    return [{"name": ev.name, "time_s": float(ev.time_s), "altitude_m": float(ev.altitude_m),
             "east_m": float(ev.state[0]), "north_m": float(ev.state[1]), "body": body,
             "value": float(ev.value)} for ev in res.events]


def _rail(rail) -> tuple[dict, dict]:
    table = {"time_s": rail.time_s, "travel_m": rail.travel_m,
             "velocity_mps": rail.velocity_mps, "sinking_angle_deg": rail.sinking_angle_deg,
             "sinking_rate_deg_s": rail.sinking_rate_deg_s}
    info = {"front_exit_time_s": rail.front_exit_time_s, "exit_time_s": rail.exit_time_s,
            "exit_velocity_mps": rail.exit_velocity_mps}
    return table, info


def record_of(result, env, flight: str, *, rocket_id: str = "",
              wind_id: str = "") -> FlightRecord:
    """The record of a flight flown here: a ``sim.mission.MissionResult`` (the whole
    phase model) or a ``sim.ascent.FlightResult`` (an ascent), in the ``env`` it flew."""
    from sounding_ros.sim.mission import MissionResult
    if isinstance(result, MissionResult):
        asc = result.ascent
        rail_table, rail_info = _rail(asc.rail)
        tables: dict[str, Mapping] = {
            "rail": rail_table, "ascent": asc.history(),
            "distance": {"time_since_separation_s": result.distance_time_s,
                         "rocket_sonde_distance_m": result.distance_m}}
        for name, track in (("sonde_track", result.sonde), ("motor_track", result.motor)):
            if track is not None:
                tables[name] = track_columns(track, env)
        for stage, track in result.stages.items():
            tables[stage_track_table(stage)] = track_columns(track, env)
        events = _events(asc, "rocket")
        motor = result.motor
        for ev in result.motor_events:
            e = {"name": ev.name, "time_s": float(ev.time_s),
                 "altitude_m": float(ev.altitude_m), "body": "motor",
                 "value": float(ev.value), "east_m": math.nan, "north_m": math.nan}
            if motor is not None and motor.time_s.size:
                e["east_m"] = float(np.interp(ev.time_s, motor.time_s,
                                              motor.position_enu_m[:, 0]))
                e["north_m"] = float(np.interp(ev.time_s, motor.time_s,
                                               motor.position_enu_m[:, 1]))
            events.append(e)
        return FlightRecord(flight, float(asc.elevation_deg), float(asc.azimuth_deg),
                            str(asc.status), True, result.summary(), rail_info,
                            tuple(events), tables, float(result.wall_time_s), rocket_id,
                            wind_id)
    rail_table, rail_info = _rail(result.rail)
    return FlightRecord(flight, float(result.elevation_deg), float(result.azimuth_deg),
                        str(result.status), False, result.summary(), rail_info,
                        tuple(_events(result, "rocket")),
                        {"rail": rail_table, "ascent": result.history()},
                        float(result.wall_time_s), rocket_id, wind_id)


def thin_table(columns: Mapping[str, np.ndarray], max_rows: int) -> dict[str, np.ndarray]:
    """Every k-th row of a table (k the smallest that keeps at most ``max_rows``, the
    last row always kept); the table itself when it is short enough or max_rows <= 0."""
    cols = {k: np.asarray(v) for k, v in columns.items()}
    n = len(next(iter(cols.values()))) if cols else 0
    if max_rows <= 0 or n <= max_rows:
        return cols
    k = math.ceil((n - 1) / max(1, max_rows - 1))
    idx = np.unique(np.r_[np.arange(0, n, k), n - 1])
    return {name: v[idx] for name, v in cols.items()}
