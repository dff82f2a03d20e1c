"""Everything after the payload leaves the rocket: the full phase model of a mission.

``simulate_mission(rocket, ...)`` flies rail -> free flight (``sounding_ros.sim.ascent``)
-> separation, then two bodies to the ground:

* the **spent rocket**: a point mass with its tumbling drag area from separation to
  impact (its q crossings and apogee are still reported);
* the **sonde**: lines-first deployment (paper eqs 9-11, two variable-mass bodies, until
  line stretch), inflation (eqs 12-15: filling time from the deployment velocity, drag
  area growing with the inflation index, optional reefing stages; the opening load is
  the peak riser force on the sonde), the opening transient as a full point mass, then
  the steady descent under the canopy to the ground: the reduced point mass
  (``descent_model="point_mass"``: the wind plus the local terminal rate, quasi-steady)
  or the 9-DoF parachute-sonde system of eqs 16-22 (``descent_model="two_body"``).

The separation condition (eqs 23-25): the canopy can fill only if its drag exceeds the
weight of the parachute system, D = k_s (CA)_s q >= G_s, i.e. q >= q_min = G_s/(k_s
(CA)_s) (eq 25), v >= v_min = sqrt(2 G_s/(k_s rho (CA)_s)) (eq 24). A plan whose
separation point fails it is reported as a failure reason (``condition_ok`` false); the
phases are still flown, so the consequences can be inspected.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from sounding_ros.sim.kernels import core
from sounding_ros.env.environment import Environment
from sounding_ros.env.earth import enu_to_geodetic, site_frame
from sounding_ros.sim.ascent import (
    FlightOptions,
    FlightResult,
    _context,
    _event_arrays,
    dcm_from_quaternions,
    simulate,
)
from sounding_ros.vehicle.rocket import Rocket
from sounding_ros.env.site import LaunchSite
from sounding_ros.vehicle.recovery_system import (RecoverySystem, Separation, q_min_pa,
    v_min_mps)

__all__ = ["Separation", "Parachute", "RecoverySystem", "recovery_from_section",
           "q_min_pa", "v_min_mps", "MissionOptions", "MissionResult", "simulate_mission",
           "DESCENT_MODELS"]

DESCENT_MODELS = ("point_mass", "two_body")


# -- mission --------------------------------------------------------------------------

@dataclass(frozen=True)
class MissionOptions:
    """The ascent's FlightOptions, the separation override and the descent model."""

    flight: FlightOptions = field(default_factory=FlightOptions)
    separation: Separation | None = None      # None: the rocket's recovery.separation
    descent_model: str = "point_mass"
    close_approach_step_s: float = 0.01       # step bound while the bodies are close
    close_approach_window_s: float = 40.0     # ... for this long after line stretch
    transient_s: float = 120.0                # full point mass after the opening
    descent_rtol: float = 1e-6

    def __post_init__(self) -> None:
        if self.descent_model not in DESCENT_MODELS:
            raise ValueError(f"descent_model = {self.descent_model!r}: must be one of "
                             f"{DESCENT_MODELS}")


@dataclass
class Track:
    """A body's trajectory after separation (ENU, since ignition)."""

    time_s: np.ndarray
    position_enu_m: np.ndarray
    velocity_enu_mps: np.ndarray
    phase: np.ndarray
    altitude_m: np.ndarray


@dataclass
class MissionResult:
    ascent: FlightResult
    environment: Environment
    recovery: RecoverySystem
    separation: dict
    motor: Track | None
    sonde: Track | None
    deployment: dict
    inflation: dict
    distance_time_s: np.ndarray       # since separation
    distance_m: np.ndarray            # rocket to sonde
    motor_events: list
    descent_model: str
    failure_reason: str
    wall_time_s: float
    two_body: dict | None = None      # swing angles etc. of the 9-DoF descent

    @property
    def site(self) -> LaunchSite:
        return self.environment.site

    def _landing(self, track: Track | None, landed: bool) -> dict:
        if track is None or not landed:
            return {"time_s": None, "east_m": None, "north_m": None, "lat_deg": None,
                    "lon_deg": None}
        sf = site_frame(self.site.latitude_deg, self.site.longitude_deg,
                        self.site.altitude_m)
        p = track.position_enu_m[-1]
        lat, lon, _ = enu_to_geodetic(sf, p[0], p[1], p[2])
        return {"time_s": float(track.time_s[-1]), "east_m": float(p[0]),
                "north_m": float(p[1]), "lat_deg": float(lat), "lon_deg": float(lon)}

    def summary(self) -> dict:
        s = self.ascent.summary()
        q = list(s["q_crossings"])
        for name, t, alt, val in self.motor_events:
            if name.startswith("q_"):
                q.append({"q_pa": val, "time_s": t, "altitude_m": alt})
            elif name == "apogee" and s["apogee_time_s"] is None:
                s["apogee_time_s"], s["apogee_altitude_m"] = t, alt
        s["q_crossings"] = sorted(q, key=lambda c: c["time_s"])
        s["separation"] = self.separation
        s["deployment"] = self.deployment
        s["inflation"] = self.inflation
        s["descent_model"] = self.descent_model
        if self.two_body is not None:
            s["two_body_descent"] = self.two_body
        s["sonde_landing"] = self._landing(self.sonde, self.sonde is not None
                                           and self.sonde.phase[-1] == "landed")
        s["motor_landing"] = self._landing(self.motor, self.motor is not None
                                           and self.motor.phase[-1] == "landed")
        s["impact"] = s["motor_landing"]
        s["failure_reason"] = self.failure_reason
        s["status"] = "ok" if not self.failure_reason else "failed"
        s["wall_time_s"] = self.wall_time_s
        return s


def _point_context(rocket, env, mass, cda):
    ctx = _context(rocket, env)
    ctx.par[core.PAR_MASS] = mass
    ctx.par[core.PAR_CDA] = cda
    return ctx


def _run(model, ctx, t0, y0, t_end, events, rtol, atol, h_max, h0=1e-3,
         max_steps=5_000_000):
    arrays = _event_arrays(events) if events else (
        np.zeros(0, np.int64), np.zeros(0), np.zeros(0, np.int64), np.zeros(0, np.int64),
        np.zeros(0, np.bool_))
    return core.integrate(model, t0, y0, t_end, rtol, atol, h_max, h0, *arrays,
                          max_steps, *ctx.args())


def _ground_event(ground: float):
    return ("ground", core.OBS_ALT, ground, -1, core.COND_DESCENDING, True)


def simulate_mission(rocket: Rocket, env: Environment, *, elevation_deg: float = 85.0,
                     azimuth_deg: float = 0.0,
                     options: MissionOptions | None = None) -> MissionResult:
    """The whole mission in ``env``: rail, free flight, separation, every body to the
    ground, all on the environment's one Earth, atmosphere and wind."""
    t_start = time.perf_counter()
    options = options or MissionOptions()
    if rocket.recovery is None:
        raise ValueError(f"rocket {rocket.name!r} has no recovery section")
    rec = rocket.recovery
    sep = options.separation or rec.separation
    site = env.site
    fo = options.flight
    fopts = FlightOptions(**{**fo.__dict__, "separation_trigger": sep.trigger,
                             "separation_value": sep.value, "stop": "impact"})
    ascent = simulate(rocket, env, elevation_deg=elevation_deg, azimuth_deg=azimuth_deg,
                      options=fopts)
    ground = site.altitude_m if fo.ground_altitude_m is None else fo.ground_altitude_m
    ev = ascent.event("separation") or (ascent.event("apogee") if sep.trigger == "apogee"
                                        else None)
    empty = {"duration_s": None, "min_distance_m": None}
    if ev is None:
        reason = (f"the separation trigger ({sep.trigger} {sep.value:g}) was never "
                  "reached: the rocket came down unseparated")
        return MissionResult(ascent, env, rec, {"time_s": None, "altitude_m": None,
                                                 "dynamic_pressure_pa": None,
                                                 "q_min_pa": q_min_pa(rec),
                                                 "condition_ok": False},
                             None, None, empty, {"duration_s": None,
                                                 "opening_load_n": None},
                             np.zeros(0), np.zeros(0), [], options.descent_model, reason,
                             time.perf_counter() - t_start)

    # --- separation (eqs 23-25) ---------------------------------------------------------
    ctx6 = _context(rocket, env)
    o = core.observe(core.MODEL_6DOF, np.array([ev.time_s]), ev.state[None, :],
                     *ctx6.args())[0]
    t_sep = ev.time_s
    q_sep = float(o[core.OBS_Q])
    rho_sep = float(env.atmosphere.at(ev.altitude_m).density_kgpm3)
    g = 9.80665
    qmin = q_min_pa(rec, g)
    cond_ok = q_sep >= qmin
    c = dcm_from_quaternions(ev.state[None, 6:10])[0]
    axis = c[:, 0]
    v = c @ ev.state[3:6]
    pos = ev.state[0:3].copy()
    m_total = float(o[core.OBS_MASS])
    m_sys = rec.system_mass_kg
    m_motor = m_total - m_sys
    if m_motor <= 0.0:
        raise ValueError(f"sonde and parachute ({m_sys:g} kg) outweigh the rocket at "
                         f"separation ({m_total:g} kg)")
    dv = sep.relative_velocity_mps
    v_sonde = v + (m_motor / m_total) * dv * axis
    v_motor = v - (m_sys / m_total) * dv * axis
    separation = {"time_s": t_sep, "altitude_m": ev.altitude_m, "dynamic_pressure_pa": q_sep,
                  "q_min_pa": qmin, "v_min_mps": v_min_mps(rec, rho_sep, g),
                  "velocity_mps": float(np.linalg.norm(v)), "condition_ok": bool(cond_ok),
                  "flight_path_deg": math.degrees(math.atan2(v[2], math.hypot(v[0], v[1]))),
                  "heading_deg": math.degrees(math.atan2(v[0], v[1])) % 360.0,
                  "trigger": sep.trigger, "trigger_value": sep.value,
                  "motor_mass_kg": m_motor, "system_mass_kg": m_sys}
    failure = "" if cond_ok else (
        f"separation at q = {q_sep:.2f} Pa is below q_min = {qmin:.2f} Pa (eq 25, k_s = "
        f"{rec.parachute.k_s:.4f}): the canopy cannot fill")

    atol6 = np.array([1e-4] * 3 + [1e-6] * 3)
    win_end = t_sep + options.close_approach_window_s

    # --- spent motor: point mass, tumbling ----------------------------------------------
    ctx_m = _point_context(rocket, env, m_motor,
                           rec.motor_tumbling_drag_area_m2)
    qev = [(f"q_{q:g}", core.OBS_Q, float(q), -1, core.COND_ASCENDING, False)
           for q in fo.q_crossings_pa if q < q_sep]
    mev = [("apogee", core.OBS_VUP, 0.0, -1, core.COND_NONE, False)] + qev
    y = np.concatenate([pos, v_motor])
    m_ts, m_ys, m_ei, m_et, m_ey, m_st, _ = _run(core.MODEL_POINT, ctx_m, t_sep, y,
                                                 win_end, mev + [_ground_event(ground)],
                                                 1e-9, atol6, options.close_approach_step_s)
    motor_events = []
    names = [e[0] for e in mev + [_ground_event(ground)]]
    for j, t, yy in zip(m_ei, m_et, m_ey):
        oo = core.observe(core.MODEL_POINT, np.array([t]), yy[None, :], *ctx_m.args())[0]
        motor_events.append((names[j], float(t), float(oo[core.OBS_ALT]),
                             float(mev[j][2]) if j < len(mev) else math.nan))
    done = {e[0] for e in motor_events}
    if m_st != core.STATUS_EVENT:
        rest = [e for e in mev if e[0] not in done] + [_ground_event(ground)]
        t2, y2, ei2, et2, ey2, st2, _ = _run(core.MODEL_POINT, ctx_m, float(m_ts[-1]),
                                             m_ys[-1].copy(), fo.t_max_s + t_sep, rest,
                                             options.descent_rtol, atol6 * 10, 30.0, 1e-2)
        for j, t, yy in zip(ei2, et2, ey2):
            oo = core.observe(core.MODEL_POINT, np.array([t]), yy[None, :],
                              *ctx_m.args())[0]
            motor_events.append((rest[j][0], float(t), float(oo[core.OBS_ALT]),
                                 float(rest[j][2])))
        m_ts, m_ys, m_st = np.concatenate([m_ts, t2[1:]]), np.vstack([m_ys, y2[1:]]), st2
    motor_landed = any(e[0] == "ground" for e in motor_events)
    motor_events = [e for e in motor_events if e[0] != "ground"]
    m_obs = core.observe(core.MODEL_POINT, m_ts, m_ys, *ctx_m.args())
    m_phase = np.array(["falling"] * len(m_ts), dtype=object)
    if motor_landed:
        m_phase[-1] = "landed"
    motor = Track(m_ts, m_ys[:, :3], m_ys[:, 3:6], m_phase.astype(str),
                  m_obs[:, core.OBS_ALT])

    # --- deployment (eqs 9-11) ----------------------------------------------------------
    para = rec.parachute
    ctx_d = _context(rocket, env)
    par = ctx_d.par
    par[core.PAR_DEP_MF] = rec.sonde_mass_kg
    par[core.PAR_DEP_MB] = para.pack_mass_kg
    par[core.PAR_DEP_RHOL] = para.line_density_kgpm
    par[core.PAR_DEP_L] = para.line_length_m
    par[core.PAR_DEP_CFSF] = rec.sonde_drag_area_m2
    par[core.PAR_DEP_CBSB] = para.pilot_drag_area_m2
    y = np.concatenate([pos, v_sonde, pos, v_sonde, [0.0]])
    dev = [("line_stretch", core.OBS_AUX, para.line_length_m, 1, core.COND_NONE, True),
           _ground_event(ground)]
    atol_d = np.array([1e-4] * 3 + [1e-6] * 3 + [1e-4] * 3 + [1e-6] * 3 + [1e-5])
    d_ts, d_ys, d_ei, d_et, _, d_st, _ = _run(core.MODEL_DEPLOY, ctx_d, t_sep, y,
                                              t_sep + 3600.0, dev, 1e-9, atol_d,
                                              options.close_approach_step_s)
    stretched = d_st == core.STATUS_EVENT and len(d_ei) and d_ei[-1] == 0
    d_obs = core.observe(core.MODEL_DEPLOY, d_ts, d_ys, *ctx_d.args())
    tracks_t = [d_ts]
    tracks_p = [d_ys[:, 0:3]]
    tracks_v = [d_ys[:, 3:6]]
    tracks_phase = [np.array(["deployment"] * len(d_ts), dtype=object)]
    tracks_alt = [d_obs[:, core.OBS_ALT]]
    deployment = {"duration_s": float(d_ts[-1] - t_sep) if stretched else None,
                  "min_distance_m": None,
                  "line_stretch_velocity_mps": None, "max_cord_tension_n": float(
                      np.max(d_obs[:, core.OBS_THRUST]))}
    inflation = {"duration_s": None, "opening_load_n": None}
    two_body_summary = None
    sonde_landed = not stretched and d_st == core.STATUS_EVENT
    if stretched:
        yl = d_ys[-1]
        mf = rec.sonde_mass_kg + para.line_density_kgpm * para.line_length_m
        mb = para.pack_mass_kg - para.line_density_kgpm * para.line_length_m
        # snatch at line stretch: the two bodies share their momentum
        v_snatch = (mf * yl[3:6] + mb * yl[9:12]) / (mf + mb)
        t1 = float(d_ts[-1])
        v_air = v_snatch - np.asarray(env.wind_enu(float(d_obs[-1, core.OBS_ALT])))
        v_l = float(np.linalg.norm(v_air))
        deployment["line_stretch_velocity_mps"] = v_l
        # --- inflation (eqs 12-15), with reefing stages --------------------------------
        stages = []
        area_full = para.drag_area_m2
        psi_prev = para.pilot_drag_area_m2
        t_prev = t1
        for ratio, t_dis in para.reefing:
            tm = para.fill_constant * para.nominal_diameter_m * math.sqrt(ratio) / v_l
            stages.append((t_prev, t_prev + tm, psi_prev, ratio * area_full))
            psi_prev = ratio * area_full
            t_prev = max(t1 + t_dis, t_prev + tm)
        t_m = para.fill_constant * para.nominal_diameter_m / v_l     # eq 14
        stages.append((t_prev, t_prev + t_m, psi_prev, area_full))
        m_sys_all = rec.system_mass_kg
        ctx_i = _point_context(rocket, env, m_sys_all,
                               area_full + rec.sonde_drag_area_m2)
        y = np.concatenate([yl[0:3], v_snatch])
        t_cur = t1
        peak = 0.0
        for k, (ta, tb, p1, p2) in enumerate(stages):
            ctx_i.par[core.PAR_INF_T1] = ta
            ctx_i.par[core.PAR_INF_T2] = tb
            ctx_i.par[core.PAR_INF_PSI1] = p1 + rec.sonde_drag_area_m2
            ctx_i.par[core.PAR_INF_PSI2] = p2 + rec.sonde_drag_area_m2
            ctx_i.par[core.PAR_INF_N] = para.inflation_index
            t_stage_end = tb if k == len(stages) - 1 else max(
                tb, stages[k + 1][0])
            i_ts, i_ys, i_ei, _, _, i_st, _ = _run(core.MODEL_POINT, ctx_i, t_cur, y,
                                                   t_stage_end, [_ground_event(ground)],
                                                   1e-9, atol6,
                                                   min(options.close_approach_step_s,
                                                       (tb - ta) / 200.0))
            i_obs = core.observe(core.MODEL_POINT, i_ts, i_ys, *ctx_i.args())
            # riser force on the sonde: its share of the system's deceleration, less its
            # own drag: (m_s/M)(D_c + D_s) - D_s, with D = q * drag area
            qd = i_obs[:, core.OBS_Q]
            psi = np.array([core.drag_area(ctx_i.par, t) for t in i_ts])
            d_canopy = qd * (psi - rec.sonde_drag_area_m2)
            d_sonde = qd * rec.sonde_drag_area_m2
            riser = (rec.sonde_mass_kg / m_sys_all) * (d_canopy + d_sonde) - d_sonde
            peak = max(peak, float(np.max(riser)))
            tracks_t.append(i_ts[1:])
            tracks_p.append(i_ys[1:, 0:3])
            tracks_v.append(i_ys[1:, 3:6])
            tracks_phase.append(np.array(["inflation"] * (len(i_ts) - 1), dtype=object))
            tracks_alt.append(i_obs[1:, core.OBS_ALT])
            t_cur, y = float(i_ts[-1]), i_ys[-1].copy()
            if i_st == core.STATUS_EVENT:
                sonde_landed = True
                break
        inflation = {"duration_s": t_cur - t1, "opening_load_n": peak,
                     "filling_time_s": t_m, "deployment_velocity_mps": v_l,
                     "stages": len(stages)}
        # --- steady descent --------------------------------------------------------------
        # the full point mass through the opening transient (small steps while the
        # rocket is close: the distance of Figure 9), then the chosen model: the
        # quasi-steady point mass (wind + terminal rate) or the 9-DoF system
        if not sonde_landed:
            ctx_s = _point_context(rocket, env, m_sys_all,
                                   area_full + rec.sonde_drag_area_m2)
            t_close = max(win_end, t_cur + options.transient_s)
            parts = []
            if win_end > t_cur:
                parts.append(_run(core.MODEL_POINT, ctx_s, t_cur, y, win_end,
                                  [_ground_event(ground)], 1e-9, atol6,
                                  options.close_approach_step_s))
            if not parts or (parts[-1][5] != core.STATUS_EVENT and t_close > win_end):
                y0 = y if not parts else parts[-1][1][-1].copy()
                t0 = t_cur if not parts else float(parts[-1][0][-1])
                parts.append(_run(core.MODEL_POINT, ctx_s, t0, y0, t_close,
                                  [_ground_event(ground)], options.descent_rtol, atol6,
                                  30.0))
            for ts_, ys_, ei_, _, _, st_, _ in parts:
                ob = core.observe(core.MODEL_POINT, ts_, ys_, *ctx_s.args())
                tracks_t.append(ts_[1:])
                tracks_p.append(ys_[1:, 0:3])
                tracks_v.append(ys_[1:, 3:6])
                tracks_phase.append(np.array(["descent"] * (len(ts_) - 1), dtype=object))
                tracks_alt.append(ob[1:, core.OBS_ALT])
                if st_ == core.STATUS_EVENT:
                    sonde_landed = True
            t_last, y_last = float(parts[-1][0][-1]), parts[-1][1][-1].copy()
            if not sonde_landed and options.descent_model == "two_body":
                tb = _two_body_descent(rec, ctx_s, y_last, t_last, ground, env)
                tracks_t.append(tb.time_s[1:])
                tracks_p.append(tb.position_enu_m[1:])
                tracks_v.append(tb.velocity_enu_mps[1:])
                tracks_phase.append(np.array(["descent"] * (len(tb.time_s) - 1),
                                             dtype=object))
                tracks_alt.append(tb.altitude_m[1:])
                sonde_landed = bool(tb.landed)
                two_body_summary = {
                    "start_time_s": t_last,
                    "max_sonde_swing_deg": float(np.max(tb.sonde_swing_deg)),
                    "max_canopy_swing_deg": float(np.max(tb.canopy_swing_deg)),
                    "final_descent_rate_mps": float(tb.descent_rate_mps[-1]),
                    "steps": int(tb.n_steps), "step_s": float(tb.step_s)}
            elif not sonde_landed:
                q = _run(core.MODEL_DESCENT, ctx_s, t_last, y_last[0:3],
                         t_last + 4 * 86400.0, [_ground_event(ground)],
                         options.descent_rtol, atol6[:3], 120.0, 1.0)
                ob = core.observe(core.MODEL_DESCENT, q[0], q[1], *ctx_s.args())
                vel = np.empty((len(q[0]), 6))
                for k in range(len(q[0])):   # the quasi-steady velocity of each sample
                    core.rhs(core.MODEL_DESCENT, q[0][k], q[1][k], vel[k, :3],
                             *ctx_s.args(), np.empty(core.N_OBS))
                tracks_t.append(q[0][1:])
                tracks_p.append(q[1][1:, 0:3])
                tracks_v.append(vel[1:, 0:3])
                tracks_phase.append(np.array(["descent"] * (len(q[0]) - 1), dtype=object))
                tracks_alt.append(ob[1:, core.OBS_ALT])
                sonde_landed = q[5] == core.STATUS_EVENT
    phase = np.concatenate(tracks_phase)
    if sonde_landed:
        phase[-1] = "landed"
    sonde = Track(np.concatenate(tracks_t), np.vstack(tracks_p), np.vstack(tracks_v),
                  phase.astype(str), np.concatenate(tracks_alt))

    # --- rocket-sonde distance (Figure 9) -----------------------------------------------
    t_end = min(sonde.time_s[-1], motor.time_s[-1], win_end)
    grid = np.unique(np.concatenate([sonde.time_s[sonde.time_s <= t_end],
                                     motor.time_s[motor.time_s <= t_end]]))
    ps = np.column_stack([np.interp(grid, sonde.time_s, sonde.position_enu_m[:, k])
                          for k in range(3)])
    pm = np.column_stack([np.interp(grid, motor.time_s, motor.position_enu_m[:, k])
                          for k in range(3)])
    dist = np.linalg.norm(ps - pm, axis=1)
    # the minimum after separation: once the bodies have first moved apart
    deployment["min_distance_m"] = _min_after_opening(dist)
    return MissionResult(ascent=ascent, environment=env, recovery=rec, separation=separation,
                         motor=motor, sonde=sonde, deployment=deployment,
                         inflation=inflation, distance_time_s=grid - t_sep,
                         distance_m=dist, motor_events=motor_events,
                         descent_model=options.descent_model, failure_reason=failure,
                         wall_time_s=time.perf_counter() - t_start,
                         two_body=two_body_summary)


def _two_body_descent(rec: RecoverySystem, ctx, y: np.ndarray, t0: float, ground: float,
                      env: Environment):
    """The steady descent as the 9-DoF parachute-sonde system (paper eqs 16-22), on the
    mission's Earth: the kernel takes the same Earth parameters and site frame as every
    other phase (``ctx.par``, ``ctx.site``), so altitude, local vertical, gravity and the
    local wind axes are those of the point-mass descent and the ascent."""
    from sounding_ros.sim.two_body import TwoBodyParams, simulate_two_body
    para = rec.parachute
    params = TwoBodyParams.meteorological(
        sonde_mass_kg=rec.sonde_mass_kg, canopy_diameter_m=para.nominal_diameter_m,
        canopy_drag_coefficient=para.drag_coefficient, canopy_mass_kg=para.pack_mass_kg,
        sonde_drag_area_m2=max(rec.sonde_drag_area_m2, 1e-6))
    site = env.site
    return simulate_two_body(
        params, position_enu_m=tuple(y[0:3]), velocity_enu_mps=tuple(y[3:6]), time_s=t0,
        site_altitude_m=site.altitude_m, ground_altitude_m=ground, atm=ctx.atm,
        atm_h0=ctx.par[core.PAR_ATM_H0], atm_dh=ctx.par[core.PAR_ATM_DH],
        wind_h=ctx.wind_h, wind_v=ctx.wind_v, g_mps2=env.earth.gravity_mps2,
        earth_par=ctx.par, site=ctx.site, step_s=0.05, record_every=20)


def _min_after_opening(dist: np.ndarray) -> float | None:
    """Closest approach after the bodies first separated (None if they only recede)."""
    if dist.size < 3:
        return None
    # skip the initial rise from zero: start at the first local maximum
    rising = np.where(np.diff(dist) < 0)[0]
    if rising.size == 0:
        return None
    i0 = rising[0]
    return float(np.min(dist[i0:]))
