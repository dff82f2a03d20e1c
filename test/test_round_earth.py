"""The round Earth (``Earth.sphere``): a sphere of the mean radius with inverse-square
gravity, rotating or not, against analytic truth.

A point mass in vacuum (the kernels' point-mass model with no drag area) on the
non-rotating sphere keeps its energy ``v^2/2 - GM/r`` and its angular momentum ``r x v``
(the frame is inertial); on a circular orbit it comes back to its start after
``2 pi sqrt(r^3 / GM)``. On the rotating sphere the frame turns: the Jacobi integral
``v^2/2 - GM/r - |omega x r|^2 / 2`` of the relative motion is what is conserved.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from sounding_ros.env.earth import (GM_M3PS2, MEAN_RADIUS_M, OMEGA_EARTH_RADPS,
                                    SITE_ORIGIN_ECEF, SITE_R_ENU_TO_ECEF,
                                    sphere_enu_to_latlon)
from sounding_ros.env.environment import Earth, EarthModel, Environment
from sounding_ros.env.site import LaunchSite
from sounding_ros.sim import kernels
from sounding_ros.sim.ascent import FlightOptions, _context, simulate
from sounding_ros.sim.mission import simulate_mission
from sounding_ros.vehicle.rocket import load_rocket

core = kernels.core
SITE = LaunchSite(latitude_deg=35.0, longitude_deg=20.0, altitude_m=0.0)


def _fly_point(earth: Earth, y0, t_end: float, rtol: float = 1e-11):
    """A drag-free point mass from ENU state y0 (m, m/s) for t_end seconds."""
    env = Environment(site=SITE, earth=earth)
    ctx = _context(load_rocket("paper"), env)
    ctx.par[core.PAR_MASS], ctx.par[core.PAR_CDA] = 1.0, 0.0
    ts, ys, *_ = core.integrate(
        core.MODEL_POINT, 0.0, np.asarray(y0, float), t_end, rtol, np.full(6, 1e-9),
        60.0, 1e-2, np.zeros(0, np.int64), np.zeros(0), np.zeros(0, np.int64),
        np.zeros(0, np.int64), np.zeros(0, np.bool_), 5_000_000, *ctx.args())
    return ts, ys, ctx.site


def _from_centre(site, enu: np.ndarray) -> np.ndarray:
    """ENU points (N, 3) as vectors from the Earth's centre, in the site's ENU axes."""
    rot = site[SITE_R_ENU_TO_ECEF:SITE_R_ENU_TO_ECEF + 9].reshape(3, 3)
    centre = -rot.T @ site[SITE_ORIGIN_ECEF:SITE_ORIGIN_ECEF + 3]
    return enu - centre


def test_the_sphere_is_chosen_in_the_environment():
    assert Environment(site=SITE, earth="sphere").earth == Earth(EarthModel.SPHERE)
    inertial = Environment(site=SITE, earth="sphere_inertial").earth
    assert inertial.model is EarthModel.SPHERE and not inertial.rotating
    assert inertial.name == "sphere_inertial"
    assert not Earth.flat().rotating
    with pytest.raises(ValueError, match="always rotates"):
        Earth(EarthModel.WGS84, rotating=False)
    with pytest.raises(ValueError, match="sphere_inertial"):
        Earth.named("round")


def test_energy_and_angular_momentum_are_kept_in_vacuum():
    """An elliptic arc 300 km up on the non-rotating sphere, 2 h of flight."""
    r0 = MEAN_RADIUS_M + 300e3
    v0 = 1.03 * math.sqrt(GM_M3PS2 / r0)        # perigee here, apogee ~1,200 km up
    y0 = [0.0, 0.0, 300e3, v0 * 0.8, v0 * 0.55, 150.0]      # heading NE, climbing
    ts, ys, site = _fly_point(Earth.sphere(rotating=False), y0, 7200.0)
    r = _from_centre(site, ys[:, :3])
    v = ys[:, 3:6]
    rn = np.linalg.norm(r, axis=1)
    assert rn.min() > MEAN_RADIUS_M + 50e3                      # it stayed in orbit
    energy = 0.5 * np.einsum("ij,ij->i", v, v) - GM_M3PS2 / rn
    np.testing.assert_allclose(energy, energy[0], rtol=1e-9)
    h = np.cross(r, v)
    np.testing.assert_allclose(h, np.broadcast_to(h[0], h.shape),
                               rtol=0, atol=1e-9 * np.linalg.norm(h[0]))


def test_a_circular_orbit_comes_back_after_its_period():
    r0 = MEAN_RADIUS_M + 400e3
    period = 2 * math.pi * math.sqrt(r0 ** 3 / GM_M3PS2)
    y0 = [0.0, 0.0, 400e3, 0.0, math.sqrt(GM_M3PS2 / r0), 0.0]   # due north
    ts, ys, site = _fly_point(Earth.sphere(rotating=False), y0, period)
    assert ts[-1] == pytest.approx(period)
    assert np.linalg.norm(ys[-1, :3] - y0[:3]) < 1.0             # back within 1 m
    rn = np.linalg.norm(_from_centre(site, ys[:, :3]), axis=1)
    np.testing.assert_allclose(rn, r0, atol=0.5)                  # circular all the way
    # half-way round it is over the antipode of where it started (latitude -35, lon 200)
    ts, ys, site = _fly_point(Earth.sphere(rotating=False), y0, period / 2)
    lat, lon, h = sphere_enu_to_latlon(site, *ys[-1, :3])
    assert float(lat) == pytest.approx(-SITE.latitude_deg, abs=0.05)
    assert float(lon) % 360 == pytest.approx((SITE.longitude_deg + 180) % 360, abs=0.05)


def test_the_rotating_sphere_keeps_the_jacobi_integral():
    """In the turning frame (Coriolis, centrifugal) the relative energy with the
    centrifugal potential (the Jacobi integral) is conserved, and so are the inertial
    energy and angular momentum (the sphere's field is the same in every orientation);
    the relative energy without the centrifugal term is not."""
    r0 = MEAN_RADIUS_M + 300e3
    y0 = [0.0, 0.0, 300e3, 0.0, 0.9 * math.sqrt(GM_M3PS2 / r0), 0.0]
    ts, ys, site = _fly_point(Earth.sphere(rotating=True), y0, 3000.0)
    r = _from_centre(site, ys[:, :3])
    v = ys[:, 3:6]
    lat = math.radians(SITE.latitude_deg)
    omega = OMEGA_EARTH_RADPS * np.array([0.0, math.cos(lat), math.sin(lat)])
    wr = np.cross(omega, r)
    rn = np.linalg.norm(r, axis=1)
    jacobi = (0.5 * np.einsum("ij,ij->i", v, v) - GM_M3PS2 / rn
              - 0.5 * np.einsum("ij,ij->i", wr, wr))
    np.testing.assert_allclose(jacobi, jacobi[0], rtol=1e-9)
    v_inertial = v + wr
    e_inertial = 0.5 * np.einsum("ij,ij->i", v_inertial, v_inertial) - GM_M3PS2 / rn
    np.testing.assert_allclose(e_inertial, e_inertial[0], rtol=1e-9)
    lz = np.cross(r, v_inertial) @ (omega / OMEGA_EARTH_RADPS)    # about the spin axis
    np.testing.assert_allclose(lz, lz[0], rtol=1e-9)
    e_relative = 0.5 * np.einsum("ij,ij->i", v, v) - GM_M3PS2 / rn
    assert np.ptp(e_relative) > 1e4 * np.ptp(jacobi)


def test_a_rocket_flies_the_whole_mission_on_both_spheres():
    """The paper's rocket on the sphere lands near where it lands on WGS-84 (the figures
    differ by the ellipsoid, J2 and the centrifugal tilt of gravity on a sphere), and
    the Earth's rotation moves the motor's landing by the Coriolis drift."""
    rocket = load_rocket("paper")
    out = {}
    for name in ("wgs84", "sphere", "sphere_inertial"):
        env = Environment(site=SITE, earth=name)
        out[name] = simulate_mission(rocket, env).summary()
    for name in ("sphere", "sphere_inertial"):
        s, w = out[name], out["wgs84"]
        assert s["apogee_altitude_m"] == pytest.approx(w["apogee_altitude_m"], rel=5e-3)
        assert s["earth_model"] == name
        for body in ("sonde", "motor"):
            a, b = s[f"{body}_landing"], w[f"{body}_landing"]
            drift = math.hypot(b["east_m"], b["north_m"])
            assert math.hypot(a["east_m"] - b["east_m"],
                              a["north_m"] - b["north_m"]) < 0.1 * drift + 2000.0, body
    rot, fix = out["sphere"]["motor_landing"], out["sphere_inertial"]["motor_landing"]
    assert math.hypot(rot["east_m"] - fix["east_m"], rot["north_m"] - fix["north_m"]) > 200
    # the landing's latitude/longitude are the sphere's: the ENU point taken from the
    # site on the sphere (built here from its definition) and its geocentric latitude,
    # not the WGS-84 geodetic one of the same ENU point (~0.002 deg apart out there)
    env = Environment(site=SITE, earth="sphere")
    land = out["sphere"]["motor_landing"]
    m = simulate_mission(rocket, env)
    e, n, u = m.motor.position_enu_m[-1]
    phi, lam = math.radians(SITE.latitude_deg), math.radians(SITE.longitude_deg)
    east = np.array([-math.sin(lam), math.cos(lam), 0.0])
    north = np.array([-math.sin(phi) * math.cos(lam), -math.sin(phi) * math.sin(lam),
                      math.cos(phi)])
    up = np.array([math.cos(phi) * math.cos(lam), math.cos(phi) * math.sin(lam),
                   math.sin(phi)])
    x = (MEAN_RADIUS_M + SITE.altitude_m) * up + e * east + n * north + u * up
    lat = math.degrees(math.asin(x[2] / np.linalg.norm(x)))
    lon = math.degrees(math.atan2(x[1], x[0]))
    assert land["lat_deg"] == pytest.approx(lat, abs=1e-9)
    assert land["lon_deg"] == pytest.approx(lon, abs=1e-9)
    geodetic = Environment(site=SITE).enu_to_latlon(e, n, u)
    assert abs(float(geodetic[0]) - lat) > 1e-4


def test_vacuum_ballistics_of_a_rocket_on_the_flat_limit():
    """Near the pad the sphere and the flat Earth agree (curvature matters downrange)."""
    rocket = load_rocket("paper")
    a = simulate(rocket, Environment(site=SITE, earth="sphere_inertial"),
                 options=FlightOptions(t_max_s=5.0))
    b = simulate(rocket, Environment(site=SITE, earth=Earth.flat(
        GM_M3PS2 / MEAN_RADIUS_M ** 2)), options=FlightOptions(t_max_s=5.0))
    assert np.linalg.norm(a.state[-1, :3] - b.state[-1, :3]) < 1.0
