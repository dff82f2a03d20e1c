"""A run folder: writing one (:func:`write_run`, :func:`write_run_records`) and reading
one back as a typed :class:`~sounding_ros.report.records.RunRecord` (:func:`read_run`).

:func:`write_run` writes what the figures need as CSV and JSON, from results the caller
flew (``sounding_ros.planning.flights.fly_run``: the compensated mission, the nominal
(uncompensated) setting in the same wind and in calm air, to apogee), the environment's
wind and air, and whatever compensation, weighting curve and dispersion results the
caller hands over; it never simulates. :func:`write_run_records` does the same from
flight records (``report.records``), those the graph's messages carry included
(``app.report_cmd.run_from_messages``).

:func:`read_run` is the one place the report reads the folder's JSON and CSV: every
field it uses is checked here (a :class:`ReportError` names the file and the field), and
the figures (``report.figures``) and the page (``report.page``) are drawn from the record
it returns. The files and their columns are documented in ``docs/report.md``. CSV files:
one header row, SI units in the column names, ``%.9g`` numbers, an empty cell for a
missing (NaN) value. JSON files: non-finite numbers are written as ``null``.

A folder of ``sounding mission --rehearse`` also holds the rehearsal's files
(:data:`REHEARSAL_FILES`: rehearsal.csv, landing_forecast.csv, truth.csv, written by the
main job): :func:`read_rehearsal` reads them, checked cell by cell (a damaged one is a
ReportError naming the file, the line and the column), with the range's limit lines
(the flight_tracker's range file), into ``RunRecord.rehearsal``.
"""

from __future__ import annotations

import csv
import dataclasses
import json
import math
import re
import time
from datetime import datetime, timezone
from pathlib import Path
from typing import Any, Callable, Mapping

import numpy as np

from sounding_ros.errors import ReportError
from sounding_ros.files import atomic_output, write_text_atomic
from sounding_ros.report.format import nan_of, num
from sounding_ros.report.records import (
    BodyDispersion,
    BodyStats,
    DeploymentSummary,
    DispersionRecord,
    DistanceTable,
    Ellipse,
    FlightInfo,
    FlightSource,
    ForecastTable,
    IipTrace,
    InflationSummary,
    LaunchSolutionView,
    LimitPolygon,
    MissionSummary,
    Place,
    Proportion,
    QCrossing,
    RailTable,
    RehearsalRecord,
    RunInfo,
    RunRecord,
    RunSource,
    SampleMode,
    Scalar,
    SeparationSummary,
    SiteSummary,
    StagingSummary,
    Track,
    TrueLanding,
    VerdictRecord,
    WeightingRecord,
    WindTable,
    stage_track_table,
)

__all__ = ["write_run", "write_run_records", "run_contents", "RunContents",
           "outside_summary", "read_run", "read_mission", "run_record", "run_record_of",
           "mission_summary", "plain", "read_csv", "ReportError", "RUN_FILES",
           "REHEARSAL_FILES", "REHEARSAL_READ_COLUMNS", "read_rehearsal",
           "read_rehearsal_csv"]

#: The files :func:`write_run` may write (the last five only when their data are given),
#: besides one stage_track_<stage>.csv per jettisoned stage (mission.json's
#: run.stage_tracks names them).
RUN_FILES = ("mission.json", "rail.csv", "ascent.csv", "uncompensated_ascent.csv",
             "nominal_calm_ascent.csv", "distance.csv", "sonde_track.csv",
             "motor_track.csv", "wind.csv", "weighting.json", "compensation.json",
             "dispersion.json", "verdict.json")


# -- plain files -------------------------------------------------------------------------

def plain(x: Any) -> Any:
    """JSON-ready: dicts, lists, finite floats (non-finite -> None), ints, bools, str."""
    if x is None or isinstance(x, str):
        return x
    if isinstance(x, (bool, np.bool_)):
        return bool(x)
    if isinstance(x, (int, np.integer)):
        return int(x)
    if isinstance(x, (float, np.floating)):
        f = float(x)
        return f if math.isfinite(f) else None
    if isinstance(x, Mapping):
        return {str(k): plain(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [plain(v) for v in x]
    if isinstance(x, np.ndarray):
        return plain(x.tolist())
    if isinstance(x, Path):
        return str(x)
    if hasattr(x, "to_json"):
        return plain(x.to_json())
    if hasattr(x, "summary") and callable(x.summary):
        return plain(x.summary())
    if dataclasses.is_dataclass(x) and not isinstance(x, type):
        return plain(dataclasses.asdict(x))
    return str(x)


def _write_json(path: Path, data: Any) -> None:
    write_text_atomic(path, json.dumps(plain(data), indent=2, allow_nan=False) + "\n")


def _write_csv(path: Path, columns: Mapping[str, Any]) -> None:
    names = list(columns)
    cols = [np.asarray(columns[k]) for k in names]
    n = {len(c) for c in cols}
    if len(n) > 1:
        raise ValueError(f"{path.name}: columns of unequal length {sorted(n)}")
    text = []
    for c in cols:
        if c.dtype.kind == "f":
            text.append([f"{v:.9g}" if math.isfinite(v) else "" for v in c.tolist()])
        else:
            text.append([str(v) for v in c.tolist()])
    with atomic_output(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(names)
        w.writerows(zip(*text))


def read_csv(path: Path) -> dict[str, np.ndarray]:
    """Columns of a CSV: float arrays (empty cells NaN), or str arrays where not numeric."""
    with open(path, newline="") as fh:
        reader = csv.reader(fh)
        try:
            header = next(reader)
        except StopIteration:
            raise ReportError(f"{path}: empty file (no header row)") from None
        rows = [r for r in reader if r]
    out: dict[str, np.ndarray] = {}
    for j, name in enumerate(header):
        col = [r[j] if j < len(r) else "" for r in rows]
        try:
            out[name] = np.array([float(v) if v.strip() else math.nan for v in col],
                                 dtype=float)
        except ValueError:
            out[name] = np.array(col, dtype=str)
    return out


def _read_json(path: Path) -> Any:
    try:
        return json.loads(path.read_text())
    except ValueError as exc:
        raise ReportError(f"{path}: not valid JSON ({exc})") from None


# -- write_run -------------------------------------------------------------------------

def _wind_columns(env) -> dict[str, np.ndarray]:
    """The measured layers (calm: the two ends of the flight) with the air the flight
    had there (the environment's atmosphere: measured, or US 1976)."""
    from sounding_ros.env.wind import WindProfile
    wind = env.wind or WindProfile.calm(env.site.altitude_m, 120_000.0)
    e, n = wind.east_mps, wind.north_mps
    air = env.atmosphere.at(wind.altitude_m)
    return {"altitude_m": wind.altitude_m, "east_mps": e, "north_mps": n,
            "up_mps": wind.up_mps, "speed_mps": np.hypot(e, n),
            # meteorological: the direction the wind blows from, clockwise from north
            "direction_from_deg": np.degrees(np.arctan2(-e, -n)) % 360.0,
            "temperature_k": np.asarray(air.temperature_k),
            "pressure_pa": np.asarray(air.pressure_pa),
            "density_kgpm3": np.asarray(air.density_kgpm3)}


def _flight_point(rec, name: str, body: str = "rocket") -> dict | None:
    ev = rec.event(name, body)
    if ev is None:
        return None
    return {"time_s": ev["time_s"], "altitude_m": ev["altitude_m"], "east_m": ev["east_m"],
            "north_m": ev["north_m"]}


def _flight_info(rec, target_q: float) -> dict:
    return {"elevation_deg": rec.elevation_deg, "azimuth_deg": rec.azimuth_deg,
            "status": rec.status, "target_q_point": _flight_point(rec, f"q_{target_q:g}"),
            "apogee": _flight_point(rec, "apogee"), "wall_time_s": rec.wall_time_s}


def _as_dict(obj: Any) -> dict | None:
    if obj is None:
        return None
    if isinstance(obj, (str, Path)):
        return _read_json(Path(obj))
    d = plain(obj)
    if not isinstance(d, dict):
        raise TypeError(f"expected a dict, a result with to_json() or a JSON file path, "
                        f"got {type(obj).__name__}")
    return d


def _derived_launch_solution(setting: dict, comp: dict | None) -> dict:
    ls = dict(setting)
    if comp:
        for key in ("elevation_deg", "azimuth_deg", "preliminary_elevation_deg",
                    "preliminary_azimuth_deg", "nominal_elevation_deg",
                    "nominal_azimuth_deg", "objective", "target_altitude_m",
                    "altitude_at_target_q_before_m", "altitude_at_target_q_after_m",
                    "residual_m", "ballistic_wind_east_mps", "ballistic_wind_north_mps",
                    "ballistic_wind_range_mps", "ballistic_wind_cross_mps", "iterations",
                    "simulations", "weighting_simulations", "weighting_from_cache",
                    "converged", "message", "wall_time_s"):
            if key in comp:
                ls[key] = comp[key]
        if "target_q_pa" in comp:
            ls["target_dynamic_pressure_pa"] = comp["target_q_pa"]
    return ls


def write_run(run_dir: str | Path, *, rocket, env, flights, compensation=None,
              weighting=None, dispersion=None, launch_solution: Mapping | None = None,
              extra: Mapping | None = None, verdict=None) -> Path:
    """Write the data the figures need into ``run_dir``, from results flown elsewhere.

    ``rocket``: the ``Rocket`` flown; ``env``: the ``Environment`` the run flew in;
    ``flights``: the run's ``planning.flights.RunFlights`` (the mission at the setting,
    the uncompensated and the calm no-wind ascents). ``compensation``: a
    ``CompensationResult`` or its ``to_json()`` dict; ``weighting``: a ``WeightingCurve``
    or its dict; ``dispersion``: the dispersion summary dict (or an object with
    ``summary()``/``to_json()``, or a JSON file path), written as given; ``verdict``: the
    launch decision (a ``decision.LaunchVerdict`` or its ``to_json()`` dict). Returns the
    folder. Nothing here simulates: the flights become records
    (``report.records.record_of``) and :func:`write_run_records` writes them.
    """
    from sounding_ros.report.records import record_of
    records = {"compensated": record_of(flights.mission, env, "compensated"),
               "uncompensated": record_of(flights.uncompensated, env, "uncompensated"),
               "nominal_calm": record_of(flights.calm, env, "nominal_calm")}
    return write_run_records(
        run_dir, records=records, env=env, rocket_name=rocket.name,
        rocket_source=str(rocket.source or ""), target_q_pa=flights.target_q_pa,
        nominal_elevation_deg=flights.nominal_elevation_deg,
        nominal_azimuth_deg=flights.nominal_azimuth_deg, compensation=compensation,
        weighting=weighting, dispersion=dispersion, launch_solution=launch_solution,
        extra=extra, verdict=verdict)


def write_run_records(run_dir: str | Path, *, records: Mapping[str, Any], env,
                      rocket_name: str, rocket_source: str = "", target_q_pa: float,
                      nominal_elevation_deg: float, nominal_azimuth_deg: float,
                      compensation=None, weighting=None, dispersion=None,
                      launch_solution: Mapping | None = None,
                      extra: Mapping | None = None, verdict=None) -> Path:
    """Write a run folder from flight records (``report.records.FlightRecord``):
    ``records`` maps "compensated" (a mission), "uncompensated" and "nominal_calm" (to
    apogee, the target q among their crossings) to the record of that flight, made
    here or received from the graph (``LaunchSolution.flights``). ``env``: the
    environment they flew (its wind and air go into wind.csv). Returns the folder."""
    t0 = time.perf_counter()
    contents = run_contents(
        records=records, env=env, rocket_name=rocket_name, rocket_source=rocket_source,
        target_q_pa=target_q_pa, nominal_elevation_deg=nominal_elevation_deg,
        nominal_azimuth_deg=nominal_azimuth_deg, compensation=compensation,
        weighting=weighting, dispersion=dispersion, launch_solution=launch_solution,
        extra=extra, verdict=verdict, where=str(run_dir))
    run = Path(run_dir)
    run.mkdir(parents=True, exist_ok=True)
    for name, cols in contents.tables.items():
        _write_csv(run / name, cols)
    summary = contents.jsons["mission.json"]
    for name, data in contents.jsons.items():
        if name != "mission.json":
            _write_json(run / name, data)
    summary["run"]["write_wall_time_s"] = time.perf_counter() - t0
    _write_json(run / "mission.json", summary)
    return run


@dataclasses.dataclass(frozen=True)
class RunContents:
    """What a run folder holds before it is written: its CSV tables (file -> columns)
    and its JSON files (file -> data, mission.json last), in the order written."""

    tables: dict[str, Mapping[str, Any]]
    jsons: dict[str, Any]

    @property
    def files(self) -> list[str]:
        return list(self.tables) + list(self.jsons)


def run_contents(*, records: Mapping[str, Any], env, rocket_name: str,
                 rocket_source: str = "", target_q_pa: float, nominal_elevation_deg: float,
                 nominal_azimuth_deg: float, compensation=None, weighting=None,
                 dispersion=None, launch_solution: Mapping | None = None,
                 extra: Mapping | None = None, verdict=None,
                 where: str = "the run") -> RunContents:
    """The files :func:`write_run_records` writes (its arguments), made in memory."""
    missing = [k for k in ("compensated", "uncompensated", "nominal_calm")
               if k not in records]
    if missing:
        raise ReportError(f"{where}: no record of the {', '.join(missing)} flight(s): a "
                          "report needs the compensated mission and both references")
    comp = _as_dict(compensation)
    mission = records["compensated"]
    if not mission.mission:
        raise ReportError(f"{where}: the compensated flight's record holds an ascent, "
                          "not a mission (no recovery phases)")
    target_alt = None
    for src in (comp or {}, launch_solution or {}):
        if src.get("target_altitude_m") is not None:
            target_alt = float(src["target_altitude_m"])
            break
    tables, stage_tracks = _run_tables(records, env)
    jsons = {name: data for name, data in (
        ("weighting.json", _as_dict(weighting)), ("compensation.json", comp),
        ("dispersion.json", _as_dict(dispersion)), ("verdict.json", _as_dict(verdict)))
        if data is not None}
    setting = {"elevation_deg": mission.elevation_deg, "azimuth_deg": mission.azimuth_deg,
               "nominal_elevation_deg": float(nominal_elevation_deg),
               "nominal_azimuth_deg": float(nominal_azimuth_deg),
               "target_dynamic_pressure_pa": float(target_q_pa)}
    if target_alt is not None:
        setting["target_altitude_m"] = target_alt
    summary = json.loads(json.dumps(plain(mission.summary)))
    summary["run"] = _run_info(records, env, setting, rocket_name, rocket_source,
                               float(target_q_pa), target_alt, stage_tracks,
                               list(tables) + list(jsons) + ["mission.json"])
    summary["launch_solution"] = (dict(launch_solution) if launch_solution is not None
                                  else _derived_launch_solution(setting, comp))
    if comp is not None:
        summary["compensation"] = comp
    if extra is not None:
        summary["extra"] = dict(extra)
    jsons["mission.json"] = summary
    return RunContents(tables, jsons)


def _run_tables(records: Mapping[str, Any],
                env) -> tuple[dict[str, Mapping[str, Any]], dict[str, str]]:
    """The CSV tables of the three records and the wind (file -> columns; a table the
    records lack is left out), and each stage's fall's file."""
    mission, unc, calm = (records["compensated"], records["uncompensated"],
                          records["nominal_calm"])
    stage_tracks = _stage_track_files(mission)
    tables = {"rail.csv": mission.table("rail"), "ascent.csv": mission.table("ascent"),
              "uncompensated_ascent.csv": unc.table("ascent"),
              "nominal_calm_ascent.csv": calm.table("ascent"),
              "distance.csv": mission.table("distance"),
              "sonde_track.csv": mission.table("sonde_track"),
              "motor_track.csv": mission.table("motor_track"),
              **{name: mission.table(stage_track_table(stage))
                 for stage, name in stage_tracks.items()},
              "wind.csv": _wind_columns(env)}
    return {k: v for k, v in tables.items() if v is not None}, stage_tracks


def _run_info(records: Mapping[str, Any], env, setting: dict, rocket_name: str,
              rocket_source: str, target_q: float, target_alt: float | None,
              stage_tracks: dict[str, str], files: list[str]) -> dict:
    """mission.json's ``run``: what the run is, but its write time."""
    from sounding_ros.version import __version__
    mission, unc, calm = (records["compensated"], records["uncompensated"],
                          records["nominal_calm"])
    site, wind = env.site, env.wind
    rail = mission.rail or {}
    return {
        "created_utc": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        "sounding_ros_version": __version__,
        "rocket": rocket_name, "rocket_source": rocket_source,
        "wind": {"provenance": "calm air" if wind is None else wind.provenance,
                 "source": "synthetic" if wind is None else wind.source,
                 "layers": 0 if wind is None else wind.n_layers},
        "site": {"name": site.name, "lat_deg": site.latitude_deg,
                 "lon_deg": site.longitude_deg, "altitude_m": site.altitude_m},
        "setting": setting,
        "target_q_pa": target_q, "target_altitude_m": target_alt,
        "rail": {"front_exit_time_s": rail.get("front_exit_time_s"),
                 "exit_time_s": rail.get("exit_time_s"),
                 "exit_velocity_mps": rail.get("exit_velocity_mps")},
        "flights": {
            "compensated": {"elevation_deg": mission.elevation_deg,
                            "azimuth_deg": mission.azimuth_deg,
                            "target_q_point": _mission_q_point(mission, target_q)},
            "uncompensated": _flight_info(unc, target_q),
            "nominal_calm": _flight_info(calm, target_q)},
        "stage_tracks": stage_tracks,
        "files": files,
    }


def _stage_track_files(rec) -> dict[str, str]:
    """Each jettisoned stage whose fall the record holds -> its CSV's name
    (stage_track_<stage>.csv, the name cut to letters, digits, '-', '_' and '.', and
    numbered when two stages' names cut to the same)."""
    out: dict[str, str] = {}
    for stage in rec.stages:
        base = "stage_track_" + (re.sub(r"[^A-Za-z0-9_.-]+", "_", stage).strip("._")
                                 or "stage")
        name, i = f"{base}.csv", 2
        while name in out.values():
            name, i = f"{base}_{i}.csv", i + 1
        out[stage] = name
    return out


def _mission_q_point(rec, target_q: float) -> dict | None:
    """Where the mission crosses the target q on the way up (rocket, else motor)."""
    pt = _flight_point(rec, f"q_{target_q:g}")
    if pt is not None:
        return pt
    sep = _separation(_Fields(rec.summary, "the mission's summary").obj("separation"))
    if rec.event("separation") is not None and sep.trigger == "dynamic_pressure" \
            and sep.trigger_value is not None and abs(sep.trigger_value - target_q) < 1e-9:
        return _flight_point(rec, "separation")
    return _flight_point(rec, f"q_{target_q:g}", body="motor")



def outside_summary(count: int, landed: int, unflown: int = 0,
                    by_mode: Mapping[str, tuple[int, int]] | None = None) -> dict:
    """A body's ``outside_safety_area`` (the shape of ``DispersionResult.summary()``'s)
    made of counts: ``count`` of ``landed`` samples outside, ``unflown`` samples that
    could not be flown, ``by_mode`` {mode: (landed, outside)}; each proportion with its
    exact (Clopper-Pearson) 95 % interval, the worst case counting the unflown outside
    (None when every sample was flown). For a dispersion that arrived as counts (the
    LandingDispersion message)."""
    from sounding_ros.planning.dispersion.statistics import clopper_pearson

    def prop(k: int, n: int) -> dict:
        return {"samples": int(n), "count": int(k), "probability": k / n if n else None,
                "ci95": clopper_pearson(int(k), int(n))}
    out = {**prop(count, landed), "interval": "clopper_pearson_exact",
           "by_mode": {m: prop(k, n) for m, (n, k) in (by_mode or {}).items()},
           "unflown_samples": int(unflown), "worst_case": None}
    if unflown:
        out["worst_case"] = prop(count + unflown, landed + unflown)
    return out


# -- read_run: the folder's files as typed records ---------------------------------------

class _Fields:
    """A JSON object of a run file, read field by field: every error names the file and
    the field (``mission.json: separation.time_s``)."""

    def __init__(self, data: Any, file: str, field: str = ""):
        if data is not None and not isinstance(data, Mapping):
            raise ReportError(f"{file}: {field or 'the file'}: expected an object, got "
                              f"{type(data).__name__}")
        self.data: Mapping = data or {}
        self.file = file
        self.field = field

    def at(self, key: str) -> str:
        """The name of the field ``key``: ``separation.time_s``."""
        return f"{self.field}.{key}" if self.field else key

    def _bad(self, key: str, what: str, v: Any) -> ReportError:
        return ReportError(f"{self.file}: {self.at(key)}: expected {what}, got {v!r}")

    def has(self, key: str) -> bool:
        return key in self.data

    def number(self, key: str) -> float | None:
        """A number (None: absent, null or not finite)."""
        v = self.data.get(key)
        if v is None:
            return None
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise self._bad(key, "a number", v)
        return num(v)

    def scalar(self, key: str, default: Scalar = None) -> Scalar:
        """A value shown as given (a count, a name): a JSON scalar."""
        v = self.data.get(key, default)
        if v is not None and not isinstance(v, (str, int, float, bool)):
            raise self._bad(key, "a number, a text or a truth value", v)
        return v

    def text(self, key: str, default: str | None = None) -> str | None:
        v = self.data.get(key, default)
        if v is not None and not isinstance(v, str):
            raise self._bad(key, "a text", v)
        return v

    def obj(self, key: str) -> "_Fields":
        """The object under ``key`` (empty where absent or null)."""
        return _Fields(self.data.get(key), self.file, self.at(key))

    def obj_or_none(self, key: str) -> "_Fields | None":
        """The object under ``key``; None where absent, null or empty."""
        return self.obj(key) if self.data.get(key) else None

    def items(self) -> list[tuple[str, Any]]:
        return [(str(k), v) for k, v in self.data.items()]

    def objects(self, key: str) -> list["_Fields"]:
        """The list of objects under ``key`` (empty where absent or null)."""
        return [_Fields(v, self.file, f"{self.at(key)}[{i}]") for i, v in
                enumerate(self.seq(key))]

    def seq(self, key: str) -> list:
        v = self.data.get(key)
        if not v:
            return []
        if not isinstance(v, list):
            raise self._bad(key, "a list", v)
        return v

    def mapping(self, key: str) -> list[tuple[str, Any]]:
        """The (key, value) pairs of the object under ``key``, in its order."""
        return self.obj(key).items()


def _place(f: _Fields | None) -> Place | None:
    if f is None:
        return None
    return Place(f.number("time_s"), f.number("altitude_m"), f.number("east_m"),
                 f.number("north_m"), f.number("lat_deg"), f.number("lon_deg"))


def _site(f: _Fields | None) -> SiteSummary | None:
    if f is None:
        return None
    return SiteSummary(f.text("name") or "", f.number("lat_deg"), f.number("lon_deg"),
                       f.number("altitude_m"))


def _separation(f: _Fields) -> SeparationSummary:
    return SeparationSummary(
        f.number("time_s"), f.number("altitude_m"), f.number("dynamic_pressure_pa"),
        f.number("q_min_pa"), f.number("velocity_mps"), f.number("flight_path_deg"),
        bool(f.scalar("condition_ok")), str(f.scalar("trigger")), f.number("trigger_value"))


def _source(f: _Fields) -> RunSource | None:
    if not isinstance(f.data.get("source"), Mapping):
        return None
    src = f.obj("source")
    flights = []
    for name, _ in src.mapping("flights"):
        fl = src.obj("flights").obj(name)
        thinned = []
        for table, v in fl.mapping("thinned"):
            if not isinstance(v, (list, tuple)) or len(v) != 2:
                raise ReportError(f"{fl.file}: {fl.at('thinned')}.{table}: expected "
                                  f"[kept, flown], got {v!r}")
            thinned.append((table, int(v[0]), int(v[1])))
        flights.append(FlightSource(name, str(fl.scalar("rocket_id", "n/a")),
                                    str(fl.scalar("wind_id", "n/a")), tuple(thinned)))
    return RunSource(str(src.scalar("what", "the graph")), tuple(flights),
                     tuple(str(n) for n in src.seq("recording_notes")))


def mission_summary(data: Any, where: str = "mission.json") -> MissionSummary:
    """A mission summary (``MissionResult.summary()``, the JSON of mission.json) as a
    typed record; raises ReportError naming ``where`` and the field that is wrong."""
    m = _Fields(data, where)
    n = m.number
    return MissionSummary(
        m.text("rocket"), m.text("status"), m.text("failure_reason") or "",
        m.text("earth_model"), m.text("descent_model"), n("elevation_deg"),
        n("azimuth_deg"), n("rail_exit_time_s"), n("rail_exit_velocity_mps"),
        n("rail_exit_sinking_angle_deg"), n("rail_exit_sinking_rate_deg_s"),
        n("burnout_time_s"), n("burnout_velocity_mps"), n("max_mach"),
        n("max_dynamic_pressure_pa"), n("apogee_time_s"), n("apogee_altitude_m"),
        tuple(QCrossing(c.number("q_pa"), c.number("time_s"), c.number("altitude_m"))
              for c in m.objects("q_crossings")),
        _separation(m.obj("separation")),
        DeploymentSummary(m.obj("deployment").number("duration_s"),
                          m.obj("deployment").number("line_stretch_velocity_mps"),
                          m.obj("deployment").number("min_distance_m")),
        InflationSummary(m.obj("inflation").number("duration_s"),
                         m.obj("inflation").number("opening_load_n")),
        _place(m.obj_or_none("sonde_landing")), _place(m.obj_or_none("motor_landing")),
        tuple((body, _place(m.obj("landings").obj(body)) or Place())
              for body, _ in m.mapping("landings")),
        tuple((key[:-len("_landing")], _place(m.obj(key)) or Place())
              for key, v in m.items() if key.endswith("_landing") and v),
        tuple(StagingSummary(str(s.scalar("stage")), s.number("ignition_time_s"),
                             s.number("burnout_time_s"), s.number("separation_time_s"))
              for s in m.objects("staging")),
        _site(m.obj_or_none("site")), _source(m.obj("extra")))


def _flight_info_of(f: _Fields | None) -> FlightInfo | None:
    if f is None:
        return None
    return FlightInfo(f.number("elevation_deg"), f.number("azimuth_deg"),
                      _place(f.obj_or_none("target_q_point")))


def _run_info_of(f: _Fields, mission: _Fields) -> RunInfo:
    setting = f.obj("setting")
    elevation = setting.number("elevation_deg") if setting.has("elevation_deg") else \
        mission.number("elevation_deg")
    flights = f.obj("flights")
    return RunInfo(
        f.text("created_utc", "n/a") or "", f.text("sounding_ros_version", "") or "",
        f.obj("wind").text("provenance"), _site(f.obj_or_none("site")), elevation,
        f.number("target_q_pa"), f.number("target_altitude_m"),
        f.obj("rail").number("front_exit_time_s"), f.obj("rail").number("exit_time_s"),
        _flight_info_of(flights.obj_or_none("compensated")),
        _flight_info_of(flights.obj_or_none("uncompensated")),
        _flight_info_of(flights.obj_or_none("nominal_calm")),
        tuple((stage, str(name)) for stage, name in f.mapping("stage_tracks")))


#: the launch solution's fields the page shows by name (the others: listed as given)
_SOLUTION_FIELDS = frozenset({
    "elevation_deg", "azimuth_deg", "preliminary_elevation_deg",
    "preliminary_azimuth_deg", "nominal_elevation_deg", "nominal_azimuth_deg",
    "objective", "target_dynamic_pressure_pa", "target_altitude_m",
    "altitude_at_target_q_before_m", "altitude_at_target_q_after_m", "residual_m",
    "ballistic_wind_east_mps", "ballistic_wind_north_mps", "ballistic_wind_range_mps",
    "ballistic_wind_cross_mps", "iterations", "simulations", "weighting_simulations",
    "weighting_from_cache", "converged", "wall_time_s", "message", "report_simulations"})


def _preliminary_miss(comp: Mapping) -> float | None:
    trace = comp.get("trace") or []
    if trace and comp.get("objective", "separation_altitude") == "separation_altitude":
        return num(trace[0][-1] if isinstance(trace[0], list) else None)
    return None


def _launch_solution_of(m: _Fields, info: RunInfo, comp: Mapping) -> LaunchSolutionView:
    """The run's setting, the compensation's numbers and the given launch solution over
    them (mission.json's launch_solution; compensation.json, else its compensation)."""
    run = m.obj("run")
    setting = run.data.get("setting") or {"elevation_deg": m.data.get("elevation_deg"),
                                          "azimuth_deg": m.data.get("azimuth_deg")}
    given = m.obj("launch_solution")
    ls = _Fields({**_derived_launch_solution(dict(setting), dict(comp)), **given.data},
                 m.file, "launch_solution")
    flights = (info.nominal_calm, info.uncompensated, info.compensated)
    unc_pt, comp_pt = ((f.target_q_point if f is not None else None) or Place()
                       for f in flights[1:])
    before = ls.number("altitude_at_target_q_before_m") if ls.has(
        "altitude_at_target_q_before_m") else unc_pt.altitude_m
    after = ls.number("altitude_at_target_q_after_m") if ls.has(
        "altitude_at_target_q_after_m") else comp_pt.altitude_m
    tq = ls.number("target_dynamic_pressure_pa") if ls.has("target_dynamic_pressure_pa") \
        else info.target_q_pa
    prelim = (ls.number("preliminary_elevation_deg"), ls.number("preliminary_azimuth_deg")) \
        if ls.has("preliminary_elevation_deg") else None
    conv = ls.scalar("converged")
    return LaunchSolutionView(
        ls.number("nominal_elevation_deg"), ls.number("nominal_azimuth_deg"),
        ls.number("elevation_deg"), ls.number("azimuth_deg"), prelim,
        _preliminary_miss(comp), ls.scalar("objective", "n/a"), tq,
        ls.number("target_altitude_m"), before, after, ls.number("residual_m"),
        ls.has("residual_m"), ls.number("ballistic_wind_range_mps"),
        ls.number("ballistic_wind_cross_mps"), ls.number("ballistic_wind_east_mps"),
        ls.number("ballistic_wind_north_mps"), ls.scalar("iterations", "n/a"),
        ls.scalar("simulations", "n/a"), ls.scalar("weighting_simulations", "n/a"),
        bool(ls.scalar("weighting_from_cache")),
        (ls.scalar("report_simulations"),) if ls.has("report_simulations") else (),
        ls.number("wall_time_s"), None if conv is None else bool(conv),
        ls.scalar("message"),
        bool(comp) or ls.has("residual_m") or ls.has("preliminary_elevation_deg"),
        tuple((k, v) for k, v in given.items()
              if k not in _SOLUTION_FIELDS and not isinstance(v, (dict, list))))


def _column(cols: Mapping[str, np.ndarray], path: Path, name: str) -> np.ndarray:
    if name not in cols:
        raise ReportError(f"{path}: no column {name}")
    return cols[name]


def _optional_column(cols: Mapping[str, np.ndarray], path: Path, name: str,
                     optional: bool) -> np.ndarray | None:
    return cols.get(name) if optional else _column(cols, path, name)


def _float_column(cols: Mapping[str, np.ndarray], name: str) -> np.ndarray | None:
    v = cols.get(name)
    return v if v is not None and v.dtype.kind == "f" else None


def _track(path: Path, cols: Mapping[str, np.ndarray] | None, *,
           q: bool = False, phase: bool = False) -> Track | None:
    """A path's columns; ``q``/``phase``: the dynamic pressure/phase columns are needed."""
    if cols is None:
        return None
    c = _column
    ph = _optional_column(cols, path, "phase", not phase)
    return Track(c(cols, path, "time_s"), c(cols, path, "east_m"), c(cols, path, "north_m"),
                 c(cols, path, "altitude_m"),
                 ph if ph is not None and ph.dtype.kind == "U" else None,
                 _optional_column(cols, path, "dynamic_pressure_pa", not q),
                 _float_column(cols, "lat_deg"), _float_column(cols, "lon_deg"))


def _tables(run_dir: Path, info: RunInfo,
            table: Callable[[str], Mapping[str, np.ndarray] | None]) -> dict[str, Any]:
    """The run's CSV tables (``table``: file -> its columns, None where there is none)
    as typed tables."""
    c = _column
    rail, dist, wind = table("rail.csv"), table("distance.csv"), table("wind.csv")
    p = run_dir.joinpath
    return {
        "rail": None if rail is None else RailTable(
            c(rail, p("rail.csv"), "time_s"), c(rail, p("rail.csv"), "sinking_angle_deg"),
            c(rail, p("rail.csv"), "sinking_rate_deg_s")),
        "ascent": _track(p("ascent.csv"), table("ascent.csv"), q=True, phase=True),
        "uncompensated": _track(p("uncompensated_ascent.csv"),
                                table("uncompensated_ascent.csv")),
        "nominal_calm": _track(p("nominal_calm_ascent.csv"),
                               table("nominal_calm_ascent.csv")),
        "distance": None if dist is None else DistanceTable(
            c(dist, p("distance.csv"), "time_since_separation_s"),
            c(dist, p("distance.csv"), "rocket_sonde_distance_m")),
        "sonde_track": _track(p("sonde_track.csv"), table("sonde_track.csv")),
        "motor_track": _track(p("motor_track.csv"), table("motor_track.csv"), q=True),
        "stage_falls": tuple((stage, _track(p(name), table(name)))
                             for stage, name in info.stage_tracks),
        "wind": None if wind is None else WindTable(
            *(c(wind, p("wind.csv"), k) for k in ("altitude_m", "east_mps", "north_mps",
                                                   "speed_mps")))}


def _weighting_of(data: Any, file: str) -> WeightingRecord | None:
    if not isinstance(data, Mapping) or not data.get("altitude_m"):
        return None
    w = _Fields(data, file)

    def factors(key: str) -> np.ndarray | None:
        vals = w.seq(key)
        return np.array([nan_of(v) for v in vals]) if vals else None
    altitude = factors("altitude_m")
    assert altitude is not None
    return WeightingRecord(altitude, factors("factor_range"),
                           factors("factor_cross"), w.scalar("simulations"))


def _proportion(f: _Fields | None, fallback: Scalar) -> Proportion | None:
    if f is None:
        return None
    ci = f.data.get("ci95")
    ci95 = None
    if isinstance(ci, (list, tuple)) and len(ci) == 2 and num(ci[0]) is not None \
            and num(ci[1]) is not None:
        ci95 = (float(ci[0]), float(ci[1]))
    return Proportion(f.scalar("samples", fallback), f.scalar("count", "n/a"),
                      f.number("probability"), ci95)


def _is_obj(v: Any) -> bool:
    return isinstance(v, Mapping)


def _outside_of(st: _Fields, modes: tuple[tuple[str, Scalar], ...],
                count: Scalar) -> Proportion | None:
    if not _is_obj(st.data.get("outside_safety_area")):
        return None
    o = st.obj("outside_safety_area")
    by = o.obj("by_mode")
    by_mode = tuple((mode, _proportion(by.obj(mode), n) if _is_obj(by.data.get(mode))
                     else None) for mode, n in modes)
    worst = _proportion(o.obj("worst_case"), "") if _is_obj(o.data.get("worst_case")) \
        else None
    base = _proportion(o, count)
    assert base is not None
    return dataclasses.replace(base, unflown_samples=o.scalar("unflown_samples"),
                               by_mode=by_mode, worst_case=worst)


def _body_stats(st: _Fields) -> BodyStats:
    cov = st.data.get("covariance_m2") or [[None, None], [None, None]]

    def c(i: int, j: int) -> float:
        try:
            return float(cov[i][j])
        except (TypeError, ValueError, IndexError, KeyError):
            return math.nan
    modes = tuple((mode, n) for mode, n in st.mapping("descent_modes"))
    count = st.scalar("count") if st.has("count") else sum(n for _, n in modes)
    return BodyStats(
        st.number("mean_east_m"), st.number("mean_north_m"), st.number("mean_lat_deg"),
        st.number("mean_lon_deg"), (c(0, 0), c(0, 1), c(1, 1)), st.number("cep50_m"),
        st.number("cep90_m"), st.number("probability_outside_safety_area"),
        tuple(Ellipse(e.number("sigma"), e.number("semi_major_m"),
                      e.number("semi_minor_m"), e.number("azimuth_deg"))
              for e in st.objects("ellipses")),
        count, modes, _outside_of(st, modes, count))


def _body_samples(d: _Fields, body: str) -> tuple[np.ndarray | None, np.ndarray | None]:
    """A body's sample landing points (finite ones) and their modes ("": not known):
    ``samples_en``'s (modes: ``samples_mode``), else the body's own ``sample_east_m``/
    ``sample_north_m``/``sample_mode`` (a ``summary(include_samples=True)``)."""
    samples, sample_modes = d.data.get("samples_en") or {}, d.data.get("samples_mode") or {}
    st = d.data.get(body)
    pts = samples.get(body) if isinstance(samples, Mapping) else None
    modes = sample_modes.get(body) if isinstance(sample_modes, Mapping) else None
    if not pts and isinstance(st, Mapping) and st.get("sample_east_m") is not None:
        pts = list(zip(st.get("sample_east_m") or (), st.get("sample_north_m") or ()))
        modes = st.get("sample_mode")
    if not pts:
        return None, None
    arr = np.array([[nan_of(p[0]), nan_of(p[1])] if len(p) >= 2 else [math.nan] * 2
                    for p in pts], dtype=float)
    marr = np.array([str(m) for m in modes], dtype=object) \
        if modes is not None and len(modes) == len(arr) else \
        np.full(len(arr), "", dtype=object)
    if arr.size:
        keep = np.all(np.isfinite(arr), axis=1)
        arr, marr = arr[keep], marr[keep]
    return arr, marr


def _dispersion_of(data: Any, file: str) -> DispersionRecord | None:
    if not isinstance(data, Mapping):
        return None
    d = _Fields(data, file)
    bodies = []
    for body in list(d.data.get("bodies") or ("sonde", "motor")):
        pts, modes = _body_samples(d, body)
        stats = _body_stats(d.obj(body)) if _is_obj(d.data.get(body)) else None
        bodies.append(BodyDispersion(body, stats, pts, modes))
    examples = d.obj("mode_examples")
    polygon = tuple((float(p[0]), float(p[1])) for p in d.seq("safety_polygon_en"))
    return DispersionRecord(
        d.scalar("samples", "n/a"), d.scalar("failed_samples", "n/a"),
        d.scalar("landed_samples") if d.has("landed_samples") else
        d.scalar("successful_samples", "n/a"), d.scalar("seed", "n/a"),
        d.number("wall_time_s"), d.scalar("descent_model", "n/a"),
        sum(len(v) for v in (d.data.get("samples_en") or {}).values()
            if isinstance(v, list)),
        d.text("safety_area_name"), polygon,
        tuple(sorted(d.mapping("failures_by_kind"))),
        tuple(SampleMode(mode, n, examples.scalar(mode))
              for mode, n in d.mapping("sample_modes")),
        tuple(bodies))


def _verdict_of(data: Any) -> VerdictRecord:
    from sounding_ros.decision import LaunchVerdict
    try:
        return VerdictRecord(LaunchVerdict.from_json(data))
    except (ValueError, KeyError, TypeError) as exc:
        return VerdictRecord(None, str(exc))


def _mission_json(run_dir: Path) -> dict:
    data = _read_json(run_dir / "mission.json")
    if not isinstance(data, dict):
        raise ReportError(f"{run_dir / 'mission.json'}: not a JSON object")
    missing = [k for k in ("run", "separation", "sonde_landing", "motor_landing")
               if not isinstance(data.get(k), dict)]
    if missing:
        raise ReportError(f"{run_dir / 'mission.json'}: not a mission summary of "
                          f"write_run (no {', '.join(missing)})")
    return data


def _folder(run_dir: str | Path) -> Path:
    path = Path(run_dir)
    if not path.is_dir():
        raise ReportError(f"{path}: no such run folder")
    if not (path / "mission.json").is_file():
        raise ReportError(f"{path}: not a run folder (no mission.json); write one "
                          "with sounding_ros.report.run_folder.write_run")
    return path


def read_mission(run_dir: str | Path) -> MissionSummary:
    """The mission summary of a run folder's mission.json alone."""
    path = _folder(run_dir)
    return mission_summary(_mission_json(path), f"{path / 'mission.json'}")


def read_run(run_dir: str | Path) -> RunRecord:
    """A run folder as a typed record: everything the figures and the page show.

    Raises ReportError when the folder is missing, is not a run folder (no mission.json
    of ``write_run``), or a file holds a field of the wrong kind or lacks a column the
    report draws (naming the file and the field; a rehearsal file's line too: see
    :func:`read_rehearsal`)."""
    path = _folder(run_dir)
    data = _mission_json(path)

    def table(name: str) -> dict[str, np.ndarray] | None:
        return read_csv(path / name) if (path / name).is_file() else None

    def json_file(name: str) -> Any:
        return _read_json(path / name) if (path / name).is_file() else None
    rec = run_record(data, table=table, json_file=json_file, run_dir=path,
                     files=sorted(p.name for p in path.iterdir()
                                  if p.is_file() and p.name != "report.html"))
    rehearsal = read_rehearsal(path, rec.info.site or rec.mission.site)
    return rec if rehearsal is None else dataclasses.replace(rec, rehearsal=rehearsal)


def run_record_of(**run: Any) -> RunRecord:
    """The record of the run folder :func:`write_run_records` would write (the same
    keyword arguments, ``run_dir`` optional), made in memory: nothing is written, and
    the tables keep every digit (the folder's CSV files hold 9 significant ones)."""
    run_dir = Path(run.pop("run_dir", "."))
    contents = run_contents(**run, where=str(run_dir))

    def table(name: str) -> dict[str, np.ndarray] | None:
        cols = contents.tables.get(name)
        if cols is None:
            return None
        arrays = {k: np.asarray(v) for k, v in cols.items()}
        return {k: v.astype(str) if v.dtype.kind == "O" else v for k, v in arrays.items()}
    mission = json.loads(json.dumps(plain(contents.jsons["mission.json"])))
    return run_record(mission, table=table,
                      json_file=lambda name: plain(contents.jsons.get(name)),
                      run_dir=run_dir, files=sorted(contents.files))


def run_record(mission: Mapping, *, table: Callable[[str], Mapping[str, np.ndarray] | None],
               json_file: Callable[[str], Any], run_dir: Path,
               files: list[str]) -> RunRecord:
    """A run's record of its mission.json (``mission``), its CSV tables (``table``: file
    -> columns, None: none) and its other JSON files (``json_file``: file -> data,
    None: none)."""
    where = f"{run_dir / 'mission.json'}"
    m = _Fields(mission, where)
    info = _run_info_of(m.obj("run"), m)
    comp = json_file("compensation.json") or mission.get("compensation") or {}
    if not isinstance(comp, Mapping):
        raise ReportError(f"{run_dir / 'compensation.json'}: not a JSON object")
    verdict = json_file("verdict.json")
    return RunRecord(
        dir=run_dir, mission=mission_summary(mission, where), info=info,
        launch_solution=_launch_solution_of(m, info, comp),
        **_tables(run_dir, info, table),
        weighting=_weighting_of(json_file("weighting.json"), f"{run_dir / 'weighting.json'}"),
        dispersion=_dispersion_of(json_file("dispersion.json"),
                                  f"{run_dir / 'dispersion.json'}"),
        verdict=None if verdict is None else _verdict_of(verdict), files=tuple(files))


# -- the rehearsal (sounding mission --rehearse) -------------------------------------------

#: The rehearsal's files in a run folder (``sounding mission --rehearse``, docs/
#: rehearsal.md): the IIP trace, the landing forecasts, the true landings.
REHEARSAL_FILES = ("rehearsal.csv", "landing_forecast.csv", "truth.csv")

#: each file's columns the report reads: name -> kind ("time": a finite number; "number":
#: a number, NaN where empty or "nan"; "flag": 1, 0 or empty (NaN); "text")
REHEARSAL_READ_COLUMNS: dict[str, dict[str, str]] = {
    "rehearsal.csv": {"time_since_liftoff_s": "time", "iip_latitude_deg": "number",
                      "iip_longitude_deg": "number", "miss_m": "number",
                      "iip_range_m": "number", "sigma_major_m": "number",
                      "inside_safety_area": "flag", "alarm": "flag", "method": "text",
                      "status": "text"},
    "landing_forecast.csv": {"time_since_liftoff_s": "time", "body": "text",
                             "status": "text", "from_time_s": "number",
                             "latitude_deg": "number", "longitude_deg": "number",
                             "landing_time_s": "number", "miss_m": "number",
                             "reason": "text"},
    "truth.csv": {"body": "text", "latitude_deg": "time", "longitude_deg": "time",
                  "time_s": "time"},
}

#: the optional columns (read when the file has them)
_REHEARSAL_OPTIONAL = {"rehearsal.csv": {"reason": "text", "drag_fall_age_s": "number"}}


def _cell(path: Path, line: int, name: str, kind: str, v: str) -> Any:
    """One cell of a rehearsal file as its kind; ReportError names the file, the line
    and the column."""
    if kind == "text":
        return v
    s = v.strip()
    if kind == "flag":
        if s in ("", "0", "1"):
            return float(s) if s else math.nan
        raise ReportError(f"{path}: line {line}, column {name}: expected 1, 0 or empty, "
                          f"got {v!r}")
    try:
        x = float(s) if s else math.nan
    except ValueError:
        raise ReportError(f"{path}: line {line}, column {name}: expected a number, got "
                          f"{v!r}") from None
    if kind == "time" and not math.isfinite(x):
        raise ReportError(f"{path}: line {line}, column {name}: expected a finite number, "
                          f"got {v!r}")
    return x


def read_rehearsal_csv(path: str | Path, kinds: Mapping[str, str],
                       optional: Mapping[str, str] | None = None) -> dict[str, np.ndarray]:
    """The columns of a rehearsal file, checked cell by cell.

    Parameters
    ----------
    path : str or Path
        The CSV file (one header row).
    kinds : mapping of str to str
        Column name -> kind: ``"time"`` (a finite number), ``"number"`` (NaN where empty
        or "nan"), ``"flag"`` (1, 0, or empty: NaN) or ``"text"``.
    optional : mapping of str to str, optional
        More columns of the same kinds, read where the header has them.

    Returns
    -------
    dict
        Column name -> float array (numbers, flags) or str array (text).

    Raises
    ------
    ReportError
        The file cannot be read, lacks a column, or a row is damaged: naming the file,
        the line (the header is line 1) and the column.
    """
    path = Path(path)
    want = {**kinds, **{k: v for k, v in (optional or {}).items()}}
    try:
        with open(path, newline="", encoding="utf-8") as fh:
            reader = csv.reader(fh)
            header = next(reader, None)
            if header is None:
                raise ReportError(f"{path}: line 1: empty file (no header row)")
            missing = [k for k in kinds if k not in header]
            if missing:
                raise ReportError(f"{path}: line 1: no column {', '.join(missing)} (the "
                                  f"header has {', '.join(header)})")
            idx = {k: header.index(k) for k in want if k in header}
            cols: dict[str, list] = {k: [] for k in idx}
            for row in reader:
                if not row:
                    continue
                if len(row) != len(header):
                    raise ReportError(f"{path}: line {reader.line_num}: {len(row)} cells, "
                                      f"the header has {len(header)}")
                for k, j in idx.items():
                    cols[k].append(_cell(path, reader.line_num, k, want[k], row[j]))
    except OSError as exc:
        raise ReportError(f"{path}: cannot read ({exc.strerror or exc})") from None
    except (UnicodeDecodeError, csv.Error) as exc:
        raise ReportError(f"{path}: not a CSV file ({exc})") from None
    return {k: np.array(v, dtype=str if want[k] == "text" else float)
            for k, v in cols.items()}


def _iip_trace(path: Path) -> IipTrace:
    cols = read_rehearsal_csv(path, REHEARSAL_READ_COLUMNS["rehearsal.csv"],
                              _REHEARSAL_OPTIONAL["rehearsal.csv"])
    return IipTrace(cols["time_since_liftoff_s"], cols["iip_latitude_deg"],
                    cols["iip_longitude_deg"], cols["miss_m"], cols["iip_range_m"],
                    cols["sigma_major_m"], cols["inside_safety_area"], cols["alarm"],
                    cols["method"], cols["status"], cols.get("reason"))


def _forecast_table(path: Path) -> ForecastTable:
    c = read_rehearsal_csv(path, REHEARSAL_READ_COLUMNS["landing_forecast.csv"])
    return ForecastTable(c["time_since_liftoff_s"], c["body"], c["status"], c["from_time_s"],
                         c["latitude_deg"], c["longitude_deg"], c["landing_time_s"],
                         c["miss_m"], c["reason"])


def _truth(path: Path) -> tuple[TrueLanding, ...]:
    c = read_rehearsal_csv(path, REHEARSAL_READ_COLUMNS["truth.csv"])
    return tuple(TrueLanding(str(b), float(la), float(lo), float(t)) for b, la, lo, t in
                 zip(c["body"], c["latitude_deg"], c["longitude_deg"], c["time_s"]))


def _tracker_range_param(run_dir: Path) -> str:
    """The flight_tracker's ``range`` parameter as the main job gave it
    (logs/flight_tracker.params.yaml; "" where it gave none: the node's default)."""
    import yaml
    path = run_dir / "logs" / "flight_tracker.params.yaml"
    if not path.is_file():
        return ""
    try:
        doc = yaml.safe_load(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, yaml.YAMLError) as exc:
        raise ReportError(f"{path}: cannot read the tracker's parameters: {exc}") from None
    if not isinstance(doc, Mapping):
        raise ReportError(f"{path}: not a ROS params file (a mapping of node names)")
    value: Any = ""
    for key in ("/**", "flight_tracker", "/flight_tracker"):
        sec = doc.get(key)
        if isinstance(sec, Mapping) and isinstance(sec.get("ros__parameters"), Mapping):
            value = sec["ros__parameters"].get("range", value)
    if not isinstance(value, str):
        raise ReportError(f"{path}: range = {value!r}: expected a file name")
    return value


def _limit_polygons(rng, site: SiteSummary | None) -> tuple[tuple[LimitPolygon, ...],
                                                            list[str]]:
    """The range file's polygons in (lon, lat); an ENU polygon is taken to the ground at
    the launcher (the run's site; without one it is left out, said)."""
    from sounding_ros.env.earth import site_frame
    from sounding_ros.planning.geometry import ground_geodetic
    out, notes = [], []
    for area in rng.areas:
        if area.frame == "geodetic":
            out.append(LimitPolygon(area.name, area.kind, tuple(area.xy())))
            continue
        if site is None or site.lat_deg is None or site.lon_deg is None:
            notes.append(f"the {area.kind.replace('_', ' ')} {area.name} is given in the "
                         "launcher's plane and the run has no site: not drawn")
            continue
        h0 = site.altitude_m or 0.0
        e = np.array([p[0] for p in area.vertices])
        n = np.array([p[1] for p in area.vertices])
        lat, lon = ground_geodetic(site_frame(site.lat_deg, site.lon_deg, h0), e, n, h0)
        out.append(LimitPolygon(area.name, area.kind,
                                tuple(zip(lon.tolist(), lat.tolist()))))
    return tuple(out), notes


def _rehearsal_range(run_dir: Path, site: SiteSummary | None) -> dict[str, Any]:
    """The range file the flight_tracker judged the IIP against (its ``range``
    parameter, else config/range.yaml, as the node takes it), as RehearsalRecord's
    fields; a file that is not here is said in ``notes``, a damaged one refused."""
    from sounding_ros.errors import ConfigError
    from sounding_ros.paths import config_dir
    from sounding_ros.tracking.range_safety import load_range
    given = _tracker_range_param(run_dir)
    path = Path(given) if given else config_dir() / "range.yaml"
    how = "the flight_tracker's range parameter" if given else \
        "the flight_tracker's default: no range parameter given"
    if not path.is_file():
        return {"range_source": str(path), "notes": (
            f"the range file {path} ({how}) is not here: no limit lines drawn",)}
    try:
        rng = load_range(path)
    except ConfigError as exc:
        raise ReportError(f"the rehearsal's range file: {exc}") from None
    limits, notes = _limit_polygons(rng, site)
    return {"limits": limits, "range_name": rng.name, "range_source": f"{path} ({how})",
            "alarm_lead_time_s": rng.alarm_lead_time_s, "notes": tuple(notes)}


def read_rehearsal(run_dir: str | Path, site: SiteSummary | None = None) \
        -> RehearsalRecord | None:
    """The rehearsal of a run folder (``sounding mission --rehearse``): rehearsal.csv,
    landing_forecast.csv and truth.csv where present, and the range's limit lines.

    Parameters
    ----------
    run_dir : str or Path
        The run folder.
    site : SiteSummary or None, optional
        The launch site (for a range polygon given in the launcher's plane).

    Returns
    -------
    RehearsalRecord or None
        None when the folder holds neither rehearsal.csv nor landing_forecast.csv.

    Raises
    ------
    ReportError
        A rehearsal file is damaged (naming the file, the line and the column), or the
        range file or the tracker's parameters are.
    """
    path = Path(run_dir)
    files = {name: path / name for name in REHEARSAL_FILES if (path / name).is_file()}
    if "rehearsal.csv" not in files and "landing_forecast.csv" not in files:
        return None
    notes = [] if "truth.csv" in files else [
        "no truth.csv: the true landings are not known here (the misses are the "
        "rehearsal's own)"]
    rng = _rehearsal_range(path, site)
    return RehearsalRecord(
        _iip_trace(files["rehearsal.csv"]) if "rehearsal.csv" in files else None,
        _forecast_table(files["landing_forecast.csv"])
        if "landing_forecast.csv" in files else None,
        _truth(files["truth.csv"]) if "truth.csv" in files else (),
        rng.get("limits", ()), rng.get("range_name", ""), rng.get("range_source", ""),
        rng.get("alarm_lead_time_s"), tuple(notes) + tuple(rng.get("notes", ())))
