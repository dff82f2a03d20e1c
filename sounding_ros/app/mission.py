"""The main job: run the mission graph as separate node processes and report.

``sounding mission`` starts the graph (each node its own process, real DDS in this run's
own domain, on loopback unless ``--range-peers`` names unicast peers):
``mission_recorder``, ``trajectory_simulator``, ``wind_profile_publisher``,
``wind_compensator`` and ``recovery_predictor``. It waits on discovery and on the
graph's own topics (never on sleeps) for the launch solution, the landing
dispersion and the recovery predictor's launch verdict, prints a readable summary (the
verdict first), stops the recorder cleanly, writes the report,
and shuts the graph down with SIGINT. Everything lands in one output folder:
``bag/`` (the MCAP recording), ``report.html`` with its figures, ``summary.json``,
``logs/``.
"""

from __future__ import annotations

import json
import math
import os
import sys
import time
from datetime import datetime, timezone
from pathlib import Path

from sounding_ros.app.processes import ProcessGraph, local_dds_env
from sounding_ros.app.report_cmd import solution_dict
from sounding_ros.files import write_text_atomic
from sounding_ros.io.recording import recorder_counts

__all__ = ["run_mission", "format_solution"]


def _say(msg: str) -> None:
    print(f"[mission] {msg}", flush=True)


def _p(point) -> str:
    if math.isnan(point.east_m):
        return "n/a"
    return (f"t {point.time_s:,.0f} s  east {point.east_m / 1000:,.2f} km  north "
            f"{point.north_m / 1000:,.2f} km  ({point.latitude_deg:.5f}, "
            f"{point.longitude_deg:.5f})")


def format_solution(sol, disp=None, verdict=None) -> str:
    """The launch solution (and dispersion) messages as the range engineer reads them.
    Every azimuth, heading and ellipse orientation is in degrees clockwise from north;
    winds also as the direction they blow from and their speed. ``verdict``: the launch
    decision (a LaunchVerdict message or a ``decision.LaunchVerdict``), printed first:
    ``VERDICT: GO`` or ``VERDICT: NO-GO — <each failed criterion>``, then one line per
    criterion; a message that does not make a verdict (its go disagrees with its
    reasons) is printed as NO-GO, saying so."""
    from sounding_ros.env.wind import speed_and_direction_from
    head = [] if verdict is None else _verdict_lines(verdict) + [""]
    t = sol.trajectory
    bw_speed, bw_from = speed_and_direction_from(sol.ballistic_wind_east_mps,
                                                 sol.ballistic_wind_north_mps)
    lines = [
        "LAUNCH SOLUTION" + ("" if sol.success else f"  (NOT CONVERGED: {sol.message})")
        + "   (azimuths in deg clockwise from north)",
        f"  launcher      elevation {sol.elevation_deg:8.4f} deg   azimuth "
        f"{sol.azimuth_deg % 360.0:8.3f} deg",
        f"  preliminary   elevation {sol.preliminary_elevation_deg:8.4f} deg   azimuth "
        f"{sol.preliminary_azimuth_deg % 360.0:8.3f} deg   (wind weighting)",
        f"  nominal       elevation {sol.nominal_elevation_deg:8.4f} deg   azimuth "
        f"{sol.nominal_azimuth_deg % 360.0:8.3f} deg   (no wind)",
        f"  ballistic wind  east {sol.ballistic_wind_east_mps:+.2f} m/s  north "
        f"{sol.ballistic_wind_north_mps:+.2f} m/s  (from {bw_from:05.1f} deg at "
        f"{bw_speed:.1f} m/s)",
        f"  separation at q = {sol.target_dynamic_pressure_pa:g} Pa: "
        f"{sol.altitude_at_target_q_before_m:,.1f} m uncompensated -> "
        f"{sol.altitude_at_target_q_after_m:,.1f} m compensated (target "
        f"{sol.target_altitude_m:,.0f} m, residual {sol.residual_m:.2f} m)",
        f"  {sol.iterations} pattern-search iterations, {sol.simulations} simulations on "
        f"the simulator service, {sol.wall_time_s:.2f} s"
        + (f" (+{sol.report_simulations} for the report)" if sol.report_simulations else ""),
        "",
        "COMPENSATED FLIGHT",
        f"  rail exit {t.rail_exit_velocity_mps:.1f} m/s, sinking angle "
        f"{t.rail_exit_sinking_angle_deg:.4f} deg; apogee {t.apogee_altitude_m:,.0f} m at "
        f"{t.apogee_time_s:.1f} s",
        f"  separation {t.separation_time_s:.2f} s at {t.separation_altitude_m:,.0f} m, q "
        f"{t.separation_dynamic_pressure_pa:.2f} Pa (q_min {t.separation_q_min_pa:.2f} Pa, "
        f"inflation condition {'met' if t.separation_condition_ok else 'NOT met'})",
        f"  deployment {t.deployment_duration_s:.2f} s, closest rocket-sonde approach "
        + ("increases only" if math.isnan(t.deployment_min_distance_m)
           else f"{t.deployment_min_distance_m:.2f} m")
        + f", inflation {t.inflation_duration_s:.3f} s, opening load "
        f"{t.opening_load_n:.0f} N",
    ]
    names = list(t.body_names) or ["sonde", "motor"]
    landings = list(t.body_landings) or [t.sonde_landing, t.motor_landing]
    if "sonde" not in names:      # no sonde system: the flight's sonde lines say nothing
        lines = [x for x in lines if not (x.startswith("  deployment ") or (
            x.startswith("  separation ") and "inflation condition" in x))]
    for st in t.staging:
        lines.append(f"  stage {st.stage:<8} ignition {st.ignition_time_s:.2f} s, burnout "
                     f"{st.burnout_time_s:.2f} s at {st.burnout_altitude_m:,.0f} m"
                     + ("" if math.isnan(st.separation_time_s) else
                        f", jettisoned {st.separation_time_s:.2f} s"))
    for name, land in zip(names, landings):
        lines.append(f"  {name + ' lands':<13} {_p(land)}")
    if disp is not None:
        lines += _dispersion_lines(disp)
    return "\n".join(head + lines)


def _verdict_lines(verdict) -> list[str]:
    """``VERDICT: ...`` and one line per criterion, of a verdict or its message."""
    from sounding_ros.decision import LaunchVerdict
    if not isinstance(verdict, LaunchVerdict):
        from sounding_ros.ros.convert import verdict_from_msg
        try:
            verdict = verdict_from_msg(verdict)
        except ValueError as exc:
            return [f"VERDICT: NO-GO — the launch verdict message is damaged ({exc})"]
    return verdict.lines()


def _dispersion_lines(disp) -> list[str]:
    """The dispersion message's part: every landed sample counts in the statistics,
    whatever mode it came down in; ``failed_samples`` are those that could not be
    flown. Where the message carries them (see docs/dispersion.md), each body's line
    also gives P(outside) with its exact 95 % interval and the modes' counts."""
    lines = ["", f"LANDING DISPERSION  ({disp.samples} samples, {disp.failed_samples} "
             f"could not be flown, seed {disp.seed}, {disp.descent_model} descent, "
             f"{disp.wall_time_s:.1f} s)"]
    for kind, n, example in zip(disp.failure_kinds, disp.failure_counts,
                                disp.failure_examples):
        lines.append(f"  failed  {n} x {kind}" + (f": e.g. {example}" if example else ""))
    for w in disp.warnings:
        lines.append(f"  WARNING: {w}")
    modes = list(zip(disp.descent_modes,
                     disp.descent_mode_counts,
                     disp.descent_mode_examples))
    for mode, n, example in modes:
        if mode != "nominal":
            lines.append(f"  flown   {int(n)} x {mode}" + (f": e.g. {example}"
                                                          if example else ""))
    for b in (list(disp.bodies) or [disp.sonde, disp.motor]):
        # the exact interval; a fixed-size array left unfilled is [0, 0] and NaN is no
        # interval: either is said by omission
        ci = _interval(b.probability_outside_ci95)
        modes = list(zip(list(b.descent_modes),
                         list(b.descent_mode_counts)))
        outside = list(b.descent_mode_outside_counts)
        lines.append(f"  {b.body:<6} mean east {b.mean.east_m / 1000:,.2f} km north "
                     f"{b.mean.north_m / 1000:,.2f} km  CEP50 {b.cep50_m:,.0f} m  CEP90 "
                     f"{b.cep90_m:,.0f} m  P(outside safety area) "
                     f"{b.probability_outside_safety_area:.3f}"
                     + (f" [{ci[0]:.3f}, {ci[1]:.3f}] (95 %, exact)" if ci else "")
                     + ("  modes: " + ", ".join(f"{int(n)} {m}" for m, n in modes)
                        if modes else ""))
        if ci and len(outside) == len(modes) and len(modes) > 1:
            from sounding_ros.planning.dispersion.statistics import clopper_pearson
            parts = []
            for (m, n), k in zip(modes, outside):
                mci = clopper_pearson(int(k), int(n))
                parts.append(f"{m} {int(k)}/{int(n)}" + (
                    f" [{mci[0]:.3f}, {mci[1]:.3f}]" if mci else ""))
            lines.append("         outside by mode: " + ", ".join(parts))
        worst = _interval(b.worst_case_probability_outside_ci95)
        if ci and worst and int(disp.failed_samples):
            lines.append(f"         worst case (the {disp.failed_samples} not flown counted "
                         f"outside) {b.worst_case_probability_outside:.3f} "
                         f"[{worst[0]:.3f}, {worst[1]:.3f}] (95 %, exact)")
        for e in b.ellipses:
            lines.append(f"         {e.sigma:.0f}-sigma ellipse {e.semi_major_m:,.0f} x "
                         f"{e.semi_minor_m:,.0f} m, major axis at azimuth "
                         f"{e.azimuth_deg:.1f} deg")
    return lines


def _interval(v) -> list[float]:
    """[low, high] of a fixed-size interval field; [] when unset ([0, 0], NaN, absent)."""
    if v is None:
        return []
    ci = [float(x) for x in v]
    return ci if len(ci) == 2 and ci[1] > 0.0 else []


def run_mission(args) -> int:
    from sounding_ros_interfaces.msg import (
        LandingDispersion,
        LaunchSolution,
        LaunchVerdict,
        LaunchWindow,
        Status,
    )

    from sounding_ros.app.probe import GraphProbe
    from sounding_ros.env.site import LaunchSite
    from sounding_ros.ros.convert import stamp_ns
    from sounding_ros.ros.qos import (
        DISPERSION_TOPIC,
        LATCHED,
        LAUNCH_SOLUTION_TOPIC,
        SIMULATE_SERVICE,
        STATUS,
        VERDICT_TOPIC,
        WINDOW_TOPIC,
    )

    stamp = datetime.now(timezone.utc).strftime("%Y%m%dT%H%M%SZ")
    out = Path(args.out or Path("runs") / stamp).resolve()
    (out / "logs").mkdir(parents=True, exist_ok=True)
    domain = int(os.environ.get("ROS_DOMAIN_ID", "42"))
    env = local_dds_env(domain)
    if args.range_peers:
        env["ROS_STATIC_PEERS"] = args.range_peers
    site = LaunchSite.load(args.site) if args.site else LaunchSite.default()
    # refused here, before any node starts, as the nodes would refuse it
    from sounding_ros.app.options import earth as earth_of
    earth_of(args)
    earth_radius_m = float(getattr(args, "earth_radius_m", None) or 0.0)
    radar = _rehearsal_radar(args)
    _say(f"output folder {out}")
    _say("DDS on loopback only" + (f", unicast peers {args.range_peers}"
                                   if args.range_peers else "") + f", domain {domain}")

    from sounding_ros.paths import config_dir
    params_file = Path(args.params_file) if args.params_file else \
        config_dir() / "params" / "mission.yaml"
    ns = args.namespace.strip("/")
    if ns:
        _say(f"namespace /{ns}: every topic and service of the graph is under it")
    t0 = time.monotonic()
    graph = ProcessGraph(out / "logs", env)
    pf = [params_file]
    probe = None
    rc = 1
    sol = disp = verdict = None
    rehearsal_ok = True
    try:
        rec = graph.start("mission_recorder", name="mission_recorder", params_files=pf,
                          namespace=ns, params={"output": str(out / "bag")})
        graph.start("trajectory_simulator", name="trajectory_simulator", params_files=pf,
                    namespace=ns, params={"rocket": args.rocket, "earth": args.earth,
                                          "earth_radius_m": earth_radius_m})
        graph.start("recovery_predictor", name="recovery_predictor", params_files=pf, namespace=ns,
                    params={"rocket": args.rocket, "earth": args.earth,
                            "earth_radius_m": earth_radius_m,
                            "samples": args.samples,
                            "seed": args.seed})
        graph.start("launch_window", name="launch_window", params_files=pf, namespace=ns)
        graph.start("wind_compensator", name="wind_compensator", params_files=pf, namespace=ns,
                    params={"target_q_pa": args.target_q_pa,
                            "target_altitude_m": args.target_altitude_m,
                            "nominal_azimuth_deg": args.azimuth_deg})
        graph.start("wind_profile_publisher", name="wind_profile_publisher", params_files=pf,
                    namespace=ns,
                    params={"wind": args.wind, "site_name": site.name,
                            "sounding_heights": args.sounding_heights,
                            "site_latitude_deg": site.latitude_deg,
                            "site_longitude_deg": site.longitude_deg,
                            "site_altitude_m": site.altitude_m})
        probe = GraphProbe(domain, name="mission_monitor", namespace=ns)
        rec_status = probe.subscribe(Status, "mission_recorder/status", STATUS)
        solutions = probe.subscribe(LaunchSolution, LAUNCH_SOLUTION_TOPIC, LATCHED)
        dispersions = probe.subscribe(LandingDispersion, DISPERSION_TOPIC, LATCHED)
        verdicts = probe.subscribe(LaunchVerdict, VERDICT_TOPIC, LATCHED)
        windows = probe.subscribe(LaunchWindow, WINDOW_TOPIC, LATCHED)
        _say(f"graph started; waiting for the launch solution ({args.wind})")
        sol = _take_watching(probe, solutions, args.timeout_s, graph, "the launch solution")
        _say(f"launch solution after {time.monotonic() - t0:.1f} s; waiting for the "
             f"landing dispersion ({args.samples} samples)")
        disp = _take_watching(probe, dispersions, args.timeout_s, graph,
                              "the landing dispersion")
        _say(f"landing dispersion after {time.monotonic() - t0:.1f} s")
        # the predictor's verdict on this solution and dispersion (one it decided on
        # another setting, or while this dispersion was computed, is not this one's)
        key = stamp_ns(sol.header.stamp)
        verdict = _take_watching(probe, verdicts, args.timeout_s, graph,
                                 "the launch verdict",
                                 where=lambda v: stamp_ns(v.solution_stamp) == key
                                 and v.elevation_deg == disp.elevation_deg
                                 and v.azimuth_deg == disp.azimuth_deg
                                 and not {"dispersion", "launch_solution"}
                                 & set(v.reason_names))
        # the launch window with this solution judged in it
        window = _take_watching(probe, windows, args.timeout_s, graph,
                                "the launch window with the verdict",
                                where=lambda w: any(stamp_ns(e.solution_stamp) == key
                                                    and e.judged for e in w.entries))
        print()
        print(format_solution(sol, disp, verdict))
        print()
        if getattr(args, "rehearse", False):
            rehearsal_ok = _rehearse(args, graph, probe, sol, out, ns, pf, earth_radius_m,
                                     radar)
        # the results, and the request and the answer (two service events) of every
        # simulation the solution and its report took (a recorder that lagged gets what
        # it missed at the writers' next heartbeat)
        wanted = {LAUNCH_SOLUTION_TOPIC: 1, DISPERSION_TOPIC: 1, VERDICT_TOPIC: 1,
                  WINDOW_TOPIC: int(window.version),
                  f"{SIMULATE_SERVICE}/_service_event":
                      2 * (int(sol.simulations) + int(sol.report_simulations))}
        recorded, missing = _recording_holds(probe, rec_status, graph, wanted)
        code = rec.stop()
        lost = recorder_counts(recorded.message).lost if recorded is not None else {}
        if lost:
            _say("RECORDING HAS GAPS: messages lost before the recorder received them: "
                 + ", ".join(f"{t} ({n})" for t, n in lost.items()))
        if recorded is not None and recorded.state == "write_failed":
            _say(f"RECORDING INCOMPLETE: {recorded.message}")
        elif recorded is None:
            _say(f"RECORDING INCOMPLETE: {_RECORDING_WAIT_S:g} s after the results were "
                 "published the recorder held " + "; ".join(
                     f"{t}: {have} of at least {n}" for t, (have, n) in missing.items()))
        _say(f"recording closed ({'cleanly' if code == 0 else f'exit {code}'}): "
             f"{out / 'bag'}")
        rc = 0 if sol.success and recorded is not None and \
            recorded.state != "write_failed" else 1
        if getattr(args, "rehearse", False) and not rehearsal_ok:
            rc = 1
        summary = {"launch_solution": solution_dict(sol),
                   "landing_dispersion": _msg_dict(disp),
                   "launch_verdict": _msg_dict(verdict),
                   "wind": sol.wind.provenance, "bag": str(out / "bag")}
        try:
            write_text_atomic(out / "summary.json", json.dumps(summary, indent=2) + "\n")
            report = _write_report(out, sol, disp, params_file, verdict)
            if report:
                _say(f"report {report}")
            maps = _write_maps(out, sol, disp, params_file)
            _say(f"launch window {_write_window(out, window)} ({len(window.entries)} "
                 "solution(s), as recovery/launch_window holds them)")
            _say("maps " + ", ".join(str(p) for p in maps) + " (Google Earth, QGIS, "
                 "geojson.io: samples, means, nominal landings, ellipses, safety area, "
                 "the compensated flight's paths in 3-D)")
        except OSError as exc:
            _say(f"cannot write {exc.filename or out}: {exc.strerror or exc}; the results "
                 "above are complete, the files in the output folder are not")
            rc = 1
    except (TimeoutError, RuntimeError) as exc:
        _say(f"mission failed: {exc}")
        for proc in graph.processes:
            tail = proc.log().splitlines()[-15:]
            if tail:
                print(f"--- {proc.name} ---\n" + "\n".join(tail), file=sys.stderr)
        rc = 1
    finally:
        if probe is not None:
            probe.close()
        codes = graph.stop_all()
        bad = {k: v for k, v in codes.items() if v != 0}
        if bad:
            _say(f"nodes exited abnormally: {bad}")
            rc = rc or 1
        else:
            _say("graph shut down cleanly")
    _say(f"results in {out}")
    return rc


#: how often the main job looks at its node processes while it waits
_WATCH_PERIOD_S = 0.5


#: how long the main job waits for the recorder to hold the results before it stops it
_RECORDING_WAIT_S = 10.0


def _recording_holds(probe, q, graph: ProcessGraph, counts: dict[str, int],
                     timeout_s: float = _RECORDING_WAIT_S):
    """``(status, {})``: the recorder's status once it lists at least ``counts[topic]``
    messages of each topic (its "topic (n)" entries; a relative topic matches in any
    namespace; one the recorder says it excludes by its parameter is not waited for), or
    once it reports a failed write; ``(None, missing)`` if neither comes
    within ``timeout_s``, ``missing`` naming each topic short of its count as
    ``(held, wanted)`` in the last status seen."""
    held = {t: 0 for t in counts}
    wanted = dict(counts)

    def done(m) -> bool:
        if m.state == "write_failed":
            return True
        says = recorder_counts(m.message)
        for t in list(wanted):
            if says.is_excluded(t):
                del wanted[t]     # the operator chose not to record it
                continue
            held[t] = says.received_of(t)
        return all(held[t] >= n for t, n in wanted.items())
    try:
        return _take_watching(probe, q, timeout_s, graph, "the recording of the results",
                              where=done), {}
    except TimeoutError:
        return None, {t: (held[t], n) for t, n in wanted.items() if held[t] < n}


def _take_watching(probe, q, timeout_s: float, graph: ProcessGraph, what: str,
                   where=None):
    """The next message of ``q``, but fail within a watch period when a node process of
    the graph dies meanwhile, naming it, its exit code and its last log lines."""
    deadline = time.monotonic() + timeout_s
    while True:
        for proc in graph.processes:
            if not proc.running() and not proc.ended_on_purpose:
                tail = "\n".join(proc.log().splitlines()[-8:])
                raise RuntimeError(f"node {proc.name} died (exit code {proc.returncode}) "
                                   f"while waiting for {what}; its last log lines:\n{tail}")
        left = deadline - time.monotonic()
        if left <= 0:
            raise TimeoutError(f"no {what} in {timeout_s:g} s (every node still running)")
        try:
            return probe.take(q, timeout=min(_WATCH_PERIOD_S, left), where=where)
        except TimeoutError:
            continue


def _node_params(params_file: Path, node: str) -> dict:
    """The ``ros__parameters`` of ``node`` in the graph's params file ({} when it has no
    block for it, or cannot be read: the node then runs on its defaults too)."""
    import yaml
    try:
        params = yaml.safe_load(Path(params_file).read_text()) or {}
        for key, block in params.items():
            if str(key).endswith(node):
                return dict((block or {}).get("ros__parameters") or {})
    except (OSError, yaml.YAMLError, AttributeError, TypeError):
        pass
    return {}


def _write_window(out: Path, window) -> Path:
    """window.csv of the launch window as the graph holds it (``sounding window``'s
    columns, one row per launch solution, judged at that version's time)."""
    from sounding_ros.app.window_cmd import write_graph_window_csv
    return write_graph_window_csv(window, out)


def _write_maps(out: Path, sol, disp, params_file: Path) -> list[Path]:
    """landing.geojson and landing.kml of the graph's results, next to the report; the
    safety area is the predictor's (its ``uncertainty`` parameter in the params file,
    else the shipped model's)."""
    from sounding_ros.planning.dispersion import UncertaintyModel
    from sounding_ros.report.exports import LandingMap, write_geojson, write_kml
    from sounding_ros.ros.convert import site_from_msg, solution_record
    model_file = _node_params(params_file, "recovery_predictor").get("uncertainty") or ""
    model = UncertaintyModel.from_yaml(model_file) if model_file else \
        UncertaintyModel.default()
    m = LandingMap.of_summaries(site_from_msg(disp.site), solution_dict(sol), _msg_dict(disp),
                                model.safety_area)
    try:
        comp = solution_record(sol)
    except ValueError as exc:
        _say(f"maps: NOTE no flight tracks: {exc}")
    else:
        if comp is None:
            _say("maps: NOTE no flight tracks (the launch solution carries no record of "
                 "the compensated flight)")
        else:
            m = m.with_tracks(comp)
    return [write_geojson(m, out / "landing.geojson"), write_kml(m, out / "landing.kml")]


def _msg_dict(msg) -> dict:
    from sounding_ros.app.echo import message_to_dict
    return message_to_dict(msg)


def _write_report(out: Path, sol, disp, params_file: Path | None = None, verdict=None):
    """The HTML report of the run, drawn from the graph's results only: the launch
    solution's flight records (the compensated mission and its two references as the
    trajectory simulator flew them, ``LaunchSolution.flights``), its weighting factors,
    the landing dispersion and the predictor's launch verdict (shown first); the safety
    area is the predictor's (its ``uncertainty`` parameter in the params file, else the
    shipped model's)."""
    try:
        from sounding_ros.errors import ReportError
        from sounding_ros.report.page import render_report
    except ImportError:
        return None
    from sounding_ros.app.report_cmd import run_from_messages, thinning_notes
    model_file = (_node_params(params_file, "recovery_predictor").get("uncertainty")
                  if params_file else "") or None
    try:
        run_dir = run_from_messages(out, sol, disp, uncertainty=model_file,
                                    verdict=verdict)
    except ReportError as exc:
        _say(f"NO REPORT: {exc}")
        return None
    _say("report: drawn from the launch solution's flight records (nothing flown again)")
    for note in thinning_notes(run_dir):
        _say(f"report: NOTE {note}")
    return render_report(run_dir)


# -- sounding mission --rehearse ------------------------------------------------------------

#: rehearsal.csv's columns, one row per ImpactPrediction of flight_tracker
REHEARSAL_COLUMNS = ("time_since_liftoff_s", "iip_latitude_deg", "iip_longitude_deg",
                     "miss_m", "iip_range_m", "sigma_major_m", "inside_safety_area",
                     "alarm", "method", "status", "drag_fall_age_s")


#: the rehearsal's GNSS rate (Hz; assumed: at 20x, 40 fixes and 40 velocities a second of
#: the tracker's clock, which it files as they come: test_tracking_simulator's setting)
_REHEARSAL_GNSS_HZ = 2.0


#: landing_forecast.csv's columns, one row per body of each LandingForecast of the tracker
LANDING_FORECAST_COLUMNS = ("time_since_liftoff_s", "body", "status", "from_time_s",
                            "latitude_deg", "longitude_deg", "landing_time_s", "miss_m",
                            "reason")


#: truth.csv's columns, one row per body of the true flight (for the report: the other
#: files hold the misses, not the true positions)
TRUTH_COLUMNS = ("body", "latitude_deg", "longitude_deg", "time_s")


def _write_truth(out: Path, truth_of: dict, t0_ns: int) -> None:
    """truth.csv: where and when (s since lift-off) each body of the true flight landed
    (the simulator's tracking/truth/<body>)."""
    import csv

    from sounding_ros.ros.convert import stamp_ns
    with open(out / "truth.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(TRUTH_COLUMNS)
        for b, tr in truth_of.items():
            w.writerow([b, f"{tr.latitude:.7f}", f"{tr.longitude:.7f}",
                        f"{(stamp_ns(tr.header.stamp) - t0_ns) / 1e9:.3f}"])


def _rehearsal_landings(forecasts, truth_of: dict, out: Path) -> None:
    """The tracker's landing forecasts against the true landings (landing_forecast.csv;
    the first and the last forecast of each body said)."""
    import csv

    from sounding_ros.env.site import geodesic_distance_m
    got = []
    while not forecasts.empty():
        got.append(forecasts.get_nowait())
    rows = []
    for f in got:
        for b in f.bodies:
            tr, ld = truth_of.get(b.body), b.landing
            miss = geodesic_distance_m(ld.latitude_deg, ld.longitude_deg, tr.latitude,
                                       tr.longitude) if tr is not None and math.isfinite(
                ld.latitude_deg) else math.nan
            rows.append((f.time_since_liftoff_s, b.body, b.status,
                         b.from_time_since_liftoff_s, ld.latitude_deg, ld.longitude_deg,
                         ld.time_s, miss, b.reason))
    with open(out / "landing_forecast.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(LANDING_FORECAST_COLUMNS)
        for r in rows:
            w.writerow([f"{r[0]:.3f}", r[1], r[2], f"{r[3]:.3f}", f"{r[4]:.7f}",
                        f"{r[5]:.7f}", f"{r[6]:.1f}", f"{r[7]:.1f}", r[8]])
    _say(f"rehearsal: {len(got)} landing forecasts; {out / 'landing_forecast.csv'}")
    for body in sorted({r[1] for r in rows}):
        mine = [r for r in rows if r[1] == body and math.isfinite(r[7])]
        if not mine:
            _say(f"rehearsal: no forecast of the {body}'s landing against a true one")
            continue
        first, last = mine[0], mine[-1]
        _say(f"rehearsal: the {body}'s forecast landing misses the true one by "
             f"{first[7]:,.0f} m at {first[0]:.1f} s, {last[7]:,.0f} m at {last[0]:.1f} s "
             f"({last[2]}, from the state of {last[3]:.1f} s)")


def _rehearsal_radar(args) -> str:
    """The rehearsal's radar stations (``--rehearse-radar``), read here so that a
    damaged file is refused before any node starts (its file, field and value named),
    as one ``radar_stations`` value for both nodes: absolute paths, comma-separated."""
    paths = [str(Path(p).resolve()) for p in (getattr(args, "rehearse_radar", None) or [])]
    if paths:
        from sounding_ros.ros.radar_input import load_stations
        load_stations(paths, parameter="--rehearse-radar")
    return ",".join(paths)


def _rehearse(args, graph: ProcessGraph, probe, sol, out: Path, ns: str, pf: list,
              earth_radius_m: float, radar: str = "") -> bool:
    """The rehearsal (docs/rehearsal.md): flight_tracker, then tracking_simulator (its
    lift-off right after it starts: the solution is latched), both in the graph; waits
    for the simulator's truth and for its last measurement, drains the tracker's
    predictions and range-safety statuses, writes rehearsal.csv and prints the miss.
    False when something was not had (said)."""
    import csv

    from sensor_msgs.msg import NavSatFix
    from sounding_ros_interfaces.msg import (
        ImpactPrediction,
        LandingForecast,
        RangeSafetyStatus,
        Status,
    )
    from std_msgs.msg import Header

    from sounding_ros.env.site import geodesic_distance_m
    from sounding_ros.ros import tracking_sim_msgs as tm
    from sounding_ros.ros.convert import stamp_ns
    from sounding_ros.ros.qos import LATCHED, STATUS
    from sounding_ros.ros.tracker_publish import TOPICS
    from sounding_ros.ros.tracker_worker import LANDING_TOPIC
    from sounding_ros.vehicle.recovery_system import RecoverySystem
    from sounding_ros.vehicle.rocket import load_rocket

    rate = float(args.rehearse_rate)
    preds = probe.subscribe(ImpactPrediction, TOPICS["prediction"], tm.MEASUREMENTS)
    safety = probe.subscribe(RangeSafetyStatus, TOPICS["safety"], tm.MEASUREMENTS)
    truths = {b: probe.subscribe(NavSatFix, tm.TRUTH_TOPIC_PREFIX + b, LATCHED)
              for b in ("motor", "rocket")}
    sonde_truth = probe.subscribe(NavSatFix, tm.TRUTH_TOPIC_PREFIX + "sonde", LATCHED)
    forecasts = probe.subscribe(LandingForecast, LANDING_TOPIC, tm.MEASUREMENTS)
    # the receiver rides the ballistic body (the simulator's default): the tracker is
    # told, so that its process model and forecast fly that body after the separation
    rec = load_rocket(args.rocket).recovery
    tracked = "motor" if isinstance(rec, RecoverySystem) else "rocket"
    liftoff = probe.subscribe(Header, tm.LIFTOFF_TOPIC, LATCHED)
    sim_status = probe.subscribe(Status, "tracking_simulator/status", STATUS)
    # the tracker's clock is the wall clock, the stamps run `rate` times faster: a
    # measurement is at most the flight's time ahead (a day covers any sounding rocket)
    graph.start("flight_tracker", name="flight_tracker", params_files=pf, namespace=ns,
                params={"rocket": args.rocket, "earth": args.earth,
                        "earth_radius_m": earth_radius_m, "reliable_inputs": True,
                        "future_tolerance_s": 3600.0,
                        # its period in the wall clock: the flight's is `rate` times
                        # longer, so 0.5 s of flight (the node's default) is 0.5/rate
                        # (the worker then runs back to back, 60-100 ms a fall)
                        "drag_iip_period_s": 0.5 / rate,
                        # the fall model's spread (~1 s of the worker) every second
                        # of wall time: 20 s of the flight at 20x
                        "fall_spread_period_s": min(5.0, max(1.0, 5.0 / rate)),
                        "nominal_elevation_deg": float(sol.elevation_deg),
                        "nominal_azimuth_deg": float(sol.azimuth_deg),
                        "tracked_body": tracked, "radar_stations": radar})
    fix_topic = (f"/{ns}/" if ns else "/") + tm.GNSS_FIX_TOPIC
    probe.wait_for_subscribers(fix_topic, timeout=args.timeout_s)
    graph.start("tracking_simulator", name="tracking_simulator", params_files=pf,
                namespace=ns, params={"rocket": args.rocket, "earth": args.earth,
                                      "earth_radius_m": earth_radius_m, "seed": args.seed,
                                      "rate": rate, "gnss_rate_hz": _REHEARSAL_GNSS_HZ,
                                      "tracked_body": tracked,
                                      "radar_stations": radar,
                                      # the tracker and the recorder: the recording
                                      # holds every measurement (the replay needs them)
                                      "wait_subscribers": 2})
    _say(f"rehearsal: tracking_simulator (seed {args.seed}, {rate:g}x, GNSS at "
         f"{_REHEARSAL_GNSS_HZ:g} Hz" + (f"; radar {radar}" if radar else "")
         + ") and flight_tracker "
         "started; waiting for the true flight's last measurement")
    try:
        _take_watching(probe, sim_status, args.timeout_s, graph,
                       "the tracking simulator's last measurement",
                       where=lambda m: m.state == "done")
        t0 = stamp_ns(_take_watching(probe, liftoff, 30.0, graph, "the lift-off").stamp)
    except TimeoutError as exc:
        _say(f"REHEARSAL INCOMPLETE: {exc}")
        return False
    truth = body = None
    for b, q in truths.items():
        try:
            truth, body = probe.take(q, timeout=5.0), b
            break
        except TimeoutError:
            continue
    if truth is None:
        _say("REHEARSAL INCOMPLETE: no true impact (tracking/truth/motor or rocket)")
        return False
    t_impact = (stamp_ns(truth.header.stamp) - t0) / 1e9
    # the tracker files the last measurements after the simulator's done: the predictions
    # until one at or after the true impact's time, or a quiet spell of 5 s (reported)
    got, quiet = [], time.monotonic()
    while time.monotonic() - quiet < 5.0:
        try:
            m = probe.take(preds, timeout=0.5)
        except TimeoutError:
            continue
        got.append(m)
        quiet = time.monotonic()
        if m.time_since_liftoff_s >= t_impact - 1.0:
            break
    stats = {}
    while True:
        try:
            s_ = probe.take(safety, timeout=0.5)
        except TimeoutError:
            break
        stats[stamp_ns(s_.header.stamp)] = s_
    rows = []
    for m in got:
        miss = geodesic_distance_m(m.latitude_deg, m.longitude_deg, truth.latitude,
                                   truth.longitude) if math.isfinite(m.latitude_deg) \
            else math.nan
        st = stats.get(stamp_ns(m.header.stamp))
        rows.append((m.time_since_liftoff_s, m.latitude_deg, m.longitude_deg, miss,
                     m.range_m, m.sigma_major_m,
                     "" if st is None else int(bool(st.inside)),
                     "" if st is None else int(bool(st.alarm)), m.method, m.status,
                     m.drag_fall_age_s))
    with open(out / "rehearsal.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(REHEARSAL_COLUMNS)
        for r in rows:
            w.writerow([f"{r[0]:.3f}", f"{r[1]:.7f}", f"{r[2]:.7f}", f"{r[3]:.1f}",
                        f"{r[4]:.1f}", f"{r[5]:.1f}", r[6], r[7], r[8], r[9],
                        f"{r[10]:.3f}"])
    burnout = load_rocket(args.rocket).burn_time_s
    last_t = rows[-1][0] if rows else math.nan
    _say(f"rehearsal: {len(rows)} IIPs of the {body} (true impact at {t_impact:.1f} s, "
         f"the last IIP at {last_t:.1f} s), {sum(r[7] == 1 for r in rows)} alarms, "
         f"{sum(r[6] == '' for r in rows)} without a range-safety status; "
         f"{out / 'rehearsal.csv'}")
    truth_of = {body: truth}
    try:
        truth_of["sonde"] = probe.take(sonde_truth, timeout=2.0)
    except TimeoutError:
        pass
    _write_truth(out, truth_of, t0)
    _rehearsal_landings(forecasts, truth_of, out)
    if not rows or last_t < t_impact - 30.0:
        _say(f"REHEARSAL INCOMPLETE: the tracker's predictions end at {last_t:.1f} s, "
             f"the true impact is at {t_impact:.1f} s")
        return False

    def at(t):
        ok = [r for r in rows if r[0] >= t and r[9] == "ok" and r[4] > 0.0]
        return ok[0] if ok else None
    for what, r in (("burnout + 5 s", at(burnout + 5.0)), ("the end", rows[-1])):
        if r is None or not (r[4] > 0.0):
            _say(f"rehearsal: no IIP at {what}")
            continue
        _say(f"rehearsal: the IIP at {what} ({r[0]:.1f} s) misses the true impact by "
             f"{r[3]:,.0f} m, {100.0 * r[3] / r[4]:.2f} % of its range {r[4]:,.0f} m "
             f"(sigma_major {r[5]:,.0f} m)")
    return True
