"""``sounding``: the command line of sounding_ros.

Subcommands:

* ``sounding simulate``   — fly one mission, print the summary, write JSON and CSV;
* ``sounding compensate`` — the launcher setting that compensates a wind profile;
* ``sounding dispersion`` — Monte Carlo landing dispersion (local cores or Dask);
* ``sounding window``     — the launch window: the verdict of each profile of a folder or bag;
* ``sounding track``      — filter GNSS fixes and radar tracks, write the IIP at each;
* ``sounding track-replay`` — the tracker's recorded measurements again, its IIP trace
  compared with the recorded one;
* ``sounding report``     — figures and the HTML report of a run folder;
* ``sounding mission``    — the main job: start the node graph, run the mission, record it;
* ``sounding echo``       — print a topic's messages as JSON lines;
* ``sounding reference``  — write (``--check``: check) docs/reference.md.

Run with no options, ``simulate`` flies the paper's rocket in calm air at 85 degrees.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import sys
from pathlib import Path

from sounding_ros.app.argtypes import (
    ALTITUDE_M,
    AZIMUTH_DEG,
    ELEVATION_DEG,
    MAX_TILT_DEG,
    PRESSURE_PA,
    RTOL,
    SEED,
    real,
)
from sounding_ros.app.options import (
    add_environment_options,
    environment,
    output_file,
    samples_arg,
    vehicle,
)
from sounding_ros.files import atomic_output, write_text_atomic
from sounding_ros.numbers import text_or_na

__all__ = ["main", "format_summary"]

#: ``sounding simulate --failure-mode``: sim.mission.FAILURE_MODES, then
#: STAGE_FAILURE_MODES (a multi-stage vehicle's)
FAILURE_MODE_CHOICES = ("canopy_not_filled", "parachute_not_deployed",
                        "separation_not_reached", "stage_not_ignited")



def format_summary(s: dict) -> str:
    """A readable block of a flight summary (``FlightResult.summary()``)."""
    lines = [
        f"rocket {s['rocket']}  launcher {text_or_na(s['elevation_deg'], '.3f', ' deg')} "
        f"elevation, {text_or_na(s['azimuth_deg'], '.3f', ' deg')} azimuth  "
        f"({s['earth_model']} Earth)",
        f"  rail exit   t {text_or_na(s['rail_exit_time_s'], '.3f', ' s')}  v "
        f"{text_or_na(s['rail_exit_velocity_mps'], '.2f', ' m/s')}  sinking angle "
        f"{text_or_na(s['rail_exit_sinking_angle_deg'], '.4f', ' deg')}  rate "
        f"{text_or_na(s['rail_exit_sinking_rate_deg_s'], '.3f', ' deg/s')}",
        f"  burnout     t {text_or_na(s['burnout_time_s'], '.2f', ' s')}  altitude "
        f"{text_or_na(s['burnout_altitude_m'], ',.0f', ' m')}  v "
        f"{text_or_na(s['burnout_velocity_mps'], '.0f', ' m/s')}  max Mach "
        f"{text_or_na(s['max_mach'], '.2f')}  max q "
        f"{text_or_na(s['max_dynamic_pressure_pa'], ',.0f', ' Pa')}",
    ]
    lines += _staging_lines(s.get("staging") or ())
    for c in s["q_crossings"]:
        lines.append(f"  q = {c['q_pa']:g} Pa   t {c['time_s']:.2f} s  altitude "
                     f"{c['altitude_m']:,.0f} m")
    lines.append(f"  apogee      t {text_or_na(s['apogee_time_s'], '.2f', ' s')}  altitude "
                 f"{text_or_na(s['apogee_altitude_m'], ',.0f', ' m')}")
    sep = s.get("separation")
    if sep and sep.get("time_s") is not None:
        ok = "satisfied" if sep["condition_ok"] else "NOT satisfied"
        lines.append(f"  separation  t {sep['time_s']:.2f} s  altitude "
                     f"{sep['altitude_m']:,.0f} m  q {sep['dynamic_pressure_pa']:.2f} Pa  "
                     f"(q_min {sep['q_min_pa']:.2f} Pa: inflation condition {ok})")
        dep, inf = s["deployment"], s["inflation"]
        md = dep.get("min_distance_m")
        lines.append(f"  deployment  {text_or_na(dep.get('duration_s'), '.2f', ' s')}  "
                     f"closest rocket-sonde approach "
                     f"{'increases only' if md is None else f'{md:.2f} m'}  "
                     f"inflation {text_or_na(inf.get('duration_s'), '.3f', ' s')}  opening load "
                     f"{text_or_na(inf.get('opening_load_n'), '.0f', ' N')}")
    for body, recs in (s.get("devices") or {}).items():
        for d in recs:
            when = ("not deployed" if d["triggered_s"] is None else
                    f"triggered t {d['triggered_s']:.2f} s at {d['triggered_altitude_m']:,.0f} m"
                    + ("" if d["opened_s"] is None else
                       f", would open t {d['opened_s']:.2f} s: NEVER OPENED (the body "
                       "landed first)" if d.get("opened_altitude_m", 0.0) is None else
                       f", opens t {d['opened_s']:.2f} s") +
                    ("" if d["released_s"] is None else
                     f", cut away t {d['released_s']:.2f} s"))
            lines.append(f"  {body} {d['name']:<8} ({d['trigger']})  {when}")
    whole = s.get("recovered_whole")
    for key, label in (("sonde_landing", "sonde lands"),
                       ("rocket_landing" if whole else "motor_landing",
                        "rocket lands" if whole else "motor lands"),
                       ("impact", "impact")):
        imp = s.get(key) or {}
        if imp.get("time_s") is not None and (key != "impact" or "motor_landing" not in s):
            lines.append(f"  {label:<11} t {imp['time_s']:.1f} s  east {imp['east_m']:,.0f} m"
                         f"  north {imp['north_m']:,.0f} m  ({imp['lat_deg']:.5f}, "
                         f"{imp['lon_deg']:.5f})")
    for name, imp in (s.get("stage_landings") or {}).items():
        if imp.get("time_s") is not None:
            lines.append(f"  {name + ' lands':<11} t {imp['time_s']:.1f} s  east "
                         f"{imp['east_m']:,.0f} m  north {imp['north_m']:,.0f} m  "
                         f"({imp['lat_deg']:.5f}, {imp['lon_deg']:.5f})")
        else:
            lines.append(f"  {name + ' lands':<11} never (see the warnings)")
    for w in s.get("warnings") or ():
        lines.append(f"  WARNING: {w}")
    if s.get("failure_reason"):
        lines.append(f"  FAILURE: {s['failure_reason']}")
    lines.append(f"  computed in {s['wall_time_s'] * 1000:.1f} ms "
                 f"({s['rhs_evaluations']} derivative evaluations)")
    return "\n".join(lines)


def _staging_lines(staging) -> list[str]:
    """One line a stage of a multi-stage vehicle: ignition, burnout, separation."""
    out = []
    for r in staging:
        parts = [f"  stage {r['stage']:<9}"]
        if r["ignition_time_s"] is None:
            out.append(parts[0] + " never lit")
            continue
        parts.append(f"ignition t {r['ignition_time_s']:.2f} s")
        if r["burnout_time_s"] is not None:
            parts.append(f"burnout t {r['burnout_time_s']:.2f} s "
                         f"{r['burnout_altitude_m']:,.0f} m {r['burnout_velocity_mps']:.0f} m/s")
        if r["separation_time_s"] is not None:
            parts.append(f"separation t {r['separation_time_s']:.2f} s "
                         f"{r['separation_altitude_m']:,.0f} m "
                         f"({r['jettisoned_mass_kg']:g} kg off)")
        out.append("  ".join(parts))
    return out


def _separation(args, rocket):
    """The --separation* options as a recovery.Separation (None: the rocket's own)."""
    from dataclasses import replace

    from sounding_ros.vehicle.recovery_system import Separation
    wanted = (args.separation == "apogee" or args.separation_q_pa is not None
              or args.separation_altitude_m is not None or args.separation_time_s is not None)
    if not wanted:
        return None
    base = getattr(rocket.recovery, "separation", None) or Separation()
    if args.separation == "apogee":
        return replace(base, trigger="apogee", value=0.0)
    if args.separation_q_pa is not None:
        return replace(base, trigger="dynamic_pressure", value=args.separation_q_pa)
    if args.separation_altitude_m is not None:
        return replace(base, trigger="altitude", value=args.separation_altitude_m)
    if args.separation_time_s is not None:
        return replace(base, trigger="time", value=args.separation_time_s)
    return None


def cmd_simulate(args) -> int:
    from sounding_ros.sim.ascent import FlightOptions, simulate
    from sounding_ros.sim.mission import MissionOptions, simulate_mission

    rocket = vehicle(args.rocket)
    env = environment(args)
    opts = FlightOptions(stop=args.stop, q_crossings_pa=tuple(args.q_pa), rtol=args.rtol)
    mission = None
    if (rocket.recovery is not None or rocket.staged) and args.stop == "impact":
        mission = simulate_mission(rocket, env, elevation_deg=args.elevation_deg,
                                   azimuth_deg=args.azimuth_deg,
                                   options=MissionOptions(flight=opts,
                                                          separation=_separation(args, rocket),
                                                          descent_model=args.descent_model,
                                                          failure_mode=args.failure_mode))
        res = mission.ascent
        summary = mission.summary()
    else:
        sep = _separation(args, rocket)
        if sep is not None:        # without the descent, the flight stops there
            opts = FlightOptions(stop=args.stop, q_crossings_pa=tuple(args.q_pa),
                                 rtol=args.rtol, separation_trigger=sep.trigger,
                                 separation_value=sep.value)
        res = simulate(rocket, env, elevation_deg=args.elevation_deg,
                       azimuth_deg=args.azimuth_deg, options=opts)
        summary = res.summary()
        if sep is not None and not summary.get("separation"):
            summary["failure_reason"] = (f"the separation trigger ({sep.trigger} "
                                         f"{sep.value:g}) was never reached")
    summary["wind"] = "calm" if env.wind is None else env.wind.provenance
    print(format_summary(summary))
    if args.json:
        write_text_atomic(args.json, json.dumps(summary, indent=2) + "\n")
        print(f"summary written to {args.json}")
    history = args.history
    if history is None and args.json:
        history = str(Path(args.json).with_suffix(".csv"))
    if mission is not None and args.json:
        _write_mission_tracks(mission, Path(args.json))
    if history:
        cols = res.history()
        with atomic_output(history, "w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(cols.keys())
            for row in zip(*cols.values()):
                w.writerow([f"{v:.9g}" if isinstance(v, float) else v for v in row])
        print(f"time history written to {history}")
    return 1 if summary.get("failure_reason") else 0


def _write_mission_tracks(mission, json_path: Path) -> None:
    """Sonde and motor tracks, and the rocket-sonde distance, beside the summary."""
    for name, track in mission.bodies.items():
        path = json_path.with_name(json_path.stem + f"_{name}.csv")
        with atomic_output(path, "w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(["time_s", "phase", "east_m", "north_m", "up_m", "altitude_m",
                        "vel_east_mps", "vel_north_mps", "vel_up_mps"])
            for i in range(len(track.time_s)):
                p, v = track.position_enu_m[i], track.velocity_enu_mps[i]
                w.writerow([f"{track.time_s[i]:.9g}", track.phase[i],
                            *(f"{x:.9g}" for x in p), f"{track.altitude_m[i]:.9g}",
                            *(f"{x:.9g}" for x in v)])
    path = json_path.with_name(json_path.stem + "_distance.csv")
    with atomic_output(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["time_since_separation_s", "rocket_sonde_distance_m"])
        for t, d in zip(mission.distance_time_s, mission.distance_m):
            w.writerow([f"{t:.9g}", f"{d:.9g}"])


def cmd_compensate(args) -> int:
    from sounding_ros.planning.compensation import CompensationSettings, compensate

    rocket = vehicle(args.rocket)
    env = environment(args)
    wind = env.wind
    settings = CompensationSettings(
        target_q_pa=args.target_q_pa, target_altitude_m=args.target_altitude_m,
        objective="separation_altitude" if args.objective == "separation" else "impact",
        impact_body=args.impact_body, nominal_elevation_deg=args.nominal_elevation_deg,
        nominal_azimuth_deg=args.azimuth_deg, max_tilt_deg=args.max_tilt_deg)
    res = compensate(rocket, env, settings, use_cache=not args.no_cache,
                     pattern_search_only=args.pattern_search_only)
    from sounding_ros.env.wind import speed_and_direction_from
    q = f"q = {res.target_q_pa:g} Pa"

    def at_q(alt: float) -> str:
        return f"{q} at {alt:,.1f} m" if math.isfinite(alt) else \
            f"{q} not reached on the way up"
    if math.isfinite(res.ballistic_wind_east_mps):
        speed, dfrom = speed_and_direction_from(res.ballistic_wind_east_mps,
                                                res.ballistic_wind_north_mps)
        print(f"wind {wind.provenance}: ballistic wind {res.ballistic_wind_range_mps:+.2f} "
              f"m/s downrange, {res.ballistic_wind_cross_mps:+.2f} m/s cross (from "
              f"{dfrom:05.1f} deg at {speed:.1f} m/s; azimuths clockwise from north)")
    else:
        print(f"wind {wind.provenance}: no ballistic wind (the weighting factors are "
              f"flight-path angles at {q}, which this flight never reaches on the way up)"
              if not args.pattern_search_only else
              f"wind {wind.provenance}: no wind weighting (--pattern-search-only)")
    print(f"  nominal     elevation {res.nominal_elevation_deg:.4f} deg  azimuth "
          f"{res.nominal_azimuth_deg:.3f} deg  ({at_q(res.altitude_at_target_q_before_m)} "
          "in this wind)")
    weighted = math.isfinite(res.ballistic_wind_east_mps)
    print(f"  preliminary elevation {res.preliminary_elevation_deg:.4f} deg  azimuth "
          f"{res.preliminary_azimuth_deg:.3f} deg  ("
          + ("wind weighting)" if weighted else "the nominal: no wind weighting)"))
    label = "compensated" if res.converged else "best found "
    print(f"  {label} elevation {res.elevation_deg:.4f} deg  azimuth "
          f"{res.azimuth_deg:.3f} deg  ({at_q(res.altitude_at_target_q_after_m)}; "
          f"residual {res.residual_m:.2f} m)")
    label = "pattern-search" if res.method == "pattern search" else res.method
    print(f"  {res.iterations} {label} iterations, {res.simulations} simulations "
          f"({res.weighting_simulations} for the weighting factors"
          f"{', cached' if res.weighting_from_cache else ''}), {res.wall_time_s:.2f} s")
    for note in res.notes:
        print(f"NOTE {note}")
    if not res.converged:
        why = (res.message or "the search did not converge").removeprefix("no solution: ")
        print(f"NO SOLUTION: {why}; do not fly the setting above", file=sys.stderr)
    elif res.message:
        print(f"  note: {res.message}")
    if args.json:
        write_text_atomic(args.json, json.dumps(res.to_json(), indent=2) + "\n")
        print(f"written to {args.json}")
    return 0 if res.converged else 1


def cmd_mission(args) -> int:
    from sounding_ros.app.mission import run_mission
    return run_mission(args)


def cmd_bag_repair(args) -> int:
    from sounding_ros.io.recording import repair_recording
    src = Path(args.recording)
    out = Path(args.output) if args.output else src.with_name(
        (src.stem if src.is_file() else src.name) + "-repaired")
    report = repair_recording(src, out)
    print(report.describe())
    return 0


def cmd_reference(args) -> int:
    from sounding_ros.app.reference import run
    return run(args)


def _namespace(text: str) -> str:
    import re
    ns = text.strip("/")
    if ns and not re.fullmatch(r"[A-Za-z][A-Za-z0-9_]*(/[A-Za-z][A-Za-z0-9_]*)*", ns):
        raise argparse.ArgumentTypeError(f"{text!r} is not a ROS namespace (letters, "
                                         "digits and _ in /-separated tokens)")
    return ns


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="sounding", description=__doc__.split("\n")[0],
                                epilog="sounding echo TOPIC TYPE [--count N]: print a "
                                "topic's messages as JSON lines")
    sub = p.add_subparsers(dest="command", required=True)

    def common(sp, elevation: bool = True, wind: str = "calm"):
        sp.add_argument("--rocket", default="paper",
                        help="rocket YAML file or built-in name (default: paper)")
        add_environment_options(sp, wind_default=wind)
        if elevation:   # compensate and mission find the elevation themselves
            sp.add_argument("--elevation-deg", type=ELEVATION_DEG, default=85.0)
        sp.add_argument("--azimuth-deg", type=AZIMUTH_DEG, default=0.0,
                        help="launch azimuth, deg clockwise from north")

    s = sub.add_parser("simulate", help="fly one trajectory")
    common(s)
    s.add_argument("--stop", choices=("apogee", "impact"), default="impact")
    s.add_argument("--q-pa", type=PRESSURE_PA, nargs="*", default=[20.0, 10.0, 5.0],
                   help="dynamic pressures to report on the way up (Pa)")
    s.add_argument("--rtol", type=RTOL, default=1e-7)
    sep = s.add_mutually_exclusive_group()
    sep.add_argument("--separation-q-pa", type=PRESSURE_PA, default=None,
                     help="separate when q falls through this value on the way up (Pa)")
    sep.add_argument("--separation", choices=("apogee",), default=None,
                     help="separate at apogee")
    sep.add_argument("--separation-altitude-m", type=ALTITUDE_M, default=None)
    sep.add_argument("--separation-time-s", type=real(gt=0.0, unit="s"), default=None)
    s.add_argument("--descent-model", choices=("point_mass", "two_body"),
                   default="point_mass")
    # the failure modes of sim.mission.FAILURE_MODES (spelled here: the parser stays
    # light; test_failure_modes.py keeps the two equal)
    s.add_argument("--failure-mode", choices=FAILURE_MODE_CHOICES, default=None,
                   help="fly this failure mode to the ground whatever the physics gives "
                   "(canopy_not_filled: lines out, the canopy trailing unfilled; "
                   "parachute_not_deployed: the pack stays closed; separation_not_reached:"
                   " the stack comes down whole; stage_not_ignited: a multi-stage "
                   "vehicle's upper stage does not light and the stack coasts); default: "
                   "the mode the separation condition (eq 25) gives")
    s.add_argument("--json", type=output_file,
                   help="write the summary here (and the history beside it)")
    s.add_argument("--history", type=output_file, help="write the time history CSV here")
    s.set_defaults(func=cmd_simulate)

    c = sub.add_parser("compensate", help="launcher setting that compensates the wind")
    common(c, elevation=False)
    c.add_argument("--target-q-pa", type=PRESSURE_PA, default=10.0)
    c.add_argument("--target-altitude-m", type=ALTITUDE_M, default=66000.0)
    c.add_argument("--objective", choices=("separation", "impact"), default="separation",
                   help="separation: altitude at the target q (eq 28); impact: bring the "
                   "landing point to its no-wind position")
    c.add_argument("--impact-body", choices=("motor", "sonde"), default="motor")
    c.add_argument("--nominal-elevation-deg", type=ELEVATION_DEG, default=None,
                   help="no-wind setting to start from (default: the elevation that meets "
                   "the target in calm air)")
    c.add_argument("--max-tilt-deg", type=MAX_TILT_DEG, default=80.0,
                   help="the launcher's largest tilt from the vertical, deg (90 - its "
                   "lowest elevation; default 80): a solution beyond it is refused")
    c.add_argument("--no-cache", action="store_true", help="recompute the weighting factors")
    c.add_argument("--pattern-search-only", action="store_true",
                   help="skip the wind weighting (for comparison)")
    c.add_argument("--json", type=output_file, help="write the result here")
    c.set_defaults(func=cmd_compensate)

    from sounding_ros.app.dispersion_cmd import add_dispersion_parser
    from sounding_ros.app.report_cmd import add_report_parser
    from sounding_ros.app.track_cmd import add_track_parser
    from sounding_ros.app.track_replay import add_track_replay_parser
    from sounding_ros.app.window_cmd import add_window_parser
    add_dispersion_parser(sub)
    add_report_parser(sub)
    add_window_parser(sub)
    add_track_parser(sub)
    add_track_replay_parser(sub)

    r = sub.add_parser("bag-repair", help="write a closed copy of a recording cut by "
                       "kill -9 or a full disk (all but its incomplete last chunk)")
    r.add_argument("recording", help="a bag folder or an .mcap file")
    r.add_argument("--output", help="bag folder to write (default: <recording>-repaired)")
    r.set_defaults(func=cmd_bag_repair)

    ref = sub.add_parser("reference", help="write docs/reference.md (nodes, topics, "
                         "services, actions, parameters, interfaces) from the code")
    ref.add_argument("--check", action="store_true",
                     help="exit 1, with a summary of the differences, if it is stale")
    ref.set_defaults(func=cmd_reference, output=None)

    m = sub.add_parser("mission", help="run the node graph on a mission (the main job)")
    common(m, elevation=False, wind="profile_a")
    m.add_argument("--out", default=None,
                   help="output folder (default: runs/<UTC time>)")
    m.add_argument("--target-q-pa", type=PRESSURE_PA, default=10.0)
    m.add_argument("--target-altitude-m", type=ALTITUDE_M, default=66000.0)
    m.add_argument("--samples", type=samples_arg, default=200,
                   help="dispersion samples (1 to 20,000)")
    m.add_argument("--seed", type=SEED, default=1)
    m.add_argument("--range-peers", default="",
                   help="unicast DDS peers (comma-separated addresses) for a range "
                   "network; default: this machine only")
    m.add_argument("--params-file", default=None,
                   help="ROS params file for the nodes (default: config/params/mission.yaml;"
                   " the options above override it)")
    m.add_argument("--timeout-s", type=real(gt=0.0, le=86_400.0, unit="s"), default=600.0,
                   help="how long to wait for each result (s; at most a day)")
    m.add_argument("--namespace", type=_namespace, default="",
                   help="ROS namespace of the whole graph (a pad: pad_a); two graphs in "
                   "two namespaces share a domain without mixing")
    m.add_argument("--rehearse", action="store_true",
                   help="also fly a true flight of the seed (tracking_simulator) and track "
                   "it (flight_tracker): rehearsal.csv, the IIP's miss, the alarms")
    m.add_argument("--rehearse-radar", action="append", default=[], metavar="STATION.yaml",
                   help="a radar station file (config/radar/*.yaml) whose tracks the "
                   "rehearsal's simulator publishes and its tracker filters; repeat for "
                   "more stations")
    m.add_argument("--rehearse-rate", type=real(gt=0.0, le=1000.0, unit="x"), default=20.0,
                   help="the rehearsal's time scale (default 20: 20 times real time)")
    m.set_defaults(func=cmd_mission)
    return p


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if argv and argv[0] == "echo":       # its own parser: ROS arguments pass through
        from sounding_ros.app.echo import main as echo_main
        return echo_main(argv[1:])
    args = build_parser().parse_args(argv)
    from sounding_ros.app.errors import run_command
    return run_command(f"sounding {args.command}", args.func, args)


if __name__ == "__main__":
    sys.exit(main())
