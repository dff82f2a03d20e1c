"""Two-body parachute-sonde descent (``sounding_ros.sim.two_body``) against independent truth.

Reference values come from outside the model: the reduced steady-descent formula, the
physical pendulum, a planar linearisation derived by hand from per-body Newton-Euler with
an explicit joint force, and conservation of momentum (with and without the fluid's
impulse). Runs are short; the full descent from 60 km is timed and printed.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scipy.linalg import expm

from sounding_ros.sim.kernels.core import atmosphere
from sounding_ros.sim.two_body import (
    TwoBodyParams,
    simulate_two_body,
    standard_atmosphere_arrays,
    steady_descent_rate_mps,
)

G = 9.80665
ATM, ATM_H0, ATM_DH = standard_atmosphere_arrays()


def rho_at(h_m: float) -> float:
    return atmosphere(ATM, ATM_H0, ATM_DH, h_m)[2]


def uniform_air(rho: float):
    """An atmosphere table of constant density (2 rows, flat in ln rho)."""
    n = 3
    atm = np.vstack([np.full(n, 288.15), np.full(n, math.log(101325.0)),
                     np.full(n, math.log(rho)), np.full(n, 340.3), np.full(n, 1.79e-5)])
    return dict(atm=np.ascontiguousarray(atm), atm_h0=-100_000.0, atm_dh=200_000.0)


def dcm(q: np.ndarray) -> np.ndarray:
    """(n, 3, 3) body -> ENU of (n, 4) scalar-first quaternions (written independently)."""
    q = q / np.linalg.norm(q, axis=1, keepdims=True)
    w, x, y, z = q.T
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
        np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
        np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
    ], axis=1)


SONDE = TwoBodyParams.meteorological()


# -- steady descent --------------------------------------------------------------------

@pytest.mark.parametrize("h_m", [1_000.0, 10_000.0, 30_000.0])
def test_steady_descent_rate_matches_reduced_model(h_m):
    """Released at the equilibrium speed, O's sink rate tracks sqrt(2 m g/(rho C S))."""
    v0 = steady_descent_rate_mps(SONDE, rho_at(h_m))
    r = simulate_two_body(SONDE, position_enu_m=(0, 0, h_m), velocity_enu_mps=(0, 0, -v0),
                          t_max_s=20.0, step_s=0.02, record_every=50)
    assert r.status == "time_limit" and not r.landed
    h_end = r.altitude_m[-1]
    expected = steady_descent_rate_mps(SONDE, rho_at(h_end))
    assert r.descent_rate_mps[-1] == pytest.approx(expected, rel=0.01)
    assert np.all(r.sonde_swing_deg < 1e-6) and np.all(r.canopy_swing_deg < 1e-6)
    # the riser carries the sonde's weight less its drag
    d_b = 0.5 * rho_at(h_end - 1.5) * SONDE.sonde_drag_area_m2 * expected ** 2
    assert r.riser_force_enu_n[-1, 2] == pytest.approx(SONDE.sonde_mass_kg * G - d_b,
                                                        rel=0.01)


def test_apparent_masses_do_not_change_the_steady_state():
    h_m = 10_000.0
    v0 = steady_descent_rate_mps(SONDE, rho_at(h_m))
    rates = []
    for k in (1.0, 0.0):
        p = dataclasses.replace(SONDE, k11=k, k33=k, k66=k)
        r = simulate_two_body(p, position_enu_m=(0, 0, h_m), velocity_enu_mps=(0, 0, -v0),
                              t_max_s=20.0, step_s=0.02, record_every=100)
        rates.append(r.descent_rate_mps[-1])
    assert rates[0] == pytest.approx(rates[1], rel=1e-3)


def test_settles_to_drift_with_the_wind():
    """Started still in a 10 m/s wind, the system ends drifting with it at the sink rate."""
    h_m = 1_000.0
    wind_h = np.array([-1000.0, 50_000.0])
    wind_v = np.array([[8.0, 8.0], [-6.0, -6.0], [0.0, 0.0]])
    v0 = steady_descent_rate_mps(SONDE, rho_at(h_m))
    r = simulate_two_body(SONDE, position_enu_m=(0, 0, h_m), velocity_enu_mps=(0, 0, -v0),
                          wind_h=wind_h, wind_v=wind_v, t_max_s=150.0, step_s=0.02,
                          record_every=50)
    v = r.velocity_enu_mps[-1]
    assert v[0] == pytest.approx(8.0, rel=0.01)
    assert v[1] == pytest.approx(-6.0, rel=0.01)
    expected = steady_descent_rate_mps(SONDE, rho_at(r.altitude_m[-1]))
    assert r.descent_rate_mps[-1] == pytest.approx(expected, rel=0.01)


def test_apparent_mass_resists_only_acceleration_relative_to_the_air():
    """Sinking through a steady linear shear the system must accelerate with the wind,
    dv/dt = dw/dh dh/dt; its lag behind the wind, m dw/dt / k, involves the actual mass
    only (the apparent mass sees the air's acceleration too). Ten times a33 must leave the
    drift unchanged; were the air treated as still, it would add a33 dw/dt / k ~ 0.7 m/s.
    a11 - a33 is kept (the same Munk moment, so the same steady tilt) and the apparent
    mass sits at O (no slow rotational mode from a33 l_a^2 to wait for).
    """
    rho, shear = 1.2, 0.05
    air = uniform_air(rho)
    wind_h = np.array([0.0, 2000.0])
    wind_v = np.array([[0.0, shear * 2000.0], [0.0, 0.0], [0.0, 0.0]])
    v0 = steady_descent_rate_mps(SONDE, rho)
    east = []
    for k33 in (0.5, 5.0):
        p = dataclasses.replace(SONDE, k11=k33 + 0.5, k33=k33,
                                apparent_mass_centre_from_o_m=0.0)
        r = simulate_two_body(p, position_enu_m=(0, 0, 500.0),
                              velocity_enu_mps=(shear * 500.0, 0, -v0), wind_h=wind_h,
                              wind_v=wind_v, t_max_s=120.0, step_s=0.02, record_every=100,
                              **air)
        east.append(r.velocity_enu_mps[-1, 0])
    a33 = 10.0 * SONDE.apparent_masses(rho)[1]          # k33 = 5
    k = 0.5 * rho * v0 * SONDE.drag_area_m2
    assert a33 * shear * v0 / k > 0.5
    assert abs(east[1] - east[0]) < 0.01


# -- small swing -----------------------------------------------------------------------

def _zero_crossing_period(t: np.ndarray, s: np.ndarray) -> float:
    up = np.nonzero((s[:-1] < 0.0) & (s[1:] >= 0.0))[0]
    tc = t[up] - s[up] * (t[up + 1] - t[up]) / (s[up + 1] - s[up])
    assert tc.size >= 3
    return float(np.mean(np.diff(tc)))


def test_sonde_swings_as_a_physical_pendulum_under_a_stiff_canopy():
    """A canopy with huge apparent masses barely moves: the sonde is a pendulum about O.

    O sinks at constant speed (released at equilibrium, constant density), so its frame
    is inertial; T = 2 pi sqrt(I_O / (m g L)), I_O = I_cm + m L^2.
    """
    p = dataclasses.replace(SONDE, sonde_drag_area_m2=0.0, k11=2000.0, k33=2000.0,
                            k66=2000.0)
    air = uniform_air(1.2)
    v0 = steady_descent_rate_mps(p, 1.2)
    r = simulate_two_body(p, position_enu_m=(0, 0, 500.0), velocity_enu_mps=(0, 0, -v0),
                          t_max_s=12.0, step_s=0.005, record_every=1, sonde_swing_deg=2.0,
                          **air)
    east = r.sonde_axis_enu[:, 0]
    period = _zero_crossing_period(r.time_s, east)
    m, L = p.sonde_mass_kg, -p.o_to_sonde_cm_m[0]
    i_o = p.sonde_inertia_kgm2[1] + m * L * L
    expected = 2.0 * math.pi * math.sqrt(i_o / (m * G * L))
    assert period == pytest.approx(expected, rel=0.02)
    assert np.max(r.canopy_swing_deg) < 1e-3
    assert abs(np.max(east) - math.sin(math.radians(2.0))) < 1e-4   # undamped


def _planar_linear_model(p: TwoBodyParams, rho: float, v: float) -> np.ndarray:
    """State matrix of the planar small-swing linearisation about the steady descent.

    Derived by hand, per body, with the joint force R = (R_x, R_z) that the parachute
    exerts on the sonde at O (not the module's about-O assembly). Swing in the east-up
    plane; theta_b, theta_p tilt each body's x axis towards east (sonde CM at
    x - L_b theta_b, canopy points at x + L theta_p; x = east position of O). Steady
    state: O sinks at V, D + D_b = (m_b + m_p) g, D = 1/2 rho C_D0 S0 V^2,
    D_b = 1/2 rho C_f S_f V^2, R_z = m_b g - D_b. First order:

    * sonde drag (east) F_bx = -k_b (x' - L_b theta_b'), k_b = 1/2 rho C_f S_f V;
    * canopy at its aerodynamic centre l_c, whose air-relative velocity is
      (v_c, -V), v_c = x' + l_c theta_p': drag -k_D v_c, k_D = 1/2 rho C_D0 S0 V; the
      cross flow normal to the tilted axis is v_c + V theta_p, normal force
      -k_N (v_c + V theta_p), k_N = 1/2 rho C_Na S0 V; damping moment
      c_q theta_p', c_q = 1/4 rho V S0 D0^2 C_mq;
    * apparent masses at l_a (Kirchhoff, p axes x up, z west): the impulse a11 (-V) along
      the rotating axis gives -Omega x A u = +a11 V theta_p' east, and
      -A du/dt gives -a33 (x'' + l_a theta_p'') - a33 V theta_p': F_ax = -a33 (x'' +
      l_a theta_p'') + (a11 - a33) V theta_p'; moment about C_a M_ay = -a66 theta_p''
      - (u x A u)_y = -a66 theta_p'' - V (a11 - a33)(v_a + V theta_p), v_a = x' + l_a
      theta_p';
    * Newton for the system (R cancels): m_b (x'' - L_b theta_b'') + m_p (x'' + L_p
      theta_p'') = F_bx + F_cx + F_ax;
    * sonde about its CM (O is L_b (theta_b, 1) from it): J_b theta_b'' = L_b R_x
      - L_b theta_b R_z, R_x = m_b (x'' - L_b theta_b'') - F_bx;
    * parachute about its CM (a point s x_p from C_p gives s (F_x - theta_p F_z)):
      J_p theta_p'' = (l_c - L_p)(F_cx - theta_p D) + (l_a - L_p) F_ax
      + L_p (R_x - theta_p R_z) + M_ay + c_q theta_p'.

    Linear in (x'', theta_b'', theta_p'') and s = (x', theta_b, theta_p, theta_b',
    theta_p'): E = M qdd + N s = 0, extracted column by column.
    """
    mb, mp = p.sonde_mass_kg, p.canopy_mass_kg
    jb, jp = p.sonde_inertia_kgm2[1], p.canopy_inertia_kgm2[1]
    lb, lp = -p.o_to_sonde_cm_m[0], p.o_to_canopy_cm_m[0]
    lc, la = p.canopy_cp_from_o_m, p.apparent_centre_m
    s0 = p.nominal_area_m2
    a11, a33, _, a66 = p.apparent_masses(rho)
    kb = 0.5 * rho * p.sonde_drag_area_m2 * v
    d_b = kb * v
    kd = 0.5 * rho * p.canopy_drag_coefficient * s0 * v
    d = kd * v
    kn = 0.5 * rho * p.canopy_normal_slope_per_rad * s0 * v
    cq = 0.25 * rho * v * s0 * p.canopy_diameter_m ** 2 * p.canopy_damping_cmq
    rz = mb * G - d_b
    assert d + d_b == pytest.approx((mb + mp) * G, rel=1e-12)

    def residual(qdd, s):
        xdd, tbdd, tpdd = qdd
        xd, tb, tp, tbd, tpd = s
        f_bx = -kb * (xd - lb * tbd)
        vc = xd + lc * tpd
        va = xd + la * tpd
        f_cx = -kd * vc - kn * (vc + v * tp)
        f_ax = -a33 * (xdd + la * tpdd) + (a11 - a33) * v * tpd
        m_ay = -a66 * tpdd - v * (a11 - a33) * (va + v * tp)
        rx = mb * (xdd - lb * tbdd) - f_bx
        e1 = mb * (xdd - lb * tbdd) + mp * (xdd + lp * tpdd) - (f_bx + f_cx + f_ax)
        e2 = jb * tbdd - (lb * rx - lb * tb * rz)
        e3 = jp * tpdd - ((lc - lp) * (f_cx - tp * d) + (la - lp) * f_ax
                          + lp * (rx - tp * rz) + m_ay + cq * tpd)
        return np.array([e1, e2, e3])

    zero_s, zero_q = np.zeros(5), np.zeros(3)
    m = np.column_stack([residual(e, zero_s) for e in np.eye(3)])
    n = np.column_stack([residual(zero_q, e) for e in np.eye(5)])
    acc = -np.linalg.solve(m, n)            # (x'', theta_b'', theta_p'') = acc s
    a = np.zeros((5, 5))
    a[0] = acc[0]
    a[1, 3] = 1.0
    a[2, 4] = 1.0
    a[3] = acc[1]
    a[4] = acc[2]
    return a


def test_coupled_small_swing_matches_hand_linearisation():
    """Both bodies swung a little: the nonlinear run follows the hand-derived linear one.

    Exercises every coupling: sonde and canopy drag, the canopy's normal force and
    damping, the apparent masses with a11 != a33 (Kirchhoff force, Munk moment).
    """
    rho = 1.0
    p = dataclasses.replace(SONDE, canopy_damping_cmq=-0.4)
    v = steady_descent_rate_mps(p, rho)
    tb0, tp0 = 0.5, -0.3
    r = simulate_two_body(p, position_enu_m=(0, 0, 500.0), velocity_enu_mps=(0, 0, -v),
                          t_max_s=30.0, step_s=0.01, record_every=10, sonde_swing_deg=tb0,
                          canopy_swing_deg=tp0, **uniform_air(rho))
    a = _planar_linear_model(p, rho, v)
    s0 = np.array([0.0, math.radians(tb0), math.radians(tp0), 0.0, 0.0])
    lin = np.array([expm(a * t) @ s0 for t in r.time_s])
    sim_b = np.arcsin(r.sonde_axis_enu[:, 0])
    sim_p = np.arcsin(r.canopy_axis_enu[:, 0])
    amp = math.radians(tb0)
    assert np.max(np.abs(sim_b - lin[:, 1])) < 0.01 * amp
    assert np.max(np.abs(sim_p - lin[:, 2])) < 0.01 * amp
    assert np.max(np.abs(r.velocity_enu_mps[:, 0] - lin[:, 0])) < 0.01 * amp * v
    # the motion is out of the plane by round-off only, and it does move
    assert np.max(np.abs(r.sonde_axis_enu[:, 1])) < 1e-12
    assert np.ptp(sim_b) > amp


# -- conservation ----------------------------------------------------------------------

def _tumbling_state() -> np.ndarray:
    rng = np.random.default_rng(7)
    qb, qp = rng.normal(size=4), rng.normal(size=4)
    return np.concatenate([[1.0, -2.0, 300.0], [1.5, -0.5, 2.0], qb / np.linalg.norm(qb),
                           qp / np.linalg.norm(qp), [0.7, 2.5, -1.2], [-0.9, 0.6, 1.8]])


def _momenta(p: TwoBodyParams, r, rho: float = 0.0):
    """Linear and angular momentum (about the ENU origin) and kinetic energy of the
    bodies plus, when rho > 0, the fluid's impulse A u_a, B Omega_p (calm air)."""
    y = r.state
    o, vo = y[:, 0:3], y[:, 3:6]
    wb, wp = y[:, 14:17], y[:, 17:20]
    cb, cp = dcm(y[:, 6:10]), dcm(y[:, 10:14])
    P = np.zeros((len(y), 3))
    H = np.zeros((len(y), 3))
    E = np.zeros(len(y))
    for c, w, m, j, rr in ((cb, wb, p.sonde_mass_kg, p.sonde_inertia_kgm2,
                            p.o_to_sonde_cm_m),
                           (cp, wp, p.canopy_mass_kg, p.canopy_inertia_kgm2,
                            p.o_to_canopy_cm_m)):
        rr, j = np.asarray(rr), np.asarray(j)
        pos = o + c @ rr
        vel = vo + np.einsum("nij,nj->ni", c, np.cross(w, rr))
        P += m * vel
        H += m * np.cross(pos, vel) + np.einsum("nij,nj->ni", c, j * w)
        E += 0.5 * m * np.sum(vel * vel, 1) + 0.5 * np.sum(j * w * w, 1)
    if rho > 0.0:
        a11, a33, a44, a66 = p.apparent_masses(rho)
        amat, bmat = np.array([a11, a33, a33]), np.array([a44, a66, a66])
        ra = np.array([p.apparent_centre_m, 0.0, 0.0])
        pos = o + cp @ ra
        vel = vo + np.einsum("nij,nj->ni", cp, np.cross(wp, ra))
        u = np.einsum("nji,nj->ni", cp, vel)           # C_p^T v
        imp = np.einsum("nij,nj->ni", cp, amat * u)
        P += imp
        H += np.cross(pos, imp) + np.einsum("nij,nj->ni", cp, bmat * wp)
        E += 0.5 * np.sum(amat * u * u, 1) + 0.5 * np.sum(bmat * wp * wp, 1)
    return P, H, E


def _free_params(**kw) -> TwoBodyParams:
    return dataclasses.replace(SONDE, sonde_drag_area_m2=0.0, canopy_drag_coefficient=0.0,
                               canopy_normal_slope_per_rad=0.0, canopy_damping_cmq=0.0,
                               o_to_sonde_cm_m=(-1.5, 0.1, -0.05), **kw)


def _assert_conserved(P, H, E, rel=1e-8):
    assert np.max(np.linalg.norm(P - P[0], axis=1)) < rel * np.linalg.norm(P[0])
    assert np.max(np.linalg.norm(H - H[0], axis=1)) < rel * np.linalg.norm(H[0])
    assert np.max(np.abs(E - E[0])) < rel * E[0]


def test_tumbling_without_forces_conserves_momentum():
    """No drag, no apparent mass, no gravity: P, H and kinetic energy are conserved."""
    p = _free_params(k11=0.0, k33=0.0, k44=0.0, k66=0.0)
    r = simulate_two_body(p, state0=_tumbling_state(), g_mps2=0.0, t_max_s=10.0,
                          step_s=1e-3, record_every=50)
    P, H, E = _momenta(p, r)
    assert np.ptp(r.sonde_rate_radps[:, 0]) > 0.1          # the joint couples the bodies
    _assert_conserved(P, H, E)


def test_apparent_mass_terms_conserve_the_total_impulse():
    """Calm air of constant density, no drag, no gravity: bodies + fluid impulse
    (Kirchhoff) and the kinetic energy including the fluid's are conserved."""
    rho = 1.0
    p = _free_params(k11=0.3, k33=0.2, k44=0.05, k66=0.1,
                     canopy_inertia_kgm2=(0.5, 1.0, 1.2))
    r = simulate_two_body(p, state0=_tumbling_state(), g_mps2=0.0, t_max_s=10.0,
                          step_s=5e-4, record_every=100, **uniform_air(rho))
    P, H, E = _momenta(p, r, rho)
    _assert_conserved(P, H, E)
    # and the bodies alone do not conserve theirs: the fluid terms are active
    Pb, _, _ = _momenta(p, r)
    assert np.max(np.linalg.norm(Pb - Pb[0], axis=1)) > 1e-3 * np.linalg.norm(Pb[0])


# -- convergence, landing --------------------------------------------------------------

def test_landing_point_converges_with_the_step():
    """A 300 m drop through wind shear with an initial swing: halving the step moves the
    landing point by < 1 mm."""
    wind_h = np.array([0.0, 1000.0, 1200.0, 1400.0])
    wind_v = np.array([[2.0, 4.0, 7.0, 7.0], [0.0, -3.0, -1.0, 0.0], [0.0, 0.0, 0.0, 0.0]])
    site = 1000.0
    v0 = steady_descent_rate_mps(SONDE, rho_at(site + 300.0))
    runs = [simulate_two_body(SONDE, position_enu_m=(0, 0, 300.0),
                              velocity_enu_mps=(6.0, -1.5, -v0), site_altitude_m=site,
                              wind_h=wind_h, wind_v=wind_v, step_s=h, record_every=100,
                              sonde_swing_deg=8.0, canopy_swing_deg=-4.0,
                              swing_azimuth_deg=30.0)
            for h in (0.02, 0.01)]
    assert all(r.landed for r in runs)
    # the ground crossing is located on the step's interpolant (bisection, 2^-60 of a step)
    assert abs(runs[0].state[-1, 2]) < 1e-9 and runs[0].altitude_m[-1] == pytest.approx(
        site, abs=1e-9)
    moved = np.linalg.norm(runs[0].landing_point_enu_m - runs[1].landing_point_enu_m)
    assert moved < 1e-3
    assert abs(runs[0].landing_time_s - runs[1].landing_time_s) < 1e-3
    drift = runs[1].landing_point_enu_m
    assert drift[0] > 100.0 and drift[1] < -50.0      # carried by the wind


def test_full_descent_from_60_km_timing():
    """A meteorological sonde (0.8 kg, 5 m canopy, C_D0 0.75) from 60 km: steps, time."""
    v0 = steady_descent_rate_mps(SONDE, rho_at(60_000.0))
    r = simulate_two_body(SONDE, position_enu_m=(0, 0, 60_000.0),
                          velocity_enu_mps=(0, 0, -v0), step_s=0.05, record_every=200,
                          sonde_swing_deg=5.0, canopy_swing_deg=-3.0)
    assert r.landed
    print(f"\nfull descent 60 km -> ground: {r.landing_time_s:.0f} s simulated, "
          f"{r.n_steps} RK4 steps of {r.step_s} s, {r.wall_time_s:.2f} s wall, "
          f"{r.time_s.size} records, landing rate {r.descent_rate_mps[-1]:.3f} m/s")
    assert r.descent_rate_mps[-1] == pytest.approx(
        steady_descent_rate_mps(SONDE, rho_at(0.0)), rel=0.01)
    assert r.wall_time_s < 30.0


def test_rejects_a_start_below_ground():
    with pytest.raises(ValueError):
        simulate_two_body(SONDE, position_enu_m=(0, 0, -1.0), velocity_enu_mps=(0, 0, -1))
