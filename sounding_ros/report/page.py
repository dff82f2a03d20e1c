"""The mission report's page (``report.html``), rendered from a run folder's typed record
(``run_folder.read_run``): one self-contained file (figures embedded as base64 data URIs,
inline CSS, no script, no external resource); all text escaped."""

from __future__ import annotations

import base64
import dataclasses
import math
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

import numpy as np

from sounding_ros.files import write_text_atomic
from sounding_ros.report.figures import (
    closest_approach_index,
    draw_figures,
    draw_rehearsal_figures,
)
from sounding_ros.report.format import esc, fmt, g4, label_with_unit, num, pct_interval
from sounding_ros.report.records import (
    BodyStats,
    DispersionRecord,
    ForecastTable,
    IipTrace,
    Place,
    Proportion,
    RehearsalRecord,
    RunRecord,
    Scalar,
    Track,
)
from sounding_ros.report.run_folder import read_run

__all__ = ["render_report", "render_page", "CAPTIONS"]

_CSS = """
body{font-family:system-ui,-apple-system,'Segoe UI',Helvetica,Arial,sans-serif;
margin:0 auto;max-width:1240px;padding:16px 24px;color:#1c1c1c;background:#fff;
line-height:1.4}
h1{font-size:1.6em;margin:0.2em 0}h2{font-size:1.25em;margin-top:1.6em;
border-bottom:2px solid #1f5fbf;padding-bottom:2px}h3{font-size:1.05em}
p.meta{color:#555;margin:0.2em 0}
table{border-collapse:collapse;margin:0.6em 0;font-size:0.9em}
th,td{border:1px solid #c8c8c8;padding:3px 8px;text-align:right;vertical-align:top}
th{background:#eef2f9;font-weight:600}
td.l,th.l{text-align:left}
tr:nth-child(even) td{background:#fafafa}
.ok{color:#1a7f37;font-weight:600}.fail{color:#b42318;font-weight:600}
figure{margin:1.2em 0;padding:0;page-break-inside:avoid}
figure img{max-width:100%;height:auto;border:1px solid #ddd}
figcaption{font-size:0.9em;color:#333;margin-top:0.3em}
footer{margin-top:2em;font-size:0.8em;color:#666}
code{font-size:0.95em}
"""


def _table(headers: list[str], rows: list[list[Any]], left_cols: tuple[int, ...] = (0,),
           table_id: str | None = None) -> str:
    tid = f' id="{esc(table_id)}"' if table_id else ""

    def cls(i: int) -> str:
        return ' class="l"' if i in left_cols else ""
    head = "".join(f'<th{cls(i)} scope="col">{esc(h)}</th>' for i, h in enumerate(headers))
    body = []
    for r in rows:
        cells = "".join(f"<td{cls(i)}>{esc(c)}</td>" for i, c in enumerate(r))
        body.append(f"<tr>{cells}</tr>")
    return (f"<table{tid}><thead><tr>{head}</tr></thead><tbody>{''.join(body)}"
            "</tbody></table>")


def _miss(alt: float | None, target: float | None) -> str:
    return "n/a" if alt is None or target is None else f"{abs(alt - target):.2f}"


def _setting_rows(run: RunRecord) -> str:
    """The launcher settings: nominal in calm air and in the wind, preliminary and
    compensated, with their altitude at the target q and the miss."""
    ls, info = run.launch_solution, run.info
    target = ls.target_altitude_m
    calm_pt = (info.nominal_calm.target_q_point if info.nominal_calm is not None
               else None) or Place()
    before, after = ls.altitude_before_m, ls.altitude_after_m
    rows = [
        ["Nominal, calm air", fmt(ls.nominal_elevation_deg, ".4f"),
         fmt(ls.nominal_azimuth_deg, ".3f"), fmt(calm_pt.altitude_m, ",.1f"),
         _miss(calm_pt.altitude_m, target)],
        ["Nominal in this wind (uncompensated)", fmt(ls.nominal_elevation_deg, ".4f"),
         fmt(ls.nominal_azimuth_deg, ".3f"), fmt(before, ",.1f"), _miss(before, target)],
    ]
    if ls.preliminary is not None:
        rows.append(["Preliminary (wind weighting, eq 26)", fmt(ls.preliminary[0], ".4f"),
                     fmt(ls.preliminary[1], ".3f"), "n/a",
                     fmt(ls.preliminary_miss_m, ".2f")])
    rows.append(["Compensated (pattern search, eq 28)" if ls.compensated
                 else "Setting flown (no compensation data)",
                 fmt(ls.elevation_deg, ".4f"), fmt(ls.azimuth_deg, ".3f"),
                 fmt(after, ",.1f"),
                 fmt(ls.residual_m, ".2f") if ls.residual_given else _miss(after, target)])
    return _table(["Launcher setting", "Elevation (deg)", "Azimuth (deg)",
                   f"Altitude at q = {fmt(ls.target_q_pa, 'g')} Pa (m)", "|h - h0| (m)"],
                  rows, table_id="launch-setting")


def _launch_solution_html(run: RunRecord) -> str:
    ls = run.launch_solution
    conv = ls.converged
    kv: list[tuple[str, Scalar]] = [
        ("Objective", ls.objective),
        ("Target dynamic pressure (Pa)", fmt(ls.target_q_pa, "g")),
        ("Target altitude h0 (m)", fmt(ls.target_altitude_m, ",.1f")),
        ("Separation altitude before compensation (m)", fmt(ls.altitude_before_m, ",.1f")),
        ("Separation altitude after compensation (m)", fmt(ls.altitude_after_m, ",.1f")),
        ("Residual (m)", fmt(ls.residual_m, ".2f")),
        ("Ballistic wind, range (m/s)", fmt(ls.ballistic_wind_range_mps, "+.2f")),
        ("Ballistic wind, cross (m/s)", fmt(ls.ballistic_wind_cross_mps, "+.2f")),
        ("Ballistic wind, east (m/s)", fmt(ls.ballistic_wind_east_mps, "+.2f")),
        ("Ballistic wind, north (m/s)", fmt(ls.ballistic_wind_north_mps, "+.2f")),
        ("Pattern-search iterations (count)", ls.iterations),
        ("Simulations (count)", ls.simulations),
        ("Of which for the weighting factors (count)",
         f"{ls.weighting_simulations}" + (" (from the cache)" if ls.weighting_from_cache
                                          else "")),
    ] + [("More for this report's reference flights (count)", n)
         for n in ls.report_simulations] + [
        ("Compensation wall time (s)", fmt(ls.wall_time_s, ".2f")),
        ("Converged (yes/no)", "n/a" if conv is None else ("yes" if conv else "no")),
    ]
    for key, val in ls.others:
        kv.append((label_with_unit(key), fmt(val, ".6g") if num(val) is not None else val))
    if ls.message:
        kv.append(("Note", ls.message))
    return _setting_rows(run) + _table(["Quantity (unit)", "Value"], [list(r) for r in kv],
                                       table_id="launch-solution-details")


def _interp_point(data: Track | None, t: float | None) -> Place:
    """Where a track was at ``t`` (nothing known outside its times)."""
    if data is None or t is None or data.time_s.size == 0:
        return Place()
    ts = data.time_s
    # the files hold 9 significant digits: 0.1 ms at a landing hours after ignition
    tol = 1e-3
    if t < ts[0] - tol or t > ts[-1] + tol:
        return Place()
    t = min(max(t, float(ts[0])), float(ts[-1]))

    def at(col: np.ndarray | None) -> float | None:
        return float(np.interp(t, ts, col)) if col is not None and col.dtype.kind == "f" \
            else None
    return Place(None, at(data.altitude_m), at(data.east_m), at(data.north_m),
                 at(data.lat_deg), at(data.lon_deg))


#: an event of the table: name, body, time since ignition, where, details
_Event = tuple[str, str, "float | None", Place, str]


def _over(pos: Place, land: Place) -> Place:
    """``pos`` with the landing's known east, north, lat and lon over it."""
    def pick(a: float | None, b: float | None) -> float | None:
        return a if a is not None else b
    return Place(pos.time_s, pos.altitude_m, pick(land.east_m, pos.east_m),
                 pick(land.north_m, pos.north_m), pick(land.lat_deg, pos.lat_deg),
                 pick(land.lon_deg, pos.lon_deg))


def _at_altitude(pos: Place, altitude_m: float | None) -> Place:
    return pos if altitude_m is None else dataclasses.replace(pos, altitude_m=altitude_m)


def _rise_events(run: RunRecord, where) -> list[_Event]:
    """Rail exit, burnout and the q crossings."""
    m = run.mission
    t_sep = m.separation.time_s
    ev: list[_Event] = []
    t = m.rail_exit_time_s
    ev.append(("Rail exit", "rocket", t, where("rocket", t),
               f"v = {fmt(m.rail_exit_velocity_mps, '.2f')} m/s; sinking angle "
               f"{fmt(m.rail_exit_sinking_angle_deg, '.4f')} deg, rate "
               f"{fmt(m.rail_exit_sinking_rate_deg_s, '.3f')} deg/s"))
    if m.burnout_time_s is not None:
        t = m.burnout_time_s
        ev.append(("Burnout", "rocket", t, where("rocket", t),
                   f"v = {fmt(m.burnout_velocity_mps, ',.1f')} m/s; max Mach "
                   f"{fmt(m.max_mach, '.2f')}; max q "
                   f"{fmt(m.max_dynamic_pressure_pa, ',.0f')} Pa"))
    for cr in m.q_crossings:
        t = cr.time_s
        body = "rocket" if t_sep is None or (t is not None and t <= t_sep + 1e-9) \
            else "motor"
        ev.append((f"q = {fmt(cr.q_pa, 'g')} Pa (ascending)", body, t,
                   _at_altitude(where(body, t), cr.altitude_m),
                   "dynamic-pressure crossing on the way up"))
    return ev


def _apogee_events(run: RunRecord, where) -> list[_Event]:
    m = run.mission
    t, t_sep = m.apogee_time_s, m.separation.time_s
    if t is None:
        return []
    body = "rocket" if t_sep is None or t <= t_sep else "motor"
    return [("Apogee", body, t, _at_altitude(where(body, t), m.apogee_altitude_m),
             "vertical velocity zero")]


def _staging_events(run: RunRecord, where) -> list[_Event]:
    """Each lower stage's ignition, burnout and separation; an impact of the whole
    rocket (it never separated)."""
    m = run.mission
    ev: list[_Event] = []
    for st in m.staging:
        for what, t in (("ignition", st.ignition_time_s), ("burnout", st.burnout_time_s),
                        ("separation", st.separation_time_s)):
            if t is not None and not (what == "ignition" and t == 0.0):
                ev.append((f"{st.stage} {what}", "rocket", t, where("rocket", t),
                           "staging"))
    asc = run.ascent
    if m.separation.time_s is None and asc is not None and asc.time_s.size and \
            asc.phase is not None and asc.phase[-1] == "descent" and m.status != "ok":
        t = float(asc.time_s[-1])
        ev.append(("Rocket impact (unseparated)", "rocket", t, where("rocket", t),
                   "the whole rocket came down"))
    return ev


def _recovery_events(run: RunRecord, where) -> list[_Event]:
    """Separation, line stretch, closest approach and inflation (when it separated)."""
    m = run.mission
    sep, dep, inf = m.separation, m.deployment, m.inflation
    t_sep = sep.time_s
    if t_sep is None:
        return []
    ev: list[_Event] = []
    ev.append(("Separation", "rocket", t_sep, _at_altitude(where("rocket", t_sep),
                                                           sep.altitude_m),
               f"q = {fmt(sep.dynamic_pressure_pa, '.3f')} Pa (q_min "
               f"{fmt(sep.q_min_pa, '.3f')} Pa, eq 25: "
               f"{'satisfied' if sep.condition_ok else 'NOT satisfied'}); v = "
               f"{fmt(sep.velocity_mps, '.1f')} m/s; flight path "
               f"{fmt(sep.flight_path_deg, '.2f')} deg"))
    d_dep = dep.duration_s
    t_ls = None if d_dep is None else t_sep + d_dep
    ev.append(("Line stretch (end of deployment)", "sonde", t_ls, where("sonde", t_ls),
               f"deployment duration {fmt(d_dep, '.4f')} s; line-stretch velocity "
               f"{fmt(dep.line_stretch_velocity_mps, '.1f')} m/s"))
    md = dep.min_distance_m
    t_md = None
    if md is not None and run.distance is not None:
        i = closest_approach_index(run.distance.rocket_sonde_distance_m)
        if i is not None:
            t_md = t_sep + float(run.distance.time_since_separation_s[i])
    ev.append(("Closest rocket-sonde approach", "sonde", t_md, where("sonde", t_md),
               f"minimum distance {md:.4f} m" if md is not None
               else "distance increases progressively"))
    d_inf = inf.duration_s
    t_inf = None if t_ls is None or d_inf is None else t_ls + d_inf
    ev.append(("Canopy inflated", "sonde", t_inf, where("sonde", t_inf),
               f"inflation {fmt(d_inf, '.4f')} s; opening load "
               f"{fmt(inf.opening_load_n, ',.1f')} N"))
    return ev


def _landing_events(run: RunRecord, where) -> list[_Event]:
    """The sonde's and the motor's landings, then every other body's."""
    m = run.mission
    ev: list[_Event] = []
    for land, body, label in ((m.sonde_landing, "sonde", "Sonde landing"),
                              (m.motor_landing, "motor", "Motor landing")):
        t = land.time_s if land is not None else None
        if land is None or t is None:
            if body == "sonde" and m.separation.time_s is not None or body == "motor":
                ev.append((label, body, None, Place(), "did not land"))
            continue
        ev.append((label, body, t, _over(where(body, t), land),
                   f"after {t / 60.0:,.1f} min"))
    # the other bodies that land: a rocket recovered whole, each jettisoned stage
    for body, land in m.landings:
        if body in ("sonde", "motor", "rocket"):      # the rocket's is the motor's row
            continue
        t = land.time_s
        pos = Place(None, m.site.altitude_m if m.site is not None else None, land.east_m,
                    land.north_m, land.lat_deg, land.lon_deg)
        ev.append((f"{body} landing", body, t, pos, "did not land" if t is None
                   else f"after {t / 60.0:,.1f} min"))
    return ev


def _event_rows(run: RunRecord) -> list[list[str]]:
    """The mission's events in time order (the unknown times last); positions after
    separation interpolated in the body's track."""
    def where(body: str, t: float | None) -> Place:
        track = run.ascent if body == "rocket" else \
            run.sonde_track if body == "sonde" else run.motor_track
        return _interp_point(track, t)
    ev = (_rise_events(run, where) + _recovery_events(run, where)
          + _apogee_events(run, where) + _landing_events(run, where)
          + _staging_events(run, where))
    ev.sort(key=lambda e: (e[2] is None, e[2] if e[2] is not None else 0.0))
    return [[name, body, fmt(t, ".3f"), fmt(p.altitude_m, ",.1f"), fmt(p.east_m, ",.1f"),
             fmt(p.north_m, ",.1f"), fmt(p.lat_deg, ".6f"), fmt(p.lon_deg, ".6f"), detail]
            for name, body, t, p, detail in ev]


def _table1_html(run: RunRecord) -> str:
    m = run.mission
    sep, dep, inf = m.separation, m.deployment, m.inflation
    if sep.time_s is None:
        return ""
    val = sep.trigger_value
    cond = {"dynamic_pressure": f"Dynamic pressure {fmt(val, 'g')} Pa",
            "altitude": f"Altitude {fmt(val, ',.0f')} m", "time": f"Time {fmt(val, 'g')} s",
            "apogee": "Apogee"}.get(sep.trigger, sep.trigger)
    md = dep.min_distance_m
    row = [cond, fmt(sep.time_s, ".1f"), fmt(dep.duration_s, ".4f"),
           f"{md:.4f}" if md is not None else "Increases progressively",
           fmt(inf.duration_s, ".4f"), fmt(inf.opening_load_n, ",.1f")]
    return ("<h3>Deployment (as the paper's Table 1)</h3>"
            + _table(["Deployment condition", "Time (s)", "Deploy time (s)",
                      "Minimum distance (m)", "Inflation time (s)", "Opening load (N)"],
                     [row], table_id="table1"))


def _sigmas(st: BodyStats) -> tuple[float, float, float]:
    """Sigma east, sigma north (m) and their correlation, of the covariance (NaN where
    it gives none)."""
    c00, c01, c11 = st.covariance_m2
    try:
        se, sn = math.sqrt(c00), math.sqrt(c11)
    except ValueError:
        return math.nan, math.nan, math.nan
    return se, sn, c01 / (se * sn) if se > 0 and sn > 0 else math.nan


def _dispersion_run_rows(d: DispersionRecord) -> list[list[Any]]:
    kv: list[list[Any]] = [
        ["Samples (count)", d.samples],
        ["Samples that could not be flown (count)", d.failed_samples],
        ["Samples landed, in any descent mode (count)", d.landed_samples],
        ["Seed (-)", d.seed],
        ["Wall time (s)", fmt(d.wall_time_s, ".2f")],
        ["Descent model (-)", d.descent_model],
        ["Sample points in the file (count)", d.sample_points],
        ["Safety area (-)", d.safety_area_name or "none given"],
        ["Safety polygon vertices (count)", len(d.safety_polygon_en)]]
    for kind, n in d.failures_by_kind:
        kv.append([f"Could not be flown: {kind} (count)", n])
    for sm in d.sample_modes:
        kv.append([f"Landed in mode {sm.mode} (count)", sm.count])
        if sm.example:
            kv.append([f"Landed in mode {sm.mode}: an example (-)", sm.example])
    return kv


def _dispersion_html(run: RunRecord) -> str:
    d = run.dispersion
    if d is None:
        return ""
    parts = ["<section id=\"dispersion\"><h2>Landing dispersion</h2>",
             _table(["Quantity (unit)", "Value"], _dispersion_run_rows(d),
                    table_id="dispersion-run")]
    rows, erows = [], []
    for b in d.bodies:
        st = b.stats
        if st is None:
            continue
        se, sn, rho = _sigmas(st)
        p = st.probability_outside
        rows.append([b.body, fmt(st.mean_east_m, ",.1f"), fmt(st.mean_north_m, ",.1f"),
                     fmt(st.mean_lat_deg, ".6f"), fmt(st.mean_lon_deg, ".6f"),
                     fmt(se, ",.1f"), fmt(sn, ",.1f"), fmt(rho, "+.3f"),
                     fmt(st.cep50_m, ",.1f"), fmt(st.cep90_m, ",.1f"),
                     "n/a" if p is None else f"{100.0 * p:.2f}"])
        for el in st.ellipses:
            erows.append([b.body, fmt(el.sigma, "g"), fmt(el.semi_major_m, ",.1f"),
                          fmt(el.semi_minor_m, ",.1f"), fmt(el.azimuth_deg, ".2f")])
    parts.append(_table(["Body", "Mean east (m)", "Mean north (m)", "Mean latitude (deg)",
                         "Mean longitude (deg)", "Sigma east (m)", "Sigma north (m)",
                         "Correlation (-)", "CEP50 (m)", "CEP90 (m)",
                         "P(outside safety area) (%)"], rows, table_id="dispersion-stats"))
    if erows:
        parts.append(_table(["Body", "Ellipse (sigma)", "Semi-major axis (m)",
                             "Semi-minor axis (m)",
                             "Major axis azimuth (deg, clockwise from north)"],
                            erows, table_id="dispersion-ellipses"))
    mrows = _mode_rows(d)
    if mrows:
        parts.append("<h3>Landings by descent mode</h3><p>Every sample that was flown "
                     "landed, in the descent mode its flight gave it, and counts; the "
                     "intervals are exact (Clopper-Pearson) 95 % intervals. The worst case "
                     "counts the samples that could not be flown outside.</p>")
        parts.append(_table(["Body", "Descent mode", "Landed samples (count)",
                             "Outside safety area (count)", "P(outside) (%)",
                             "95 % interval, exact (%)"], mrows, left_cols=(0, 1),
                            table_id="dispersion-modes"))
    parts.append("</section>")
    return "".join(parts)


def _mode_rows(d: DispersionRecord) -> list[list[str]]:
    """Each body's landings: all modes, each mode, the worst case (counts, P(outside)
    and its exact interval; "n/a" without a safety area)."""
    rows = []
    for b in d.bodies:
        st = b.stats
        if st is None or not st.descent_modes and st.outside is None:
            continue
        out = st.outside

        def row(mode: str, n: Scalar, o: Proportion | None, body: str = b.body) -> list[str]:
            if o is None:
                return [body, mode, str(n), "n/a", "n/a", "n/a"]
            p = o.probability
            return [body, mode, str(o.samples), str(o.count),
                    "n/a" if p is None else f"{100.0 * p:.2f}", pct_interval(o.ci95)]
        rows.append(row("all modes", st.count, out))
        for mode, n in st.descent_modes:
            rows.append(row(mode, n, out.of_mode(mode) if out is not None else None))
        if out is not None and out.worst_case is not None:
            rows.append(row(f"worst case ({out.unflown_samples} not flown counted "
                            "outside)", "", out.worst_case))
    return rows


def _verdict_html(run: RunRecord) -> str:
    """The launch decision, first on the page: the verdict and every criterion."""
    head = '<section id="launch-decision"><h2>Launch decision</h2>'
    if run.verdict is None:
        return (head + '<p id="verdict">No launch verdict: this run folder holds none '
                "(it was written without the recovery predictor's decision). Nothing "
                "here clears a launch.</p></section>")
    v = run.verdict.verdict
    if v is None:
        return (head + f'<p class="fail" id="verdict">VERDICT: NO-GO — the run\'s '
                f"verdict.json is damaged ({esc(run.verdict.problem)})</p></section>")
    rows = []
    for r in v.reasons:
        state = "pass" if r.passed else ("UNRESOLVED" if not r.resolved else "FAIL")
        rows.append([r.name, state, g4(r.value), g4(r.limit), r.unit, r.detail])
    when = (datetime.fromtimestamp(v.stamp, timezone.utc).isoformat(timespec="seconds")
            if math.isfinite(v.stamp) else "n/a")
    return (head + f'<p class="{"ok" if v.go else "fail"}" id="verdict">VERDICT: '
            f"{esc(v.headline())}</p>"
            + _table(["Criterion", "Result (-)", "Value (in its unit)",
                      "Limit (in its unit)", "Unit (-)", "Detail (-)"], rows,
                     left_cols=(0, 1, 4, 5), table_id="verdict-criteria")
            + f'<p class="meta">Decided {esc(when)} on the setting elevation '
            f"{fmt(v.elevation_deg, '.4f')} deg, azimuth {fmt(v.azimuth_deg, '.3f')} deg; "
            f"criteria from {esc(v.criteria_file or 'n/a')}. A P(outside) is judged on "
            "the upper end of its exact 95 % interval; one whose interval straddles its "
            "limit is unresolved (NO-GO until more samples decide it).</p></section>")


#: each figure's caption, with the run's {elev}ation, {tq} (target q) and {wind}
CAPTIONS = {
    "fig04_weighting.png": "Weighting factors of the range and cross wind against the "
    "altitude of the layer top (eq 27): the share of the whole-profile effect on the "
    "velocity's direction at q = {tq} Pa of a constant wind up to that layer. "
    "Corresponds to the paper's Figure 4.",
    "fig07_rail.png": "Sinking angle and sinking rate on the launch rail at "
    "{elev} deg elevation (eqs 1-2), until the aft button leaves the rail. "
    "Corresponds to the paper's Figure 7.",
    "fig08_ascent.png": "Trajectory of the ascent (altitude against downrange) and "
    "dynamic pressure against altitude, with the q crossings and the separation "
    "point. Corresponds to the paper's Figure 8.",
    "fig09_distance.png": "Distance between the spent rocket and the sonde after "
    "separation: it grows with the separation velocity, falls as the sonde catches "
    "up, and grows again once the canopy opens; the minimum is marked. Corresponds to "
    "the paper's Figure 9.",
    "fig10_compensation.png": "Wind-affected (nominal setting in the wind), "
    "compensated and calm-air trajectories with the target altitude and the points "
    "where q falls to {tq} Pa; the wind profile ({wind}) beside them. Corresponds "
    "to the paper's Figures 10-12 (wind profiles A, B and C).",
    "fig13_landing_map.png": "Landing dispersion: sample points (each sample's "
    "marker says its descent mode: circle nominal, square canopy not filled, diamond "
    "parachute not deployed, down-triangle separation not reached), 1/2/3-sigma "
    "ellipses and means of every body over all its landings, the safety area and "
    "the launcher, in WGS-84 latitude and longitude. Not in the paper.",
    "fig14_rehearsal_iip_map.png": "The rehearsal's instantaneous impact points as the "
    "flight_tracker published them (marker by method: triangle the vacuum IIP, circle "
    "the IIP with drag; colour the time since lift-off), over the range's safety area "
    "(green) and destruct lines (red, dashed), with every alarm (red cross), the "
    "launcher and the true impact (star); right: a zoom on the IIP from burnout + 5 s. "
    "WGS-84 latitude and longitude. Not in the paper.",
    "fig15_rehearsal_iip_miss.png": "The geodesic distance from each IIP to the true "
    "impact of the tracked body against time since lift-off (left, with the tracker's "
    "sigma_major) and as a share of the IIP's range (right, with 1 %); burnout and "
    "burnout + 5 s dashed and dotted, each alarm a red tick at the top. Not in the paper.",
    "fig16_rehearsal_landings.png": "The flight_tracker's landing forecasts against the "
    "true landings: each body's forecast miss against time (filled: flown from the "
    "tracked state, ok; open: held, the last whole-vehicle forecast; a cross at the "
    "foot: failed), and per body the forecast landing points and the true landing "
    "(star). Not in the paper.",
}


# -- the rehearsal ---------------------------------------------------------------------

def _iip_miss(iip: IipTrace, i: int | None) -> str:
    """The miss of IIP row ``i``: metres, the share of its range, its time and sigma."""
    if i is None:
        return "n/a (no IIP with a range there)"
    miss, rng = iip.miss_m[i], iip.range_m[i]
    share = f", {100.0 * miss / rng:.2f} % of the IIP's range {rng:,.0f} m" \
        if math.isfinite(miss) and rng > 0 else ""
    return (f"{fmt(miss, ',.1f')} at {fmt(iip.time_s[i], '.1f')} s{share} (sigma_major "
            f"{fmt(iip.sigma_major_m[i], ',.1f')} m, {iip.method[i]})")


def _rehearsal_rows(run: RunRecord, reh: RehearsalRecord) -> list[list[Any]]:
    """The rehearsal's summary: the IIPs, the alarms, the true impact and the miss at
    burnout + 5 s and at the end (as the main job prints them)."""
    rows: list[list[Any]] = []
    truth = reh.true_impact
    rows.append(["True impact (deg N, deg E, s since lift-off)",
                 "not known (the folder has no truth.csv)" if truth is None else
                 f"the {truth.body}: {truth.latitude_deg:.6f}, {truth.longitude_deg:.6f} "
                 f"at {truth.time_s:,.1f} s"])
    iip = reh.iip
    if iip is not None:
        has = np.isfinite(iip.latitude_deg) & np.isfinite(iip.longitude_deg)
        t_b = run.mission.burnout_time_s
        last = iip.time_s.size - 1 if iip.time_s.size else None
        rows += [["IIPs published (count)", iip.time_s.size],
                 ["IIPs with a position (count)", int(has.sum())],
                 ["Alarms (count)", iip.alarms.size],
                 ["IIPs without a range-safety status (count)",
                  int(np.isnan(iip.alarm).sum())],
                 ["Burnout (s since lift-off, the mission's)", fmt(t_b, ".2f")],
                 ["Miss at burnout + 5 s (m)", "n/a (burnout not known)" if t_b is None
                  else _iip_miss(iip, iip.first_at(t_b + 5.0))],
                 ["Miss at the end (m)", _iip_miss(iip, last)]]
    rows += [["Range file (-)", reh.range_source or "n/a"],
             ["Alarm lead time of the range file (s)", fmt(reh.alarm_lead_time_s, "g")]]
    return rows


def _forecast_rows(fc: ForecastTable, reh: RehearsalRecord) -> list[list[str]]:
    """Per body: its forecasts, the first and the last one's miss of the true landing."""
    rows = []
    for body in fc.bodies:
        mine = fc.body == body
        with_miss = np.flatnonzero(mine & np.isfinite(fc.miss_m))
        first = int(with_miss[0]) if with_miss.size else None
        last = int(with_miss[-1]) if with_miss.size else None
        truth = reh.true_landing(body)

        def at(i: int | None, col: np.ndarray, spec: str) -> str:
            return "n/a" if i is None else fmt(col[i], spec)
        rows.append([body, str(int(mine.sum())),
                     str(int((mine & (fc.status == "held")).sum())),
                     str(int((mine & (fc.status == "failed")).sum())),
                     at(first, fc.time_s, ".1f"), at(first, fc.miss_m, ",.1f"),
                     at(last, fc.time_s, ".1f"), at(last, fc.miss_m, ",.1f"),
                     "n/a" if last is None else str(fc.status[last]),
                     "n/a" if truth is None else f"{truth.latitude_deg:.6f}",
                     "n/a" if truth is None else f"{truth.longitude_deg:.6f}",
                     "n/a" if truth is None else f"{truth.time_s:,.1f}"])
    return rows


def _alarm_html(iip: IipTrace) -> str:
    """Every alarm of the IIP trace, in time order: its time, the IIP's status, where it
    stood and its miss (and the alarm's reason where rehearsal.csv has one)."""
    idx = iip.alarms
    if not idx.size:
        return '<p id="rehearsal-no-alarm">No alarm: every IIP with a range-safety ' \
            "status stood inside the limit lines, none crossing within the lead time.</p>"
    heads = ["Time since lift-off (s)", "IIP status (-)", "Method (-)",
             "Inside safety area (yes/no)", "IIP latitude (deg)", "IIP longitude (deg)",
             "Miss of the true impact (m)"]
    rows = []
    for i in idx:
        inside = iip.inside[i]
        rows.append([fmt(iip.time_s[i], ".3f"), iip.status[i], iip.method[i],
                     "n/a" if math.isnan(inside) else ("yes" if inside else "no"),
                     fmt(iip.latitude_deg[i], ".6f"), fmt(iip.longitude_deg[i], ".6f"),
                     fmt(iip.miss_m[i], ",.1f")]
                    + ([iip.reason[i]] if iip.reason is not None else []))
    note = "" if iip.reason is not None else (
        '<p class="meta">rehearsal.csv carries no alarm reason: each alarm is listed '
        "with its IIP's status (the reason is in the recording's tracking/range_safety)."
        "</p>")
    return (f"<h3>Every alarm ({idx.size})</h3>" + note
            + _table(heads + (["Reason (-)"] if iip.reason is not None else []), rows,
                     left_cols=(1, 2, 3, 7), table_id="rehearsal-alarms"))


def _rehearsal_html(run: RunRecord, reh: RehearsalRecord) -> str:
    """The rehearsal's section, up to its figures (the caller closes it): what it is,
    its summary, each body's forecast and every alarm."""
    parts = ['<section id="rehearsal"><h2>Rehearsal</h2>',
             "<p>The main job's rehearsal (<code>sounding mission --rehearse</code>, "
             "docs/rehearsal.md): the tracking_simulator flew one dispersion draw of the "
             "launch solution as the true flight and published what a GNSS receiver saw "
             "of it; the flight_tracker tracked it without knowing the draw. Here are its "
             "instantaneous impact points (IIP) against the true impact, its range-safety "
             "alarms and its landing forecasts against the true landings.</p>"]
    parts += [f'<p class="fail" id="rehearsal-note-{i}">{esc(n)}</p>'
              for i, n in enumerate(reh.notes)]
    parts.append(_table(["Quantity (unit)", "Value"], _rehearsal_rows(run, reh),
                        table_id="rehearsal-summary"))
    if reh.forecasts is not None:
        parts.append("<h3>Landing forecasts</h3>" + _table(
            ["Body", "Forecasts (count)", "Held (count)", "Failed (count)",
             "First forecast (s)", "First miss (m)", "Last forecast (s)", "Last miss (m)",
             "Last status (-)", "True latitude (deg)", "True longitude (deg)",
             "True landing time (s)"], _forecast_rows(reh.forecasts, reh),
            left_cols=(0, 8), table_id="rehearsal-forecasts"))
    if reh.iip is not None:
        parts.append(_alarm_html(reh.iip))
    return "".join(parts)


def _caption(name: str, run: RunRecord) -> str:
    wind = run.info.wind_provenance
    return CAPTIONS.get(name, "").format(
        elev=fmt(run.mission.elevation_deg, ".3f"), tq=fmt(run.info.target_q_pa, "g"),
        wind="the run's wind" if wind is None else wind)


def _source_html(run: RunRecord) -> str:
    """Where the report's flights come from (the graph's run folders say which solution
    and simulator; a folder written from flights flown in-process says nothing)."""
    src = run.mission.source
    if src is None:
        return ""

    def thinned(parts: list[str]) -> str:
        return (" (thinned to the simulator's max_history_points: " + ", ".join(parts)
                + ")") if parts else ""
    recs = "; ".join(
        f"{esc(f.flight)}: simulator {esc(f.rocket_id)}, wind {esc(f.wind_id)}"
        + thinned([f"{esc(t)} {kept} of {flown} rows" for t, kept, flown in f.thinned])
        for f in src.flights)
    gaps = "".join(f'<p class="fail" id="recording-note-{i}">The recording says: '
                   f"{esc(n)}</p>" for i, n in enumerate(src.recording_notes))
    return (f'<p class="meta" id="source">Every figure and table is drawn from '
            f"{esc(src.what)}, as the trajectory simulator flew it "
            f"(nothing was flown again for this report): {recs}.</p>" + gaps)


def _header(run: RunRecord, title: str) -> list[str]:
    m, info = run.mission, run.info
    wind = info.wind_provenance if info.wind_provenance is not None else "n/a"
    site = info.site or m.site
    name = (site.name if site is not None else "") or "unnamed"
    return ["<!DOCTYPE html>", '<html lang="en"><head><meta charset="utf-8">',
            '<meta name="viewport" content="width=device-width, initial-scale=1">',
            f"<title>{esc(title)}</title><style>{_CSS}</style></head><body>",
            f"<header><h1>{esc(title)}</h1>",
            f'<p class="meta">Rocket <b>{esc(m.rocket if m.rocket is not None else "n/a")}'
            f'</b>; wind <b>{esc(wind)}</b>; launch site {esc(name)} '
            f'({fmt(site.lat_deg if site else None, ".5f")} deg, '
            f'{fmt(site.lon_deg if site else None, ".5f")} deg, '
            f'{fmt(site.altitude_m if site else None, ",.0f")} m); Earth model '
            f'{esc(m.earth_model if m.earth_model is not None else "n/a")}; descent model '
            f'{esc(m.descent_model if m.descent_model is not None else "n/a")}; run written '
            f'{esc(info.created_utc)}.</p></header>']


def _figure_html(i: int, entry: tuple[str, str, str], figdir: Path, run: RunRecord) -> str:
    """Figure ``i`` (a FIGURES or REHEARSAL_FIGURES entry, read from ``figdir``), embedded."""
    name, paper_fig, short = entry
    data = base64.b64encode((figdir / name).read_bytes()).decode("ascii")
    return (f'<figure id="{esc(name.removesuffix(".png"))}">'
            f'<img src="data:image/png;base64,{data}" alt="{esc(short)}">'
            f"<figcaption><b>Figure {i}. {esc(short)}</b> (paper: "
            f"{esc(paper_fig)}). {esc(_caption(name, run))}</figcaption></figure>")


def render_page(run: RunRecord, drawn: list[tuple[str, str, str]], figdir: Path,
                title: str | None = None,
                rehearsal_drawn: list[tuple[str, str, str]] | None = None) -> str:
    """The page of a run: the figures ``drawn`` (FIGURES' entries, read from ``figdir``)
    embedded, every table of the run; ``title`` (default: the rocket and the wind);
    ``rehearsal_drawn``: the REHEARSAL_FIGURES drawn, shown in the rehearsal's section
    (there when the run holds a rehearsal)."""
    m, info = run.mission, run.info
    wind = info.wind_provenance if info.wind_provenance is not None else "n/a"
    title = title or f"Mission report: {m.rocket if m.rocket is not None else 'rocket'} " \
        f"in {wind}"
    status = ('<p><span class="ok">Mission status: ok</span></p>'
              if m.status == "ok" and not m.failure_reason else
              f'<p><span class="fail">Mission status: '
              f'{esc(m.status if m.status is not None else "?")}'
              f'</span> {esc(m.failure_reason)}</p>')
    out = _header(run, title) + [
        _verdict_html(run), status, _source_html(run),
        '<section id="launch-solution"><h2>Launch solution</h2>',
        _launch_solution_html(run), "</section>",
        f'<section id="events"><h2>Events of the mission (launcher at '
        f'{fmt(m.elevation_deg, ".4f")} deg elevation, '
        f'{fmt(m.azimuth_deg, ".3f")} deg azimuth)</h2>',
        _table(["Event", "Body", "Time since ignition (s)", "Altitude above MSL (m)",
                "East (m)", "North (m)", "Latitude (deg)", "Longitude (deg)",
                "Details (units as stated)"], _event_rows(run), left_cols=(0, 1, 8),
               table_id="event-table"),
        _table1_html(run), "</section>",
        _dispersion_html(run),
        '<section id="figures"><h2>Figures</h2>']
    out += [_figure_html(i, entry, figdir, run) for i, entry in enumerate(drawn, 1)]
    if not drawn:
        out.append("<p>No figure: the run folder holds none of their data.</p>")
    files = ", ".join(f"<code>{esc(f)}</code>" for f in run.files)
    out.append("</section>")
    if run.rehearsal is not None:
        out.append(_rehearsal_html(run, run.rehearsal))
        out += [_figure_html(i, entry, figdir, run) for i, entry in
                enumerate(rehearsal_drawn or [], len(drawn) + 1)]
        out.append("</section>")
    out.append(f"<footer>Run folder files: {files}. Written by sounding_ros "
               f"{esc(info.sounding_ros_version)} (sounding_ros.report.html); "
               "paper: Peng et al., a high-precision dynamic model of a sounding rocket "
               "and rapid wind compensation method research.</footer>")
    out.append("</body></html>\n")
    return "\n".join(out)


def render_report(run_dir: str | Path, *, title: str | None = None) -> Path:
    """Draw the figures of a run folder and write its ``report.html``; returns its path.

    Reads only the files ``run_folder.write_run`` writes and the rehearsal's of
    ``sounding mission --rehearse`` (``read_run``); each figure is drawn only when its
    data exist (a figure left from an earlier rendering whose data are gone is removed).
    """
    run = read_run(run_dir)
    figdir = run.dir / "figures"
    drawn = draw_figures(run, figdir)
    rehearsal = draw_rehearsal_figures(run, figdir)
    out = run.dir / "report.html"
    write_text_atomic(out, render_page(run, drawn, figdir, title, rehearsal))
    return out
