"""The main job: run the mission graph as separate node processes and report.

``sounding mission`` starts the graph (each node its own process, real DDS in this run's
own domain, on loopback unless ``--range-peers`` names unicast peers):
``mission_recorder``, ``trajectory_simulator``, ``wind_profile_publisher``,
``wind_compensator`` and ``recovery_predictor``. It waits on discovery and on the
graph's own topics (never on sleeps) for the launch solution and the landing
dispersion, prints a readable summary, stops the recorder cleanly, writes the report,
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

from sounding_ros.files import write_text_atomic
from sounding_ros.app.processes import ProcessGraph, local_dds_env

__all__ = ["run_mission", "format_solution"]


def _say(msg: str) -> None:
    print(f"[mission] {msg}", flush=True)


def _p(point) -> str:
    if math.isnan(point.east_m):
        return "n/a"
    return (f"t {point.time_s:,.0f} s  east {point.east_m / 1000:,.2f} km  north "
            f"{point.north_m / 1000:,.2f} km  ({point.latitude_deg:.5f}, "
            f"{point.longitude_deg:.5f})")


def format_solution(sol, disp=None) -> str:
    """The launch solution (and dispersion) messages as the range engineer reads them.
    Every azimuth, heading and ellipse orientation is in degrees clockwise from north;
    winds also as the direction they blow from and their speed."""
    from sounding_ros.env.wind import speed_and_direction_from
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
        f"the simulator service, {sol.wall_time_s:.2f} s",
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
        lines += ["", f"LANDING DISPERSION  ({disp.samples} samples, {disp.failed_samples} "
                  f"failed, seed {disp.seed}, {disp.descent_model} descent, "
                  f"{disp.wall_time_s:.1f} s)"]
        for kind, n, example in zip(disp.failure_kinds, disp.failure_counts,
                                    disp.failure_examples):
            lines.append(f"  failed  {n} x {kind}" + (f": e.g. {example}" if example else ""))
        for w in getattr(disp, "warnings", ()):
            lines.append(f"  WARNING: {w}")
        for b in (list(disp.bodies) or [disp.sonde, disp.motor]):
            lines.append(f"  {b.body:<6} mean east {b.mean.east_m / 1000:,.2f} km north "
                         f"{b.mean.north_m / 1000:,.2f} km  CEP50 {b.cep50_m:,.0f} m  CEP90 "
                         f"{b.cep90_m:,.0f} m  P(outside safety area) "
                         f"{b.probability_outside_safety_area:.3f}")
            for e in b.ellipses:
                lines.append(f"         {e.sigma:.0f}-sigma ellipse {e.semi_major_m:,.0f} x "
                             f"{e.semi_minor_m:,.0f} m, major axis at azimuth "
                             f"{e.azimuth_deg:.1f} deg")
    return "\n".join(lines)


def run_mission(args) -> int:
    from sounding_ros_interfaces.msg import LandingDispersion, LaunchSolution, Status

    from sounding_ros.ros.convert import environment_from_msg
    from sounding_ros.app.probe import GraphProbe
    from sounding_ros.ros.qos import (DISPERSION_TOPIC, LATCHED, LAUNCH_SOLUTION_TOPIC,
                                      STATUS)
    from sounding_ros.env.site import LaunchSite

    stamp = datetime.now(timezone.utc).strftime("%Y%m%dT%H%M%SZ")
    out = Path(args.out or Path("runs") / stamp).resolve()
    (out / "logs").mkdir(parents=True, exist_ok=True)
    domain = int(os.environ.get("ROS_DOMAIN_ID", "42"))
    env = local_dds_env(domain)
    if args.range_peers:
        env["ROS_STATIC_PEERS"] = args.range_peers
    site = LaunchSite.load(args.site) if args.site else LaunchSite.default()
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
    sol = disp = None
    try:
        rec = graph.start("mission_recorder", name="mission_recorder", params_files=pf, namespace=ns,
                          params={"output": str(out / "bag")})
        graph.start("trajectory_simulator", name="trajectory_simulator", params_files=pf, namespace=ns,
                    params={"rocket": args.rocket, "earth": args.earth})
        graph.start("recovery_predictor", name="recovery_predictor", params_files=pf, namespace=ns,
                    params={"rocket": args.rocket, "earth": args.earth,
                            "samples": args.samples,
                            "seed": args.seed})
        graph.start("wind_compensator", name="wind_compensator", params_files=pf, namespace=ns,
                    params={"target_q_pa": args.target_q_pa,
                            "target_altitude_m": args.target_altitude_m,
                            "nominal_azimuth_deg": args.azimuth_deg})
        graph.start("wind_profile_publisher", name="wind_profile_publisher", params_files=pf, namespace=ns,
                    params={"wind": args.wind, "site_name": site.name,
                            "sounding_heights": args.sounding_heights,
                            "site_latitude_deg": site.latitude_deg,
                            "site_longitude_deg": site.longitude_deg,
                            "site_altitude_m": site.altitude_m})
        probe = GraphProbe(domain, name="mission_monitor", namespace=ns)
        rec_status = probe.subscribe(Status, "mission_recorder/status", STATUS)
        solutions = probe.subscribe(LaunchSolution, LAUNCH_SOLUTION_TOPIC, LATCHED)
        dispersions = probe.subscribe(LandingDispersion, DISPERSION_TOPIC, LATCHED)
        _say(f"graph started; waiting for the launch solution ({args.wind})")
        sol = _take_watching(probe, solutions, args.timeout_s, graph, "the launch solution")
        _say(f"launch solution after {time.monotonic() - t0:.1f} s; waiting for the "
             f"landing dispersion ({args.samples} samples)")
        disp = _take_watching(probe, dispersions, args.timeout_s, graph,
                              "the landing dispersion")
        _say(f"landing dispersion after {time.monotonic() - t0:.1f} s")
        print()
        print(format_solution(sol, disp))
        print()
        recorded = _recording_holds(probe, rec_status, graph,
                                    (LAUNCH_SOLUTION_TOPIC, DISPERSION_TOPIC))
        code = rec.stop()
        if recorded is not None and recorded.state == "write_failed":
            _say(f"RECORDING INCOMPLETE: {recorded.message}")
        elif recorded is None:
            _say("RECORDING INCOMPLETE: the recorder had not recorded the solution and the "
                 "dispersion 10 s after they were published")
        _say(f"recording closed ({'cleanly' if code == 0 else f'exit {code}'}): "
             f"{out / 'bag'}")
        rc = 0 if sol.success and recorded is not None and \
            recorded.state != "write_failed" else 1
        summary = {"launch_solution": _msg_dict(sol), "landing_dispersion": _msg_dict(disp),
                   "wind": sol.wind.provenance, "bag": str(out / "bag")}
        try:
            write_text_atomic(out / "summary.json", json.dumps(summary, indent=2) + "\n")
            report = _write_report(out, args, sol, disp,
                                   environment_from_msg(sol.wind, earth=args.earth),
                                   params_file)
            if report:
                _say(f"report {report}")
            maps = _write_maps(out, sol, disp, params_file)
            _say("maps " + ", ".join(str(p) for p in maps) + " (Google Earth, QGIS, "
                 "geojson.io: samples, means, nominal landings, ellipses, safety area)")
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


def _recording_holds(probe, q, graph: ProcessGraph, topics, timeout_s: float = 10.0):
    """The recorder's status once it lists every topic of ``topics`` as recorded, or
    once it reports a failed write; None if neither comes within ``timeout_s``."""
    def done(m) -> bool:
        return m.state == "write_failed" or all(t in m.message for t in topics)
    try:
        return _take_watching(probe, q, timeout_s, graph, "the recording of the results",
                              where=done)
    except TimeoutError:
        return None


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


def _write_maps(out: Path, sol, disp, params_file: Path) -> list[Path]:
    """landing.geojson and landing.kml of the graph's results, next to the report; the
    safety area is the predictor's (its ``uncertainty`` parameter in the params file,
    else the shipped model's)."""
    from sounding_ros.planning.dispersion import UncertaintyModel
    from sounding_ros.report.exports import LandingMap, write_geojson, write_kml
    from sounding_ros.ros.convert import site_from_msg
    model_file = _node_params(params_file, "recovery_predictor").get("uncertainty") or ""
    model = UncertaintyModel.from_yaml(model_file) if model_file else \
        UncertaintyModel.default()
    m = LandingMap.of_summaries(site_from_msg(disp.site), _msg_dict(sol), _msg_dict(disp),
                                model.safety_area)
    return [write_geojson(m, out / "landing.geojson"), write_kml(m, out / "landing.kml")]


def _msg_dict(msg) -> dict:
    from sounding_ros.app.echo import message_to_dict
    return message_to_dict(msg)


#: how far the report's mission may be from the graph's compensated flight (m, s): the
#: same code, settings and wind give the same numbers; a difference means the report
#: flew another rocket file, Earth or setting than the graph's simulator
_GRAPH_CHECK_TOL = {"m": 0.5, "s": 0.05}


def graph_check(summary: dict, trajectory: dict) -> dict:
    """The report's mission (its ``summary()``) against the graph's compensated flight
    (``LaunchSolution.trajectory`` as a dict): the largest differences of the
    separation, the apogee and every body's landing, and the disagreements beyond
    :data:`_GRAPH_CHECK_TOL` ("agrees" false then, each named)."""
    sep = summary.get("separation") or {}
    pairs = [("separation altitude", "m", sep.get("altitude_m"),
              trajectory.get("separation_altitude_m")),
             ("separation time", "s", sep.get("time_s"),
              trajectory.get("separation_time_s")),
             ("apogee altitude", "m", summary.get("apogee_altitude_m"),
              trajectory.get("apogee_altitude_m"))]
    lands = summary.get("landings") or {}
    for name, point in zip(trajectory.get("body_names") or (),
                           trajectory.get("body_landings") or ()):
        mine = lands.get(name) or {}
        for k in ("east_m", "north_m"):
            pairs.append((f"{name} landing {k[:-2]}", "m", mine.get(k), point.get(k)))
        pairs.append((f"{name} landing time", "s", mine.get("time_s"), point.get("time_s")))
    worst = {"m": 0.0, "s": 0.0}
    differ = []
    for what, unit, a, b in pairs:
        if a is None and b is None:
            continue
        if a is None or b is None or not (math.isfinite(a) and math.isfinite(b)):
            differ.append(f"{what}: {a} here, {b} in the graph")
            continue
        d = abs(float(a) - float(b))
        worst[unit] = max(worst[unit], d)
        if d > _GRAPH_CHECK_TOL[unit]:
            differ.append(f"{what}: {a:.6g} here, {b:.6g} in the graph")
    return {"agrees": not differ, "max_difference_m": worst["m"],
            "max_difference_s": worst["s"], "differences": differ}


def _write_report(out: Path, args, sol, disp, env, params_file: Path | None = None):
    """The HTML report of the run (figures of the compensated mission and dispersion).

    Its figures need the flights' full histories, which the graph's messages do not
    carry: the main job flies the compensated mission and its two references once more,
    with the graph simulator's settings (its ``rtol`` and ``descent_model`` in the
    params file), and checks the mission against the graph's compensated flight
    (:func:`graph_check`, in the report and on the console)."""
    try:
        from sounding_ros.report.html import render_report, write_run
    except ImportError:
        return None
    from sounding_ros.vehicle.rocket import load_rocket
    d = _msg_dict(disp)
    entries = {b["body"]: b for b in d.get("bodies") or ()} or {
        body: d[body] for body in ("sonde", "motor")}
    from sounding_ros.env.earth import geodetic_to_enu, site_frame
    from sounding_ros.planning.dispersion import UncertaintyModel
    dispersion = {"samples": d["samples"], "failed_samples": d["failed_samples"],
                  "seed": d["seed"], "wall_time_s": d["wall_time_s"],
                  "descent_model": d["descent_model"],
                  "failures_by_kind": dict(zip(d["failure_kinds"], d["failure_counts"])),
                  "samples_en": {}, "bodies": list(entries)}
    # the safety area the predictor measured P(outside) against (the shipped model's
    # unless the params file names another), in the launcher's ENU metres
    area = UncertaintyModel.default().safety_area
    if area is not None:
        if area.frame == "geodetic":
            site = env.site
            lat = [v[0] for v in area.vertices]
            lon = [v[1] for v in area.vertices]
            e, n, _ = geodetic_to_enu(site_frame(site.latitude_deg, site.longitude_deg,
                                                 site.altitude_m), lat, lon,
                                      site.altitude_m)
            dispersion["safety_polygon_en"] = [[float(a), float(b)] for a, b in zip(e, n)]
        else:
            dispersion["safety_polygon_en"] = [list(map(float, v)) for v in area.vertices]
        dispersion["safety_area_name"] = area.name
    for body, b in entries.items():
        cov = b["covariance_m2"]
        dispersion[body] = {
            "mean_east_m": b["mean"]["east_m"], "mean_north_m": b["mean"]["north_m"],
            "covariance_m2": [[cov[0], cov[1]], [cov[2], cov[3]]],
            "ellipses": b["ellipses"], "cep50_m": b["cep50_m"], "cep90_m": b["cep90_m"],
            "mean_lat_deg": b["mean"]["latitude_deg"],
            "mean_lon_deg": b["mean"]["longitude_deg"],
            "probability_outside_safety_area": b["probability_outside_safety_area"]}
        dispersion["samples_en"][body] = [[e, n] for e, n in zip(b["sample_east_m"],
                                                                  b["sample_north_m"])]
    from sounding_ros.planning.compensation import CompensationSettings, weighting_curve
    from sounding_ros.planning.flights import fly_run
    rocket = load_rocket(args.rocket)
    # the weighting curve of Figure 4 (from this machine's cache when it has it)
    curve = weighting_curve(rocket, env, CompensationSettings(
        target_q_pa=args.target_q_pa, target_altitude_m=args.target_altitude_m,
        nominal_azimuth_deg=args.azimuth_deg))
    from sounding_ros.sim.ascent import FlightOptions
    from sounding_ros.sim.mission import MissionOptions
    sim = _node_params(params_file, "trajectory_simulator") if params_file else {}
    options = MissionOptions(flight=FlightOptions(rtol=float(sim.get("rtol", 1e-7))),
                             descent_model=str(sim.get("descent_model", "point_mass")))
    source = f"{params_file}" if sim else "the simulator's defaults"
    if not sim:
        _say(f"report: no trajectory_simulator parameters in {params_file}: its flights "
             f"use the simulator's defaults (rtol {options.flight.rtol:g}, "
             f"{options.descent_model} descent)")
    flights = fly_run(rocket, env, elevation_deg=sol.elevation_deg,
                      azimuth_deg=sol.azimuth_deg,
                      nominal_elevation_deg=sol.nominal_elevation_deg,
                      nominal_azimuth_deg=sol.nominal_azimuth_deg,
                      target_q_pa=args.target_q_pa, options=options)
    check = graph_check(flights.mission.summary(), _msg_dict(sol.trajectory))
    if check["agrees"]:
        _say(f"report: its mission agrees with the graph's compensated flight (largest "
             f"difference {check['max_difference_m']:.3g} m, "
             f"{check['max_difference_s']:.3g} s)")
    else:
        _say("REPORT DIFFERS FROM THE GRAPH (another rocket file, Earth or params than "
             "the simulator's?): " + "; ".join(check["differences"]))
    run_dir = write_run(out, rocket=rocket, env=env, flights=flights, weighting=curve,
                        dispersion=dispersion, launch_solution=_msg_dict(sol),
                        extra={"graph_check": check,
                               "simulator_settings": {
                                   "rtol": options.flight.rtol,
                                   "descent_model": options.descent_model,
                                   "source": source}})
    return render_report(run_dir)
