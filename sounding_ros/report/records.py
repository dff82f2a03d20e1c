"""Flight records: one flight's whole history and summary as plain data.

A report is drawn from records, never from a simulation: the trajectory simulator makes
the record of the flight it flew (``record_of``), the ROS messages carry it
(``FlightRecord``/``HistoryTable``, converted in ``sounding_ros.ros.convert``), and
``sounding_ros.report.run_folder.write_run_records`` writes a run folder from the records
of the launch solution's three flights. The same function makes the records of flights
flown in this process (``write_run``), so the two routes give the same folder.

A run folder is read back as a :class:`RunRecord` (``run_folder.read_run``): the mission
summary, the run's own facts, the launch solution, the tables, the weighting curve, the
dispersion statistics and the launch verdict as typed, frozen values. The figures and the
page are drawn from it alone.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Mapping, Union

import numpy as np

if TYPE_CHECKING:
    from sounding_ros.decision import LaunchVerdict

__all__ = ["FlightRecord", "record_of", "track_columns", "thin_table",
           "TABLE_NAMES", "RUN_FLIGHTS", "STAGE_TRACK_PREFIX", "stage_track_table",
           "Scalar", "Place", "QCrossing", "SeparationSummary", "DeploymentSummary",
           "InflationSummary", "StagingSummary", "SiteSummary", "FlightSource",
           "RunSource", "MissionSummary", "FlightInfo", "RunInfo", "LaunchSolutionView",
           "RailTable", "Track", "DistanceTable", "WindTable", "WeightingRecord",
           "Ellipse", "Proportion", "BodyStats", "BodyDispersion", "SampleMode",
           "DispersionRecord", "VerdictRecord", "IipTrace", "ForecastTable",
           "TrueLanding", "LimitPolygon", "RehearsalRecord", "RunRecord"]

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


# -- a run folder, read back (run_folder.read_run) ---------------------------------------

#: a value shown as it was given (a count, a name, a seed): JSON's scalars
Scalar = Union[str, int, float, bool, None]


@dataclass(frozen=True)
class Place:
    """Where a body was (a landing, a target-q point): any of it may be unknown."""

    time_s: float | None = None
    altitude_m: float | None = None
    east_m: float | None = None
    north_m: float | None = None
    lat_deg: float | None = None
    lon_deg: float | None = None


@dataclass(frozen=True)
class QCrossing:
    """The ascent crossing a dynamic pressure on the way up."""

    q_pa: float | None
    time_s: float | None
    altitude_m: float | None


@dataclass(frozen=True)
class SeparationSummary:
    """The separation of the mission (every field None when it did not separate)."""

    time_s: float | None = None
    altitude_m: float | None = None
    dynamic_pressure_pa: float | None = None
    q_min_pa: float | None = None
    velocity_mps: float | None = None
    flight_path_deg: float | None = None
    condition_ok: bool = False
    trigger: str = "None"
    trigger_value: float | None = None


@dataclass(frozen=True)
class DeploymentSummary:
    duration_s: float | None = None
    line_stretch_velocity_mps: float | None = None
    min_distance_m: float | None = None


@dataclass(frozen=True)
class InflationSummary:
    duration_s: float | None = None
    opening_load_n: float | None = None


@dataclass(frozen=True)
class StagingSummary:
    """A lower stage of a multi-stage vehicle: its times since ignition."""

    stage: str
    ignition_time_s: float | None
    burnout_time_s: float | None
    separation_time_s: float | None


@dataclass(frozen=True)
class SiteSummary:
    name: str
    lat_deg: float | None
    lon_deg: float | None
    altitude_m: float | None


@dataclass(frozen=True)
class FlightSource:
    """Which simulator and wind flew one of the report's flights, and the tables that
    were sent thinned: (table, rows kept, rows flown)."""

    flight: str
    rocket_id: str
    wind_id: str
    thinned: tuple[tuple[str, int, int], ...]


@dataclass(frozen=True)
class RunSource:
    """Where a run's flights came from (a run folder written from the graph's messages)."""

    what: str
    flights: tuple[FlightSource, ...]
    recording_notes: tuple[str, ...]


@dataclass(frozen=True)
class MissionSummary:
    """The compensated mission's summary (``MissionResult.summary()``), as the report
    reads it."""

    rocket: str | None
    status: str | None
    failure_reason: str
    earth_model: str | None
    descent_model: str | None
    elevation_deg: float | None
    azimuth_deg: float | None
    rail_exit_time_s: float | None
    rail_exit_velocity_mps: float | None
    rail_exit_sinking_angle_deg: float | None
    rail_exit_sinking_rate_deg_s: float | None
    burnout_time_s: float | None
    burnout_velocity_mps: float | None
    max_mach: float | None
    max_dynamic_pressure_pa: float | None
    apogee_time_s: float | None
    apogee_altitude_m: float | None
    q_crossings: tuple[QCrossing, ...]
    separation: SeparationSummary
    deployment: DeploymentSummary
    inflation: InflationSummary
    sonde_landing: Place | None
    motor_landing: Place | None
    #: every body that lands (the summary's ``landings``), in its order
    landings: tuple[tuple[str, Place], ...]
    #: the summary's own ``<body>_landing`` entries (the sonde's, the motor's, the
    #: rocket's...), those given
    own_landings: tuple[tuple[str, Place], ...]
    staging: tuple[StagingSummary, ...]
    site: SiteSummary | None
    source: RunSource | None

    def landing(self, body: str) -> Place | None:
        """The landing of ``body``: its own ``<body>_landing``, else ``landings``'."""
        return next((p for b, p in self.own_landings + self.landings if b == body), None)


@dataclass(frozen=True)
class FlightInfo:
    """One of the run's three flights: its setting and where it met the target q."""

    elevation_deg: float | None
    azimuth_deg: float | None
    target_q_point: Place | None


@dataclass(frozen=True)
class RunInfo:
    """What ``write_run`` says of the run (``mission.json``'s ``run``)."""

    created_utc: str
    sounding_ros_version: str
    wind_provenance: str | None
    site: SiteSummary | None
    #: the setting flown (the mission's elevation where the run names none)
    elevation_deg: float | None
    target_q_pa: float | None
    target_altitude_m: float | None
    rail_front_exit_time_s: float | None
    rail_exit_time_s: float | None
    compensated: FlightInfo | None
    uncompensated: FlightInfo | None
    nominal_calm: FlightInfo | None
    #: (stage, file name) of each jettisoned stage's fall
    stage_tracks: tuple[tuple[str, str], ...]


@dataclass(frozen=True)
class LaunchSolutionView:
    """The launch solution as the page shows it: the run's setting, the compensation's
    numbers and the given launch solution over them."""

    nominal_elevation_deg: float | None
    nominal_azimuth_deg: float | None
    elevation_deg: float | None
    azimuth_deg: float | None
    #: (elevation, azimuth) of the preliminary setting (eq 26), None when not given
    preliminary: tuple[float | None, float | None] | None
    preliminary_miss_m: float | None
    objective: Scalar
    target_q_pa: float | None
    target_altitude_m: float | None
    altitude_before_m: float | None
    altitude_after_m: float | None
    residual_m: float | None
    residual_given: bool
    ballistic_wind_range_mps: float | None
    ballistic_wind_cross_mps: float | None
    ballistic_wind_east_mps: float | None
    ballistic_wind_north_mps: float | None
    iterations: Scalar
    simulations: Scalar
    weighting_simulations: Scalar
    weighting_from_cache: bool
    #: the simulations of the report's reference flights, when the solution names them
    report_simulations: tuple[Scalar, ...]
    wall_time_s: float | None
    converged: bool | None
    message: Scalar
    #: whether compensation data are given (else the setting flown is shown alone)
    compensated: bool
    #: the given launch solution's other scalar fields, in its order
    others: tuple[tuple[str, Scalar], ...]


@dataclass(frozen=True)
class RailTable:
    time_s: np.ndarray
    sinking_angle_deg: np.ndarray
    sinking_rate_deg_s: np.ndarray


@dataclass(frozen=True)
class Track:
    """A flight's path (an ascent, a body after separation, a stage's fall): the
    columns the report draws; lat/lon and q None where the file has none."""

    time_s: np.ndarray
    east_m: np.ndarray
    north_m: np.ndarray
    altitude_m: np.ndarray
    phase: np.ndarray | None = None
    dynamic_pressure_pa: np.ndarray | None = None
    lat_deg: np.ndarray | None = None
    lon_deg: np.ndarray | None = None

    def rows(self, keep: np.ndarray) -> "Track":
        """The rows where ``keep`` is true."""
        def cut(v):
            return None if v is None else v[keep]
        return Track(self.time_s[keep], self.east_m[keep], self.north_m[keep],
                     self.altitude_m[keep], cut(self.phase), cut(self.dynamic_pressure_pa),
                     cut(self.lat_deg), cut(self.lon_deg))


@dataclass(frozen=True)
class DistanceTable:
    time_since_separation_s: np.ndarray
    rocket_sonde_distance_m: np.ndarray


@dataclass(frozen=True)
class WindTable:
    altitude_m: np.ndarray
    east_mps: np.ndarray
    north_mps: np.ndarray
    speed_mps: np.ndarray


@dataclass(frozen=True)
class WeightingRecord:
    """The weighting curve (eq 27): layer tops (m MSL) and the factors (None: none)."""

    altitude_m: np.ndarray
    factor_range: np.ndarray | None
    factor_cross: np.ndarray | None
    simulations: Scalar


@dataclass(frozen=True)
class Ellipse:
    sigma: float | None
    semi_major_m: float | None
    semi_minor_m: float | None
    azimuth_deg: float | None


@dataclass(frozen=True)
class Proportion:
    """Samples outside the safety area of so many: P and its exact 95 % interval."""

    samples: Scalar
    count: Scalar
    probability: float | None
    ci95: tuple[float, float] | None
    unflown_samples: Scalar = None
    by_mode: tuple[tuple[str, "Proportion | None"], ...] = ()
    worst_case: "Proportion | None" = None

    def of_mode(self, mode: str) -> "Proportion | None":
        return next((p for m, p in self.by_mode if m == mode), None)


@dataclass(frozen=True)
class BodyStats:
    """A body's landing statistics of a dispersion."""

    mean_east_m: float | None
    mean_north_m: float | None
    mean_lat_deg: float | None
    mean_lon_deg: float | None
    #: (east-east, east-north, north-north) m^2; NaN where not given
    covariance_m2: tuple[float, float, float]
    cep50_m: float | None
    cep90_m: float | None
    probability_outside: float | None
    ellipses: tuple[Ellipse, ...]
    #: landed samples (the summary's count, else the sum of descent_modes)
    count: Scalar
    descent_modes: tuple[tuple[str, Scalar], ...]
    outside: Proportion | None


@dataclass(frozen=True)
class BodyDispersion:
    """One body of a dispersion: its statistics (None when not given) and its sample
    landing points, east/north m (finite ones only), with each one's descent mode."""

    body: str
    stats: BodyStats | None
    samples_en: np.ndarray | None
    sample_modes: np.ndarray | None


@dataclass(frozen=True)
class SampleMode:
    """The samples that landed in a descent mode, and an example of why."""

    mode: str
    count: Scalar
    example: Scalar


@dataclass(frozen=True)
class DispersionRecord:
    """A run's dispersion (``dispersion.json``) as the report reads it."""

    samples: Scalar
    failed_samples: Scalar
    landed_samples: Scalar
    seed: Scalar
    wall_time_s: float | None
    descent_model: Scalar
    sample_points: int
    safety_area_name: str | None
    safety_polygon_en: tuple[tuple[float, float], ...]
    failures_by_kind: tuple[tuple[str, Scalar], ...]
    sample_modes: tuple[SampleMode, ...]
    bodies: tuple[BodyDispersion, ...]


@dataclass(frozen=True)
class VerdictRecord:
    """The run's ``verdict.json``: the verdict, or why it could not be read."""

    verdict: "LaunchVerdict | None"
    problem: str | None = None


@dataclass(frozen=True)
class IipTrace:
    """The rehearsal's ``rehearsal.csv``: one row per ImpactPrediction the flight_tracker
    published, times since lift-off; ``miss_m`` is the geodesic to the tracked body's
    true impact; ``inside``/``alarm`` are 1 or 0 from the RangeSafetyStatus of the same
    stamp, NaN where none came; ``reason``: the alarm's reason of each row where the file
    has a ``reason`` column (None where it has none)."""

    time_s: np.ndarray
    latitude_deg: np.ndarray
    longitude_deg: np.ndarray
    miss_m: np.ndarray
    range_m: np.ndarray
    sigma_major_m: np.ndarray
    inside: np.ndarray
    alarm: np.ndarray
    method: np.ndarray
    status: np.ndarray
    reason: np.ndarray | None = None

    @property
    def alarms(self) -> np.ndarray:
        """The indices of the rows with an alarm, in time order."""
        return np.flatnonzero(self.alarm == 1.0)

    def first_at(self, t: float) -> int | None:
        """The first row at or after ``t`` whose IIP is ``ok`` with a range (None:
        none), as ``sounding mission --rehearse`` prints "the IIP at burnout + 5 s"."""
        ok = np.flatnonzero((self.time_s >= t) & (self.status == "ok")
                            & (self.range_m > 0.0))
        return int(ok[0]) if ok.size else None


@dataclass(frozen=True)
class ForecastTable:
    """The rehearsal's ``landing_forecast.csv``: one row per body of each LandingForecast
    of the tracker (``status`` ok, held or failed; ``from_time_s``: the state's time it
    was flown from; ``miss_m``: the geodesic to the body's true landing, NaN where there
    is none or no forecast landing)."""

    time_s: np.ndarray
    body: np.ndarray
    status: np.ndarray
    from_time_s: np.ndarray
    latitude_deg: np.ndarray
    longitude_deg: np.ndarray
    landing_time_s: np.ndarray
    miss_m: np.ndarray
    reason: np.ndarray

    @property
    def bodies(self) -> tuple[str, ...]:
        """The bodies, in the order they first appear."""
        return tuple(dict.fromkeys(str(b) for b in self.body))


@dataclass(frozen=True)
class TrueLanding:
    """Where and when (s since lift-off) a body of the rehearsal's true flight landed
    (``truth.csv``)."""

    body: str
    latitude_deg: float
    longitude_deg: float
    time_s: float


@dataclass(frozen=True)
class LimitPolygon:
    """A polygon of the range file the tracker judged the IIP against: its name, kind
    (``safety_area`` or ``destruct_line``) and (lon_deg, lat_deg) vertices."""

    name: str
    kind: str
    lonlat: tuple[tuple[float, float], ...]


@dataclass(frozen=True)
class RehearsalRecord:
    """The rehearsal of ``sounding mission --rehearse`` (docs/rehearsal.md): the IIP
    trace, the landing forecasts and the true landings (each None or empty where the
    folder lacks its file), the range's limit lines and where they came from, and what
    the report could not find (``notes``)."""

    iip: IipTrace | None
    forecasts: ForecastTable | None
    truth: tuple[TrueLanding, ...]
    limits: tuple[LimitPolygon, ...]
    range_name: str = ""
    range_source: str = ""
    alarm_lead_time_s: float | None = None
    notes: tuple[str, ...] = ()

    def true_landing(self, body: str) -> TrueLanding | None:
        """The true landing of ``body`` (None: the folder has none)."""
        return next((t for t in self.truth if t.body == body), None)

    @property
    def true_impact(self) -> TrueLanding | None:
        """The true impact the IIP is measured against: the tracked ballistic body's,
        the spent motor's, else the rocket's (as the main job takes it)."""
        return self.true_landing("motor") or self.true_landing("rocket")


@dataclass(frozen=True)
class RunRecord:
    """A run folder, read whole (``run_folder.read_run``): what the figures and the page
    are drawn from. A table, the weighting, the dispersion, the verdict or the rehearsal
    is None when the folder holds none."""

    dir: Path
    mission: MissionSummary
    info: RunInfo
    launch_solution: LaunchSolutionView
    rail: RailTable | None
    ascent: Track | None
    uncompensated: Track | None
    nominal_calm: Track | None
    distance: DistanceTable | None
    sonde_track: Track | None
    motor_track: Track | None
    #: (stage, its fall) for each of info.stage_tracks (None: its file is missing)
    stage_falls: tuple[tuple[str, Track | None], ...]
    wind: WindTable | None
    weighting: WeightingRecord | None
    dispersion: DispersionRecord | None
    verdict: VerdictRecord | None
    #: the folder's files (not report.html), sorted
    files: tuple[str, ...]
    #: the rehearsal (``sounding mission --rehearse``); None: the folder holds none
    rehearsal: RehearsalRecord | None = None
