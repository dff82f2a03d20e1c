"""The figures of a run (the paper's Figures 4, 7-12 and a landing map), drawn from a
run folder's typed record (``run_folder.read_run``): matplotlib's Agg canvas, no pyplot,
no global state; matplotlib is imported only when a figure is drawn."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from sounding_ros.env.earth import site_frame
from sounding_ros.files import atomic_output
from sounding_ros.planning.geometry import ground_geodetic
from sounding_ros.report.format import fmt
from sounding_ros.report.records import FlightInfo, RunRecord, Track

__all__ = ["FIGURES", "DRAWERS", "draw_figures", "landing_map_figure", "ellipse_ring",
           "body_colour", "closest_approach_index", "REHEARSAL_FIGURES",
           "REHEARSAL_DRAWERS", "draw_rehearsal_figures"]

#: (file name in figures/, the paper's figure it corresponds to, short title)
FIGURES = (
    ("fig04_weighting.png", "Figure 4", "Weighting factors against altitude"),
    ("fig07_rail.png", "Figure 7", "Sinking angle and sinking rate on the launch rail"),
    ("fig08_ascent.png", "Figure 8", "Trajectory and dynamic pressure of the ascent"),
    ("fig09_distance.png", "Figure 9", "Rocket-sonde distance after separation"),
    ("fig10_compensation.png", "Figures 10-12", "Wind-affected, compensated and calm "
                                               "trajectories"),
    ("fig13_landing_map.png", "none (an addition)", "Landing dispersion map"),
)

_DPI = 110
_COLOURS = {"compensated": "#1f5fbf", "uncompensated": "#d0362b", "calm": "#555555",
            "sonde": "#e07b00", "motor": "#6a3d9a", "safety": "#2a9d3a"}
#: the colours of bodies beyond the sonde and the motor (a rocket recovered whole, each
#: jettisoned stage), in turn
_MORE_COLOURS = ("#1f77b4", "#8c564b", "#17becf", "#e377c2")
#: the marker of each descent mode on the landing map (another mode: "P")
_MODE_MARKERS = {"nominal": "o", "canopy_not_filled": "s", "parachute_not_deployed": "D",
                 "separation_not_reached": "v"}


def _figure(width_in: float, height_in: float):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    fig = Figure(figsize=(width_in, height_in), dpi=_DPI, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def _save(fig, path: Path) -> None:
    with atomic_output(path, "wb") as fh:
        fig.savefig(fh, format="png", dpi=_DPI)


def _downrange_km(t: Track) -> np.ndarray:
    return np.hypot(t.east_m, t.north_m) / 1000.0


def body_colour(body: str, bodies: list[str]) -> str:
    """The colour a body is drawn in (the sonde's, the motor's, then the others' in turn)."""
    if body in ("sonde", "motor"):
        return _COLOURS[body]
    extra = [b for b in bodies if b not in ("sonde", "motor")]
    return _MORE_COLOURS[extra.index(body) % len(_MORE_COLOURS)] if body in extra else \
        _MORE_COLOURS[0]


def _fig_rail(run: RunRecord, path: Path) -> bool:
    rail = run.rail
    if rail is None or rail.time_s.size < 2:
        return False
    fig = _figure(9.0, 5.2)
    ax1, ax2 = fig.subplots(2, 1, sharex=True)
    t = rail.time_s
    ax1.plot(t, rail.sinking_angle_deg, color=_COLOURS["compensated"])
    ax2.plot(t, rail.sinking_rate_deg_s, color=_COLOURS["uncompensated"])
    ax1.set_ylabel("sinking angle (deg)")
    ax2.set_ylabel("sinking rate (deg/s)")
    ax2.set_xlabel("time since ignition (s)")
    for ax in (ax1, ax2):
        ax.grid(True, alpha=0.3)
        for x, label, ls in ((run.info.rail_front_exit_time_s, "front button leaves", ":"),
                             (run.info.rail_exit_time_s, "aft button leaves (rail exit)",
                              "--")):
            if x is not None:
                ax.axvline(x, color="k", ls=ls, lw=0.9, label=label)
    ax1.legend(loc="upper left", fontsize=8)
    ax1.set_title(f"Motion on the launch rail (elevation {fmt(run.info.elevation_deg, '.3f')} "
                  f"deg): exit angle {fmt(rail.sinking_angle_deg[-1], '.4f')} deg, rate "
                  f"{fmt(rail.sinking_rate_deg_s[-1], '.3f')} deg/s", fontsize=10)
    _save(fig, path)
    return True


def _after_separation_until_apogee(track: Track | None, t_sep: float | None,
                                   t_apo: float | None) -> Track | None:
    if track is None or t_sep is None:
        return None
    t = track.time_s
    keep = t >= t_sep
    if t_apo is not None:
        keep &= t <= t_apo + 1e-9
    if not np.any(keep):
        return None
    return track.rows(keep)


def _stage_inset(ax, x: np.ndarray, h: np.ndarray, falls: list) -> None:
    """A zoomed inset of the jettisoned stages' falls (and the ascent near them) when
    they are too small to see at the scale of the whole flight."""
    fx = np.concatenate([f[0] for f in falls])
    fh = np.concatenate([f[1] for f in falls])
    span = max(float(np.ptp(fx)), float(np.ptp(fh)), 1e-3)
    if span > 0.1 * max(float(np.nanmax(x)), float(np.nanmax(h)), 1e-3):
        return
    pad = 0.15 * span
    x0, x1 = float(np.min(fx)) - pad, float(np.max(fx)) + pad
    h0, h1 = float(np.min(fh)) - pad, float(np.max(fh)) + pad
    ins = ax.inset_axes([0.33, 0.26, 0.3, 0.32])
    near = (x >= x0) & (x <= x1) & (h <= h1)
    ins.plot(x[near], h[near], color=_COLOURS["compensated"], lw=1.2)
    for fxs, fhs, col, _ in falls:
        ins.plot(fxs, fhs, color=col, ls="-.", lw=1.4)
    ins.set_xlim(x0, x1)
    ins.set_ylim(h0, h1)
    ins.set_title("jettisoned stages (zoomed, km)", fontsize=7)
    ins.tick_params(labelsize=6)
    ins.grid(True, alpha=0.3)


def _ascent_paths(run: RunRecord, ax1, ax2, asc: Track, x: np.ndarray,
                  h: np.ndarray) -> None:
    """Figure 8's paths: the ascent (its powered phase), the spent motor to apogee and
    each jettisoned stage's fall."""
    m = run.mission
    motor = _after_separation_until_apogee(run.motor_track, m.separation.time_s,
                                           m.apogee_time_s)
    c = _COLOURS["compensated"]
    powered = asc.phase == "powered" if asc.phase is not None else \
        np.zeros(asc.time_s.size, bool)
    ax1.plot(x, h, color=c, lw=1.6, label="rocket (6-DoF) to separation")
    if np.any(powered):
        ax1.plot(x[powered], h[powered], color="#f2a900", lw=3.0, label="powered flight")
    if motor is not None:
        ax1.plot(_downrange_km(motor), motor.altitude_m / 1000.0, color=c, ls="--",
                 lw=1.2, label="spent motor after separation")
    ax2.plot(asc.dynamic_pressure_pa, h, color=c, lw=1.6, label="rocket to separation")
    if motor is not None:
        ax2.plot(motor.dynamic_pressure_pa, motor.altitude_m / 1000.0, color=c,
                 ls="--", lw=1.2, label="spent motor to apogee")
    stages = [stage for stage, _ in run.info.stage_tracks]
    falls = []
    for stage, fall in run.stage_falls:
        if fall is None or fall.time_s.size < 2:
            continue
        falls.append((_downrange_km(fall), fall.altitude_m / 1000.0,
                      body_colour(stage, ["sonde", "motor", *stages]), stage))
        ax1.plot(*falls[-1][:2], color=falls[-1][2], ls="-.", lw=1.6,
                 label=f"{stage} (jettisoned) to the ground")
    if falls:
        _stage_inset(ax1, x, h, falls)


def _ascent_events(run: RunRecord, ax1, ax2, asc: Track, x: np.ndarray,
                   h: np.ndarray) -> None:
    """Figure 8's marks: the separation, q_min, the q crossings and the apogee."""
    m = run.mission
    sep = m.separation
    if sep.time_s is not None:
        xs = float(np.interp(sep.time_s, asc.time_s, x))
        hs = float(np.interp(sep.time_s, asc.time_s, h))
        qs = sep.dynamic_pressure_pa
        ax1.plot([xs], [hs], "o", color=_COLOURS["uncompensated"], ms=7,
                 label=f"separation: {hs:.3f} km")
        if qs is not None:
            ax2.plot([qs], [hs], "o", color=_COLOURS["uncompensated"], ms=7,
                     label=f"separation: q = {qs:.2f} Pa at {hs:.3f} km")
        if sep.q_min_pa is not None:
            ax2.axvline(sep.q_min_pa, color=_COLOURS["safety"], ls=":", lw=1.0,
                        label=f"q_min = {sep.q_min_pa:.2f} Pa (eq 25)")
    for cr in m.q_crossings:
        qv, hv = cr.q_pa, cr.altitude_m
        if qv is None or hv is None:
            continue
        ax2.plot([qv], [hv / 1000.0], "s", color="k", ms=4)
        ax2.annotate(f"{qv:g} Pa: {hv / 1000.0:.2f} km", (qv, hv / 1000.0),
                     textcoords="offset points", xytext=(8, -3), fontsize=8)
    ha = m.apogee_altitude_m
    if ha is not None:
        ax1.axhline(ha / 1000.0, color="0.6", lw=0.8, ls=":")
        ax1.annotate(f"apogee {ha / 1000.0:.2f} km", (0.02, ha / 1000.0),
                     xycoords=("axes fraction", "data"), textcoords="offset points",
                     xytext=(0, 3), fontsize=8)


def _fig_ascent(run: RunRecord, path: Path) -> bool:
    asc = run.ascent
    if asc is None or asc.time_s.size < 2:
        return False
    fig = _figure(11.0, 5.0)
    ax1, ax2 = fig.subplots(1, 2)
    x, h = _downrange_km(asc), asc.altitude_m / 1000.0
    _ascent_paths(run, ax1, ax2, asc, x, h)
    _ascent_events(run, ax1, ax2, asc, x, h)
    ax1.set_xlabel("downrange: horizontal distance from the launcher (km)")
    ax1.set_ylabel("altitude above MSL (km)")
    ax1.set_title("Trajectory of the ascent", fontsize=10)
    ax2.set_xscale("log")
    q = asc.dynamic_pressure_pa
    assert q is not None
    qpos = q[q > 0]
    lo = min(1.0, float(np.min(qpos)) if qpos.size else 1.0)
    ax2.set_xlim(max(lo * 0.5, 1e-2), float(np.nanmax(q)) * 2.0 if q.size else 1e6)
    ax2.set_xlabel("dynamic pressure (Pa, log scale)")
    ax2.set_ylabel("altitude above MSL (km)")
    ax2.set_title("Dynamic pressure against altitude", fontsize=10)
    for ax in (ax1, ax2):
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8, loc="lower right" if ax is ax1 else "upper right")
    _save(fig, path)
    return True


def _fig_distance(run: RunRecord, path: Path) -> bool:
    d = run.distance
    if d is None or d.time_since_separation_s.size < 2:
        return False
    t, dist = d.time_since_separation_s, d.rocket_sonde_distance_m
    t_ls = run.mission.deployment.duration_s
    d_inf = run.mission.inflation.duration_s
    t_inf = None if t_ls is None or d_inf is None else t_ls + d_inf
    i_min = closest_approach_index(dist)
    fig = _figure(11.0, 4.6)
    ax1, ax2 = fig.subplots(1, 2)
    t_zoom = float(t[-1])
    if i_min is not None:
        t_zoom = min(t_zoom, max(2.0 * float(t[i_min]), float(t[i_min]) + 2.0))
    elif t_inf is not None:
        t_zoom = min(t_zoom, 2.0 * t_inf + 2.0)
    z = t <= t_zoom
    for ax, sel, log in ((ax1, z, False), (ax2, np.ones_like(z), True)):
        ax.plot(t[sel], dist[sel], color=_COLOURS["compensated"], lw=1.5,
                label="rocket-sonde distance")
        if t_ls is not None:
            ax.axvline(t_ls, color="k", ls="--", lw=0.9,
                       label=f"line stretch (deployment {t_ls:.3f} s)")
        if t_inf is not None:
            ax.axvline(t_inf, color=_COLOURS["safety"], ls=":", lw=1.0,
                       label=f"canopy inflated ({t_inf:.3f} s)")
        if i_min is not None:
            ax.plot([t[i_min]], [dist[i_min]], "o", color=_COLOURS["uncompensated"],
                    ms=7, label=f"minimum {dist[i_min]:.3f} m at {t[i_min]:.3f} s")
        if log:
            ax.set_yscale("log")
            pos = dist[dist > 0]
            if pos.size:
                ax.set_ylim(max(float(np.min(pos)) * 0.5, 1e-3), float(np.max(pos)) * 2)
        ax.set_xlabel("time since separation (s)")
        ax.set_ylabel("distance (m" + (", log scale)" if log else ")"))
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8, loc="upper left")
    ax1.set_title("Deployment and inflation", fontsize=10)
    ax2.set_title("The whole close-approach window", fontsize=10)
    _save(fig, path)
    return True


def closest_approach_index(dist: np.ndarray) -> int | None:
    """Index of the closest approach once the bodies first moved apart (as recovery)."""
    if dist.size < 3:
        return None
    falling = np.where(np.diff(dist) < 0)[0]
    if falling.size == 0:
        return None
    i0 = int(falling[0])
    return i0 + int(np.argmin(dist[i0:]))


def _fig_weighting(run: RunRecord, path: Path) -> bool:
    w = run.weighting
    if w is None:
        return False
    alt = w.altitude_m
    site_alt = run.info.site.altitude_m if run.info.site is not None else None
    tgt = run.info.target_altitude_m
    fig = _figure(11.0, 5.2)
    ax1, ax2 = fig.subplots(1, 2)
    for vals, label, col in ((w.factor_range, "range (along the launch azimuth)",
                              _COLOURS["compensated"]),
                             (w.factor_cross, "cross (to the right of it)",
                              _COLOURS["uncompensated"])):
        if vals is None:
            continue
        p, a = vals, alt
        if site_alt is not None:
            ax2.plot(p, (alt - site_alt) / 1000.0, "o-", ms=3.5, color=col, label=label)
            p, a = np.concatenate([[0.0], p]), np.concatenate([[site_alt], alt])
        ax1.plot(p, a / 1000.0, "o-", ms=3.5, color=col, label=label)
    if tgt is not None:
        ax1.axhline(tgt / 1000.0, color="k", ls="--", lw=0.9,
                    label=f"target altitude {tgt / 1000.0:.1f} km")
        if site_alt is not None:
            ax2.axhline((tgt - site_alt) / 1000.0, color="k", ls="--", lw=0.9)
    for ax in (ax1, ax2):
        ax.axvline(1.0, color="0.6", lw=0.8)
        ax.axvline(0.0, color="0.6", lw=0.8)
        ax.set_xlabel("weighting factor p_i (-)")
        ax.grid(True, alpha=0.3)
    ax1.set_ylabel("top of layer i, altitude above MSL (km)")
    sims = w.simulations
    ax1.set_title("Weighting factor against altitude (eq 27)"
                  + (f", {sims} simulations" if sims is not None else ""), fontsize=10)
    ax1.legend(fontsize=8, loc="upper left")
    if site_alt is not None:
        ax2.set_yscale("log")
        ax2.set_ylabel("top of layer i, height above the launcher (km, log scale)")
        ax2.set_title("The same, height on a log scale", fontsize=10)
    else:
        ax2.set_visible(False)
    _save(fig, path)
    return True


def _compensation_curves(run: RunRecord, ax1, ax2) -> list[tuple[float, float]]:
    """Figures 10-12's trajectories and their target-q points; returns those points."""
    info, m = run.info, run.mission
    motor = _after_separation_until_apogee(run.motor_track, m.separation.time_s,
                                           m.apogee_time_s)
    curves: list[tuple[str, Track, Track | None, FlightInfo | None, str, str, str]] = []
    if run.nominal_calm is not None:
        curves.append(("nominal_calm", run.nominal_calm, None, info.nominal_calm,
                       _COLOURS["calm"], ":", "nominal setting, calm air"))
    if run.uncompensated is not None:
        curves.append(("uncompensated", run.uncompensated, None, info.uncompensated,
                       _COLOURS["uncompensated"], "--",
                       "nominal setting in this wind (wind-affected)"))
    if run.ascent is not None:
        curves.append(("compensated", run.ascent, motor, info.compensated,
                       _COLOURS["compensated"], "-", "compensated setting in this wind"))
    pts = []
    for key, data, cont, flight, col, ls, label in curves:
        if flight is not None and flight.elevation_deg is not None:
            label += f" ({flight.elevation_deg:.3f} deg, {fmt(flight.azimuth_deg, '.2f')} " \
                     "deg az)"
        x, h = _downrange_km(data), data.altitude_m / 1000.0
        if cont is not None:
            x = np.concatenate([x, _downrange_km(cont)])
            h = np.concatenate([h, cont.altitude_m / 1000.0])
        for ax in (ax1, ax2):
            ax.plot(x, h, color=col, ls=ls, lw=1.5, label=label if ax is ax1 else None)
        p = flight.target_q_point if flight is not None else None
        if p is None or p.altitude_m is None or p.east_m is None or p.north_m is None:
            continue
        ph, px = p.altitude_m, math.hypot(p.east_m, p.north_m) / 1000.0
        pts.append((px, ph / 1000.0))
        for ax in (ax1, ax2):
            ax.plot([px], [ph / 1000.0], "o", color=col, ms=6)
        right = key != "compensated"
        ax2.annotate(f"{ph:,.1f} m", (px, ph / 1000.0), textcoords="offset points",
                     xytext=(7 if right else -7, -13 if right else 6), fontsize=8,
                     color=col, ha="left" if right else "right")
    return pts


def _wind_panel(run: RunRecord, ax3, tgt: float | None) -> None:
    wind = run.wind
    if wind is not None and wind.altitude_m.size:
        hw = wind.altitude_m / 1000.0
        ax3.plot(wind.east_mps, hw, color="#1b7837", label="east (towards)")
        ax3.plot(wind.north_mps, hw, color="#762a83", label="north (towards)")
        ax3.plot(wind.speed_mps, hw, color="k", lw=0.8, ls="--", label="speed")
        ax3.axvline(0.0, color="0.6", lw=0.8)
        top = max(float(np.nanmax(hw)), 0.0)
        ha = run.mission.apogee_altitude_m
        if ha is not None:
            ax3.set_ylim(0.0, max(ha / 1000.0, min(top, 150.0)) * 1.02)
        if tgt is not None:
            ax3.axhline(tgt / 1000.0, color="k", lw=0.9, ls="-.")
        ax3.legend(fontsize=8, loc="upper right")
    ax3.set_xlabel("wind (m/s)")
    ax3.set_ylabel("altitude above MSL (km)")
    prov = run.info.wind_provenance or ""
    ax3.set_title("Wind profile" + (f"\n{prov}" if prov else ""), fontsize=9)


def _fig_compensation(run: RunRecord, path: Path) -> bool:
    if run.ascent is None and run.uncompensated is None and run.nominal_calm is None:
        return False
    tgt, tq = run.info.target_altitude_m, run.info.target_q_pa
    fig = _figure(13.0, 5.4)
    ax1, ax2, ax3 = fig.subplots(1, 3, width_ratios=[1.4, 1.0, 0.8])
    pts = _compensation_curves(run, ax1, ax2)
    if tgt is not None:
        for ax in (ax1, ax2):
            ax.axhline(tgt / 1000.0, color="k", lw=0.9, ls="-.",
                       label=(f"target: q = {fmt(tq, 'g')} Pa at {tgt:,.0f} m"
                              if ax is ax1 else None))
    ax1.set_xlabel("downrange: horizontal distance from the launcher (km)")
    ax1.set_ylabel("altitude above MSL (km)")
    ax1.set_title("Trajectories to apogee; dots: q = "
                  f"{fmt(tq, 'g')} Pa (separation point)", fontsize=10)
    ax1.legend(fontsize=7.5, loc="lower center")
    # zoom on the separation points
    ys = [p[1] for p in pts] + ([tgt / 1000.0] if tgt is not None else [])
    if pts:
        xs = [p[0] for p in pts]
        dx = max(1.0, (max(xs) - min(xs)) * 0.3)
        dy = max(0.3, (max(ys) - min(ys)) * 0.6)
        ax2.set_xlim(min(xs) - dx, max(xs) + dx)
        ax2.set_ylim(min(ys) - dy, max(ys) + dy)
    ax2.set_xlabel("downrange (km)")
    ax2.set_ylabel("altitude above MSL (km)")
    ax2.set_title("Zoom on the separation points", fontsize=10)
    _wind_panel(run, ax3, tgt)
    for ax in (ax1, ax2, ax3):
        ax.grid(True, alpha=0.3)
    _save(fig, path)
    return True


def ellipse_ring(mean: tuple[float, float], a: float, b: float,
                 azimuth_deg: float, n: int = 181) -> np.ndarray:
    """(east, north) ring; the major axis ``a`` at ``azimuth_deg`` clockwise from north."""
    t = np.linspace(0.0, 2.0 * math.pi, n)
    se, ce = math.sin(math.radians(azimuth_deg)), math.cos(math.radians(azimuth_deg))
    x, y = a * np.cos(t), b * np.sin(t)          # along the major, the minor axis
    return np.column_stack([mean[0] + se * x + ce * y, mean[1] + ce * x - se * y])


@dataclass(frozen=True)
class _Layer:
    """A body on the landing map: samples (N, 2) m, their descent modes (N,) ("" where
    not known), mean (2,), ellipses [(k, ring)], nominal landing point."""

    samples: np.ndarray | None
    modes: np.ndarray | None
    mean: tuple[float, float] | None
    rings: list
    nominal: tuple[float, float] | None


def _landing_layers(run: RunRecord) -> dict[str, _Layer]:
    """Each body of the dispersion that has samples or a mean, in its order."""
    out = {}
    assert run.dispersion is not None
    for b in run.dispersion.bodies:
        mean, rings = None, []
        st = b.stats
        if st is not None and st.mean_east_m is not None and st.mean_north_m is not None:
            mean = (st.mean_east_m, st.mean_north_m)
            for el in st.ellipses:
                a, bb = el.semi_major_m, el.semi_minor_m
                if a is not None and bb is not None:
                    rings.append((el.sigma, ellipse_ring(mean, a, bb, el.azimuth_deg or 0.0)))
        land = run.mission.landing(b.body)
        nominal = None
        if land is not None and land.east_m is not None and land.north_m is not None:
            nominal = (land.east_m, land.north_m)
        arr = b.samples_en
        if arr is not None and arr.size or mean is not None:
            out[b.body] = _Layer(arr, b.sample_modes, mean, rings, nominal)
    return out


def _draw_body(ax, body: str, lay: _Layer, col: str, geo: Callable) -> None:
    """One body's layers of the landing map: samples by mode, ellipses, mean, nominal."""
    styles = {1.0: "-", 2.0: "--", 3.0: ":"}
    smp = lay.samples
    if smp is not None and smp.size and lay.modes is not None:
        g = geo(smp)
        modes = lay.modes
        for mode in sorted(set(modes), key=lambda m: (m not in ("", "nominal"), m)):
            sel = modes == mode
            failure = mode not in ("", "nominal")
            ax.scatter(g[sel, 0], g[sel, 1], s=30 if failure else 14, color=col,
                       alpha=0.9 if failure else 0.75,
                       marker=_MODE_MARKERS.get(mode, "P") if mode else "o",
                       edgecolors="k", linewidths=0.9 if failure else 0.3,
                       label=f"{body}: {int(sel.sum())} samples"
                       + (f", {mode}" if mode else ""))
    for k, r in lay.rings:
        g = geo(r)
        ax.plot(g[:, 0], g[:, 1], color=col, ls=styles.get(k, "-"), lw=1.3,
                label=f"{body} {fmt(k, 'g')} sigma ellipse")
    if lay.mean is not None:
        g = geo(np.array([lay.mean]))
        ax.plot(g[:, 0], g[:, 1], "X", color=col, mec="k", ms=9, label=f"{body} mean")
    if lay.nominal is not None:
        g = geo(np.array([lay.nominal]))
        ax.plot(g[:, 0], g[:, 1], "*", color="w", mec=col, ms=11,
                label=f"{body} nominal landing")


def _zoom_on(ax, lay: _Layer, geo: Callable, aspect: float) -> None:
    pts = [r for _, r in lay.rings]
    if lay.samples is not None and lay.samples.size:
        pts.append(lay.samples)
    if lay.mean is not None:
        pts.append(np.array([lay.mean]))
    if pts:
        allg = geo(np.vstack(pts))
        lo, hi = allg.min(axis=0), allg.max(axis=0)
        centre = 0.5 * (lo + hi)
        half_lat = max(0.55 * float(max(hi[1] - lo[1], (hi[0] - lo[0]) / aspect)), 5e-4)
        ax.set_xlim(centre[0] - half_lat * aspect, centre[0] + half_lat * aspect)
        ax.set_ylim(centre[1] - half_lat, centre[1] + half_lat)


def landing_map_figure(run: RunRecord):
    """The landing map in WGS-84 latitude and longitude (a degree graticule, the aspect
    of the local latitude), with the named safety area, the launcher, every body's
    samples, mean, nominal landing and 1/2/3-sigma ellipses; one overview and one panel
    per body. ENU points are taken to the ground at the launcher's height, as the
    dispersion's own lat/lon are. None when the run has no dispersion or no site."""
    disp = run.dispersion
    if disp is None:
        return None
    layers = _landing_layers(run)
    site = run.mission.site
    if not layers or site is None or site.lat_deg is None or site.lon_deg is None:
        return None
    lat0, lon0, h0 = site.lat_deg, site.lon_deg, site.altitude_m or 0.0
    sf = site_frame(lat0, lon0, h0)

    def geo(en: np.ndarray) -> np.ndarray:
        """(N, 2) east/north m -> (N, 2) lon/lat deg."""
        en = np.atleast_2d(np.asarray(en, float))
        lat, lon = ground_geodetic(sf, en[:, 0], en[:, 1], h0)
        return np.column_stack([lon, lat])
    ring = None
    if len(disp.safety_polygon_en) >= 3:
        ring = geo(np.array(disp.safety_polygon_en))
        if not np.allclose(ring[0], ring[-1]):
            ring = np.vstack([ring, ring[:1]])
    area_name = disp.safety_area_name or "safety area"
    bodies = [b.body for b in disp.bodies if b.body in layers]
    fig = _figure(5.2 + 4.2 * len(bodies), 5.6)
    axes = fig.subplots(1, 1 + len(bodies))
    aspect = 1.0 / max(math.cos(math.radians(lat0)), 1e-3)

    def draw(ax, only: str | None) -> None:
        if ring is not None:
            ax.fill(ring[:, 0], ring[:, 1], color=_COLOURS["safety"], alpha=0.08)
            ax.plot(ring[:, 0], ring[:, 1], color=_COLOURS["safety"], lw=1.4,
                    label=f"safety area: {area_name}")
        ax.plot([lon0], [lat0], "^", color="k", ms=9, label="launcher")
        for body in bodies:
            if only is None or body == only:
                _draw_body(ax, body, layers[body], body_colour(body, bodies), geo)
        ax.set_xlabel("longitude (deg E)")
        ax.set_ylabel("latitude (deg N)")
        ax.grid(True, which="major", color="0.6", lw=0.6, alpha=0.6)    # the graticule
        ax.minorticks_on()
        ax.grid(True, which="minor", color="0.8", lw=0.3, alpha=0.5)
        ax.ticklabel_format(useOffset=False, style="plain")

    draw(axes[0], None)
    axes[0].set_aspect(aspect, adjustable="datalim")
    axes[0].set_title("Landing map (WGS-84 latitude / longitude)", fontsize=10)
    handles, labels = axes[0].get_legend_handles_labels()
    keep = [i for i, lab in enumerate(labels) if "sigma" not in lab or "3 sigma" in lab]
    axes[0].legend([handles[i] for i in keep], [labels[i] for i in keep], fontsize=7,
                   loc="best")
    for ax, body in zip(axes[1:], bodies):
        draw(ax, body)
        _zoom_on(ax, layers[body], geo, aspect)
        ax.set_aspect(aspect, adjustable="box")
        ax.set_title(f"{body.capitalize()} landing area", fontsize=10)
        ax.legend(fontsize=7, loc="best")
    return fig


def _fig_landing_map(run: RunRecord, path: Path) -> bool:
    fig = landing_map_figure(run)
    if fig is None:
        return False
    _save(fig, path)
    return True


#: figure file -> its drawer (draws it when its data exist; False: not drawn)
DRAWERS: dict[str, Callable[[RunRecord, Path], bool]] = {
    "fig04_weighting.png": _fig_weighting,
    "fig07_rail.png": _fig_rail,
    "fig08_ascent.png": _fig_ascent,
    "fig09_distance.png": _fig_distance,
    "fig10_compensation.png": _fig_compensation,
    "fig13_landing_map.png": _fig_landing_map,
}


def draw_figures(run: RunRecord, figdir: Path) -> list[tuple[str, str, str]]:
    """Draw each figure whose data the run holds into ``figdir`` (a figure left from an
    earlier rendering whose data are gone is removed); returns the FIGURES drawn."""
    return _draw(run, figdir, FIGURES, DRAWERS)


def _draw(run: RunRecord, figdir: Path, figures, drawers) -> list[tuple[str, str, str]]:
    """Each figure of ``figures`` by its drawer; one whose data are gone removed."""
    from sounding_ros.errors import ReportError
    figdir.mkdir(exist_ok=True)
    drawn = []
    for name, paper_fig, short in figures:
        target = figdir / name
        try:
            ok = drawers[name](run, target)
        except (KeyError, IndexError, TypeError) as exc:
            raise ReportError(f"{run.dir}: cannot draw {name}: the run's files lack "
                              f"data ({type(exc).__name__}: {exc})") from exc
        if ok:
            drawn.append((name, paper_fig, short))
        elif target.exists():
            target.unlink()
    return drawn


# -- the rehearsal (sounding mission --rehearse) -------------------------------------------

#: the rehearsal's figures (file in figures/, the paper's figure, short title), drawn when
#: the run folder holds a rehearsal (``RunRecord.rehearsal``)
REHEARSAL_FIGURES = (
    ("fig14_rehearsal_iip_map.png", "none (an addition)",
     "Rehearsal: the IIP trace over the range's limit lines"),
    ("fig15_rehearsal_iip_miss.png", "none (an addition)",
     "Rehearsal: the IIP's miss of the true impact against time"),
    ("fig16_rehearsal_landings.png", "none (an addition)",
     "Rehearsal: each body's forecast landing against its true landing"),
)

#: the IIP's marker on the rehearsal's map by its method (another method: ".")
_IIP_MARKERS = {"vacuum_kepler": "^", "drag": "o", "drag_carried": "o"}
_ALARM = "#d62728"
_LIMIT_STYLES = {"safety_area": (_COLOURS["safety"], "-"), "destruct_line": (_ALARM, "--")}


def _limit_lines(ax, run: RunRecord) -> None:
    """The range's polygons: the safety area filled, each destruct line dashed."""
    reh = run.rehearsal
    assert reh is not None
    for poly in reh.limits:
        ring = np.array(poly.lonlat + poly.lonlat[:1])
        col, ls = _LIMIT_STYLES.get(poly.kind, ("0.4", ":"))
        if poly.kind == "safety_area":
            ax.fill(ring[:, 0], ring[:, 1], color=col, alpha=0.07)
        ax.plot(ring[:, 0], ring[:, 1], color=col, ls=ls, lw=1.3,
                label=f"{poly.kind.replace('_', ' ')}: {poly.name}")


def _iip_layers(ax, run: RunRecord, keep: np.ndarray):
    """The IIPs of the rows ``keep`` (by method, coloured by time), the alarms, the true
    impact and the launcher; returns the scatter of the IIPs (for the colour bar)."""
    reh = run.rehearsal
    assert reh is not None and reh.iip is not None
    iip = reh.iip
    t = iip.time_s
    t_range = (float(np.min(t)), float(np.max(t)))
    sc = None
    for method in sorted(set(iip.method[keep].tolist())):
        sel = keep & (iip.method == method)
        sc = ax.scatter(iip.longitude_deg[sel], iip.latitude_deg[sel], c=t[sel],
                        cmap="viridis", vmin=t_range[0], vmax=t_range[1], s=9,
                        marker=_IIP_MARKERS.get(method, "."), linewidths=0,
                        label=f"IIP ({method}): {int(sel.sum())}")
    alarm = keep & (iip.alarm == 1.0)
    if np.any(alarm):
        ax.scatter(iip.longitude_deg[alarm], iip.latitude_deg[alarm], s=46, marker="x",
                   color=_ALARM, linewidths=1.4, label=f"alarm: {int(alarm.sum())}")
    truth = reh.true_impact
    if truth is not None:
        ax.plot([truth.longitude_deg], [truth.latitude_deg], "*", color="w", mec="k",
                ms=14, label=f"true impact of the {truth.body}")
    site = run.mission.site or run.info.site
    if site is not None and site.lat_deg is not None and site.lon_deg is not None:
        ax.plot([site.lon_deg], [site.lat_deg], "^", color="k", ms=8, label="launcher")
    return sc


def _zoom_box(ax, lon: np.ndarray, lat: np.ndarray, aspect: float) -> None:
    """Limits around the points, at least 0.005 deg of latitude across."""
    c_lon, c_lat = 0.5 * (lon.min() + lon.max()), 0.5 * (lat.min() + lat.max())
    half = max(0.55 * float(max(np.ptp(lat), np.ptp(lon) / aspect)), 2.5e-3)
    ax.set_xlim(c_lon - half * aspect, c_lon + half * aspect)
    ax.set_ylim(c_lat - half, c_lat + half)


def _map_axes(ax, aspect: float, title: str) -> None:
    from matplotlib.ticker import MaxNLocator
    ax.set_aspect(aspect, adjustable="datalim")
    ax.xaxis.set_major_locator(MaxNLocator(5))
    ax.set_xlabel("longitude (deg E)")
    ax.set_ylabel("latitude (deg N)")
    ax.grid(True, which="major", color="0.6", lw=0.6, alpha=0.6)
    ax.ticklabel_format(useOffset=False, style="plain")
    ax.set_title(title, fontsize=10)


def _fig_rehearsal_map(run: RunRecord, path: Path) -> bool:
    """The IIP trace in latitude and longitude over the range's limit lines, the alarms
    and the true impact: the whole range, and a zoom on the IIP after burnout + 5 s."""
    reh = run.rehearsal
    if reh is None or reh.iip is None:
        return False
    iip = reh.iip
    has = np.isfinite(iip.latitude_deg) & np.isfinite(iip.longitude_deg)
    if not np.any(has):
        return False
    lat0 = float(np.median(iip.latitude_deg[has]))
    aspect = 1.0 / max(math.cos(math.radians(lat0)), 1e-3)
    fig = _figure(12.5, 6.0)
    ax1, ax2 = fig.subplots(1, 2)
    t_b = run.mission.burnout_time_s
    late = has & (iip.time_s >= (t_b + 5.0 if t_b is not None else
                                 float(np.median(iip.time_s[has]))))
    if not np.any(late):
        late = has
    for ax, keep in ((ax1, has), (ax2, late)):
        _limit_lines(ax, run)
        sc = _iip_layers(ax, run, keep)
    truth = reh.true_impact
    lon, lat = iip.longitude_deg[late], iip.latitude_deg[late]
    if truth is not None:
        lon, lat = np.append(lon, truth.longitude_deg), np.append(lat, truth.latitude_deg)
    _zoom_box(ax2, lon, lat, aspect)
    _map_axes(ax1, aspect, f"IIP trace, {int(has.sum())} IIPs with a position, over "
              f"the limit lines of {reh.range_name or 'the range'}")
    _map_axes(ax2, aspect, "Zoom: the IIP from burnout + 5 s" if t_b is not None
              else "Zoom: the IIP's second half")
    ax2.set_aspect(aspect, adjustable="box")
    blind = int(np.sum((iip.alarm == 1.0) & ~has))
    if blind:
        ax1.text(0.02, 0.02, f"{blind} alarm(s) without an IIP position (in the table)",
                 transform=ax1.transAxes, fontsize=8, color=_ALARM)
    ax1.legend(fontsize=7, loc="best")
    if sc is not None:
        fig.colorbar(sc, ax=[ax1, ax2], label="time since lift-off (s)", shrink=0.8)
    _save(fig, path)
    return True


def _marks(ax, run: RunRecord, alarms: np.ndarray) -> None:
    """Burnout (and burnout + 5 s) and each alarm (a red tick at the top) on a time axis."""
    t_b = run.mission.burnout_time_s
    if t_b is not None:
        ax.axvline(t_b, color="k", ls="--", lw=0.9, label=f"burnout {t_b:.1f} s")
        ax.axvline(t_b + 5.0, color="k", ls=":", lw=0.9, label="burnout + 5 s")
    if alarms.size:
        ax.plot(alarms, np.ones(alarms.size), "|", color=_ALARM, ms=14, mew=1.5,
                transform=ax.get_xaxis_transform(), clip_on=False,
                label=f"alarm ({alarms.size})")


def _fig_rehearsal_miss(run: RunRecord, path: Path) -> bool:
    """The IIP's miss of the true impact against time since lift-off (m, and % of the
    IIP's range; log scales), per method, with the tracker's sigma_major."""
    reh = run.rehearsal
    iip = reh.iip if reh is not None else None
    if iip is None or not np.any(np.isfinite(iip.miss_m) & (iip.miss_m > 0)):
        return False
    fig = _figure(12.5, 5.0)
    ax1, ax2 = fig.subplots(1, 2, sharex=True)
    cols = {"vacuum_kepler": "#7f7f7f", "drag": _COLOURS["uncompensated"],
            "drag_carried": _COLOURS["compensated"]}
    with np.errstate(divide="ignore", invalid="ignore"):
        pct = 100.0 * iip.miss_m / iip.range_m
    for method in sorted(set(iip.method.tolist())):
        sel = (iip.method == method) & np.isfinite(iip.miss_m) & (iip.miss_m > 0)
        if not np.any(sel):
            continue
        col = cols.get(method, "#17becf")
        for ax, y in ((ax1, iip.miss_m), (ax2, pct)):
            ax.plot(iip.time_s[sel], y[sel], ".", ms=3, color=col,
                    label=f"IIP ({method}): {int(sel.sum())}")
        sig = sel & np.isfinite(iip.sigma_major_m) & (iip.sigma_major_m > 0)
        if np.any(sig) and method != "vacuum_kepler":
            ax1.plot(iip.time_s[sig], iip.sigma_major_m[sig], ".", ms=1.5, color=col,
                     alpha=0.35, label=f"its sigma_major ({method})")
    ax2.axhline(1.0, color=_ALARM, lw=0.9, ls="-.", label="1 % of the IIP's range")
    alarms = iip.time_s[iip.alarms]
    for ax in (ax1, ax2):
        _marks(ax, run, alarms)
        ax.set_yscale("log")
        ax.set_xlabel("time since lift-off (s)")
        ax.grid(True, which="both", alpha=0.3)
    ax1.set_ylabel("miss of the true impact (m, log scale)")
    ax2.set_ylabel("miss / IIP range (%, log scale)")
    truth = reh.true_impact if reh is not None else None
    ax1.set_title("The IIP's miss of the true impact"
                  + (f" of the {truth.body}" if truth is not None else ""), fontsize=10)
    ax2.set_title("The same, as a share of the IIP's range", fontsize=10)
    ax1.legend(fontsize=7, loc="upper right")
    _save(fig, path)
    return True


def _forecast_miss(ax, run: RunRecord) -> None:
    """Each body's forecast miss against time: ok filled, held open, failed at the foot."""
    reh = run.rehearsal
    assert reh is not None and reh.forecasts is not None
    fc = reh.forecasts
    bodies = list(fc.bodies)
    for body in bodies:
        col = body_colour(body, bodies)
        mine = fc.body == body
        ok = mine & np.isfinite(fc.miss_m) & (fc.miss_m > 0)
        ax.plot(fc.time_s[ok], fc.miss_m[ok], "-", lw=0.8, color=col, alpha=0.6)
        for status, face in (("ok", col), ("held", "none")):
            sel = ok & (fc.status == status)
            if np.any(sel):
                ax.plot(fc.time_s[sel], fc.miss_m[sel], "o", ms=5, mfc=face, mec=col,
                        label=f"{body}: {int(sel.sum())} {status}")
        failed = mine & (fc.status == "failed")
        if np.any(failed):
            ax.plot(fc.time_s[failed], np.zeros(int(failed.sum())), "x", color=col,
                    transform=ax.get_xaxis_transform(), clip_on=False, ms=8,
                    label=f"{body}: {int(failed.sum())} failed (no landing)")
    ax.set_yscale("log")
    ax.set_xlabel("time since lift-off of the forecast (s)")
    ax.set_ylabel("forecast landing's miss of the true landing (m, log scale)")
    ax.grid(True, which="both", alpha=0.3)
    ax.set_title("Forecast landing miss against time", fontsize=10)


def _forecast_map(ax, run: RunRecord, body: str, bodies: list[str]) -> None:
    """One body's forecast landings (coloured by time; held ones open) and its true one."""
    reh = run.rehearsal
    assert reh is not None and reh.forecasts is not None
    fc = reh.forecasts
    col = body_colour(body, bodies)
    has = (fc.body == body) & np.isfinite(fc.latitude_deg) & np.isfinite(fc.longitude_deg)
    lon, lat = fc.longitude_deg[has], fc.latitude_deg[has]
    for status, face in (("ok", col), ("held", "none")):
        sel = fc.status[has] == status
        if np.any(sel):
            ax.plot(lon[sel], lat[sel], "o", ms=5, mfc=face, mec=col,
                    label=f"forecast ({status}): {int(sel.sum())}")
    truth = reh.true_landing(body)
    if truth is not None:
        ax.plot([truth.longitude_deg], [truth.latitude_deg], "*", color="w", mec="k",
                ms=14, label="true landing")
        last = np.flatnonzero(has & np.isfinite(fc.miss_m))
        if last.size:
            i = int(last[-1])
            ax.plot([fc.longitude_deg[i], truth.longitude_deg],
                    [fc.latitude_deg[i], truth.latitude_deg], ":", color="k", lw=0.9,
                    label=f"last forecast's miss {fc.miss_m[i]:,.0f} m")
        lon, lat = np.append(lon, truth.longitude_deg), np.append(lat, truth.latitude_deg)
    if lon.size:
        aspect = 1.0 / max(math.cos(math.radians(float(np.median(lat)))), 1e-3)
        _zoom_box(ax, lon, lat, aspect)
        _map_axes(ax, aspect, f"{body.capitalize()}: forecast and true landing")
        ax.set_aspect(aspect, adjustable="box")
        ax.legend(fontsize=7, loc="best")


def _fig_rehearsal_landings(run: RunRecord, path: Path) -> bool:
    """Each body's landing forecast against its true landing: the miss against time,
    and per body a map of the forecast landings and the true one."""
    reh = run.rehearsal
    fc = reh.forecasts if reh is not None else None
    if fc is None or fc.time_s.size == 0:
        return False
    bodies = list(fc.bodies)
    fig = _figure(5.8 + 4.4 * len(bodies), 5.2)
    axes = fig.subplots(1, 1 + len(bodies), width_ratios=[1.4] + [1.0] * len(bodies))
    if np.any(np.isfinite(fc.miss_m) & (fc.miss_m > 0)):
        _forecast_miss(axes[0], run)
        _marks(axes[0], run, np.array([]))
        axes[0].legend(fontsize=7, loc="best")
    else:
        axes[0].set_axis_off()
        axes[0].text(0.5, 0.5, "no forecast with a true landing to miss",
                     ha="center", va="center", transform=axes[0].transAxes)
    for ax, body in zip(axes[1:], bodies):
        _forecast_map(ax, run, body, bodies)
    _save(fig, path)
    return True


#: rehearsal figure file -> its drawer (False: not drawn)
REHEARSAL_DRAWERS: dict[str, Callable[[RunRecord, Path], bool]] = {
    "fig14_rehearsal_iip_map.png": _fig_rehearsal_map,
    "fig15_rehearsal_iip_miss.png": _fig_rehearsal_miss,
    "fig16_rehearsal_landings.png": _fig_rehearsal_landings,
}


def draw_rehearsal_figures(run: RunRecord, figdir: Path) -> list[tuple[str, str, str]]:
    """Draw the rehearsal's figures into ``figdir``.

    Parameters
    ----------
    run : RunRecord
        The run's record; its ``rehearsal`` None: none is drawn.
    figdir : Path
        The folder of the figures (made if missing).

    Returns
    -------
    list of (str, str, str)
        The REHEARSAL_FIGURES drawn; a figure left from an earlier rendering whose data
        are gone is removed.

    Raises
    ------
    ReportError
        A figure's data are missing from the run's files.
    """
    drawers = {k: (lambda r, t, d=d: r.rehearsal is not None and d(r, t))
               for k, d in REHEARSAL_DRAWERS.items()}
    return _draw(run, figdir, REHEARSAL_FIGURES, drawers)
