"""``sounding track``: filter a flight's GNSS fixes and radar tracks
(``sounding_ros.tracking.filter``) and write the instantaneous impact point at every
used measurement (docs/tracking.md, section 7).

Radar sources are given as pairs, ``--radar STATION.yaml --radar-track TRACK.csv``,
repeated for each station: the n-th ``--radar-track`` is the n-th ``--radar``'s
(argparse keeps each option's order, so the pairs stay together however they are
interleaved; a different count of each is refused). A pair rather than one
``STATION.yaml:TRACK.csv`` argument, so that a path may hold any character."""

from __future__ import annotations

import csv
import json
from pathlib import Path

from sounding_ros.app.argtypes import AZIMUTH_DEG, ELEVATION_DEG, real
from sounding_ros.app.options import add_environment_options, environment, vehicle
from sounding_ros.files import atomic_output, write_text_atomic
from sounding_ros.numbers import finite_or_none

__all__ = ["add_track_parser", "cmd_track", "IIP_CSV", "TRACK_JSON", "track_summary",
           "read_radar_pairs", "range_and_landing_columns"]

IIP_CSV = "iip.csv"
TRACK_JSON = "track.json"


def add_track_parser(subparsers):
    """Add ``track`` to the ``sounding`` sub-commands (``cli.build_parser``)."""
    t = subparsers.add_parser(
        "track", help="filter GNSS fixes and radar tracks and write the instantaneous "
        "impact point",
        description="Read a CSV of GNSS fixes (time_s since lift-off, latitude_deg, "
        "longitude_deg, altitude_m above MSL; optionally east_mps, north_mps, up_mps, "
        "sigma_position_m, sigma_velocity_mps) and/or radar tracks (--radar "
        "STATION.yaml --radar-track TRACK.csv, per station), filter them together in "
        "time order (an extended Kalman filter: "
        "a point mass with the rocket's drag and, while it burns, its a-priori thrust; "
        "outliers gated out by their Mahalanobis distance) and write DIR/iip.csv (at "
        "each used measurement: the impact point if the thrust stopped then, with drag in "
        "the wind and in vacuum, and its 1-sigma ellipse) and DIR/track.json (the "
        "summary, each source's counts, every rejected measurement and why). Exit "
        "status: 0 done, 2 a bad option or input file, 1 what the physics cannot do.")
    t.add_argument("--rocket", default="paper",
                   help="rocket YAML file or built-in name (default: paper)")
    add_environment_options(t)
    t.add_argument("--fixes", metavar="FILE.csv",
                   help="the GNSS fixes CSV (optional when a radar track is given)")
    t.add_argument("--radar", action="append", default=[], metavar="STATION.yaml",
                   help="a radar station file (config/radar/*.yaml); repeat with a "
                   "--radar-track for each station")
    t.add_argument("--radar-track", action="append", default=[], metavar="TRACK.csv",
                   help="that station's radar CSV (time_s, azimuth_deg, elevation_deg, "
                   "range_m; optionally range_rate_mps and sigmas): the n-th is the n-th "
                   "--radar's")
    t.add_argument("--range", default=None, metavar="RANGE.yaml",
                   help="the range file of the limit lines for inside_safety_area "
                   "(default: config/range.yaml)")
    t.add_argument("--elevation-deg", type=ELEVATION_DEG, default=None,
                   help="the launcher setting the flight was launched at: with it, each "
                   "body's landing is forecast from the track under the planned "
                   "sequence (landing_<body>_... columns; without it they are empty)")
    t.add_argument("--azimuth-deg", type=AZIMUTH_DEG, default=0.0,
                   help="the launcher azimuth, deg clockwise from north (default 0)")
    t.add_argument("--tracked-body", default="sonde",
                   help="the body carrying the receiver after the separation (default: "
                   "sonde)")
    t.add_argument("--landing-period-s", type=real(gt=0.0, unit="s"), default=1.0,
                   help="forecast the landings at most every this much flight time "
                   "(default 1 s; the rows between take the last forecast)")
    t.add_argument("--out", required=True, metavar="DIR",
                   help="output folder (made if missing)")
    t.set_defaults(func=cmd_track)
    return t


def range_and_landing_columns(rocket, env, result, rows, args) -> tuple[list[str], list]:
    """iip.csv's further columns: ``inside_safety_area`` (the IIP with drag, else the
    vacuum IIP, against the range file's safety area; empty: no IIP) and, with a
    launcher setting, each body's forecast landing (``landing_<body>_latitude_deg``,
    ``_longitude_deg``, ``_status``; ``held`` and ``failed`` said as the forecast says)."""
    import math

    from sounding_ros.paths import config_dir
    from sounding_ros.tracking.range_safety import RangeGeometry, load_range
    geo = RangeGeometry(load_range(args.range or config_dir() / "range.yaml"), env)
    inside = []
    for r in rows:
        p = r.drag if r.drag.ok else r.vacuum
        inside.append("" if not p.ok else int(bool(geo.status(
            p.latitude_deg, p.longitude_deg, p.east_m, p.north_m,
            (math.nan, math.nan)).inside)))
    if args.elevation_deg is None:
        return ["inside_safety_area"], [[x] for x in inside]
    from sounding_ros.sim.mission import simulate_mission
    from sounding_ros.tracking.landing import PlannedSequence, forecast_landings
    plan = PlannedSequence.of(simulate_mission(rocket, env, elevation_deg=args.elevation_deg,
                                               azimuth_deg=args.azimuth_deg))
    names = ["inside_safety_area"] + [f"landing_{b}_{c}" for b in plan.bodies
                                      for c in ("latitude_deg", "longitude_deg", "status")]
    out, last, at = [], None, -math.inf
    for est, flag in zip(result.estimates, inside):
        if est.state.time_s - at >= args.landing_period_s:
            last = forecast_landings(rocket, env, est.state, plan, previous=last,
                                     tracked_body=args.tracked_body)
            at = est.state.time_s
        cells: list = [flag]
        for b in plan.bodies:
            bl = None if last is None else last.body(b)
            ok = bl is not None and math.isfinite(bl.latitude_deg)
            cells += [f"{bl.latitude_deg:.7f}" if ok else "",
                      f"{bl.longitude_deg:.7f}" if ok else "",
                      "" if bl is None else bl.status.value]
        out.append(cells)
    return names, out



def track_summary(result, rows, rocket_name: str, env) -> dict:
    """The JSON of a track: what was read, accepted, rejected (per source too), and the
    last IIP."""
    last = rows[-1] if rows else None
    counts = result.counts()
    return {
        "fixes_file": result.source or None,
        "sources": [{"source": i.source, "file": i.file, "station": i.station or None,
                     **counts.get(i.source, {}),
                     "rejected_list": [r.summary() for r in result.rejected
                                       if r.source == i.source]}
                    for i in result.inputs],
        "reinitialisations": list(result.reinitialisations),
        "rocket": rocket_name,
        "earth_model": env.earth.name,
        "site": {"latitude_deg": env.site.latitude_deg,
                 "longitude_deg": env.site.longitude_deg,
                 "altitude_m": env.site.altitude_m},
        "accepted": len(result.estimates),
        "rejected_count": len(result.rejected),
        "rejected": [r.summary() for r in result.rejected],
        "notes": list(result.notes) + [n.message for n in env.notes_all()],
        "iip_failures": [{"time_s": r.time_s, "drag": r.drag.summary(),
                          "vacuum": r.vacuum.summary()} for r in rows
                         if not (r.drag.ok and r.vacuum.ok)],
        "last_iip": None if last is None else {
            "time_s": last.time_s, "drag": last.drag.summary(),
            "vacuum": last.vacuum.summary(),
            "sigma_major_m": finite_or_none(last.sigma_major_m),
            "sigma_minor_m": finite_or_none(last.sigma_minor_m),
            "major_azimuth_deg": finite_or_none(last.major_azimuth_deg)},
        "filter": {k: getattr(result.settings, k) for k in (
            "sigma_position_m", "sigma_velocity_mps", "initial_sigma_velocity_mps",
            "thrust_fraction", "drag_fraction", "floor_mps2", "correlation_s",
            "gate_probability")},
        "covariance_note": "the ellipse is the vacuum IIP's Jacobian applied to the "
                           "filter's covariance: for the IIP with drag an approximation",
    }


def read_radar_pairs(stations: list[str], tracks: list[str]) -> list:
    """The radar files of ``--radar``/``--radar-track`` pairs, each with its station.

    Parameters
    ----------
    stations : list of str
        The station YAML paths, in order.
    tracks : list of str
        The radar CSV paths, the n-th of the n-th station.

    Returns
    -------
    list of RadarFile

    Raises
    ------
    ConfigError
        A different number of stations and tracks; a damaged station file.
    InputDataError
        A damaged radar CSV (its file, line and field named).
    """
    from sounding_ros.errors import ConfigError
    from sounding_ros.tracking.radar import RadarStation
    from sounding_ros.tracking.radar_fixes import read_radar
    if len(stations) != len(tracks):
        raise ConfigError(f"{len(stations)} --radar station file(s) and {len(tracks)} "
                          "--radar-track file(s): give them in pairs, one track per "
                          "station", source="sounding track", field="--radar-track",
                          value=tracks)
    return [read_radar(t, RadarStation.load(s)) for s, t in zip(stations, tracks)]


def cmd_track(args) -> int:
    """``sounding track``: 0 when written."""
    from sounding_ros.errors import ConfigError
    from sounding_ros.tracking.filter import IIP_COLUMNS, iip_series, track
    from sounding_ros.tracking.fixes import read_fixes
    if args.fixes is None and not (args.radar or args.radar_track):
        raise ConfigError("nothing to track: give --fixes FILE.csv and/or --radar "
                          "STATION.yaml --radar-track TRACK.csv", source="sounding track",
                          field="--fixes", value=None)
    rocket = vehicle(args.rocket)
    env = environment(args)
    radar = read_radar_pairs(args.radar, args.radar_track)
    fixes = read_fixes(args.fixes) if args.fixes is not None else None
    result = track(rocket, env, fixes, radar=radar)
    for n in result.notes:
        print(f"NOTE {n}")
    for r in result.rejected:
        print(f"REJECTED {r.source} line {r.line} (t {r.time_s:.2f} s): {r.reason}")
    rows = iip_series(rocket, env, result)
    more_names, more = range_and_landing_columns(rocket, env, result, rows, args)
    if args.elevation_deg is None:
        print("NOTE no --elevation-deg: the landings are not forecast (the planned "
              "sequence needs the launcher setting)")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    with atomic_output(out / IIP_CSV, newline="") as fh:
        w = csv.writer(fh)
        w.writerow(list(IIP_COLUMNS) + more_names)
        for row, extra in zip(rows, more):
            w.writerow(row.csv_row() + extra)
    write_text_atomic(out / TRACK_JSON, json.dumps(
        track_summary(result, rows, rocket.name, env), indent=2) + "\n")
    per = "; ".join(f"{k}: {c['used']} used, {c['rejected']} rejected"
                    for k, c in result.counts().items())
    print(f"{len(result.estimates)} measurements used, {len(result.rejected)} rejected "
          f"({per}); written {out / IIP_CSV} and {out / TRACK_JSON}")
    return 0
