"""The instantaneous impact point (IIP): where the vehicle would come down if its thrust
stopped now (docs/tracking.md has the derivation).

* :func:`vacuum_iip` -- in closed form: no atmosphere, the Kepler conic of the state's
  inertial position and velocity (the Earth's rotation added to the velocity relative to
  the Earth), met with the surface (the sphere of the Environment's Earth, or the WGS-84
  ellipsoid at the ground height: an iteration on the local radius), the ground turned
  under the conic during the time of flight. On the WGS-84 Earth, whose gravitation has
  J2, a first-order J2 correction is added: the conic's J2 acceleration taken as a
  velocity impulse at 16 Gauss-Legendre nodes of the arc, each impulse's effect on the
  impact point from the closed form's own derivative. On the flat Earth: the parabola.
* :func:`drag_iip` -- thrust cut now, then the project's own 6-DoF coast
  (``sim.ascent.simulate_from_state``, stopped at impact) of the vehicle without its
  motor (the mass left at the cut, the power-off drag), in the Environment's wind and
  atmosphere on its Earth.
* :func:`iip_covariance` -- a 6x6 state covariance taken to the ground (2x2, east/north
  at the impact point) through the vacuum IIP's Jacobian (central differences), and its
  ellipse.

States are :class:`TrackState`: the time since lift-off, the position and the velocity
relative to the Earth in the launch site's ENU frame (the simulator's frame,
``sim.rigid.InitialState``); :meth:`TrackState.from_ecef` and
:meth:`TrackState.from_geodetic` make one from ECEF or from a GNSS fix (latitude,
longitude, height and the velocity in the local east/north/up axes at the vehicle).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from enum import Enum

import numpy as np

from sounding_ros.env.earth import (
    GM_M3PS2,
    J2,
    OMEGA_EARTH_RADPS,
    SITE_ORIGIN_ECEF,
    SITE_R_ENU_TO_ECEF,
    WGS84_A_M,
    ecef_to_geodetic,
    enu_to_geodetic,
    geodetic_to_ecef,
    geodetic_to_enu,
)
from sounding_ros.env.environment import EarthModel, Environment
from sounding_ros.env.site import geodesic_distance_m
from sounding_ros.errors import FlightError
from sounding_ros.sim.ascent import (
    FlightOptions,
    FlightResult,
    InitialState,
    simulate_from_state,
)
from sounding_ros.sim.frames import attitude_dcm, quaternion_from_dcm
from sounding_ros.vehicle.rocket import MassProperties, Rocket

__all__ = ["TrackState", "IipStatus", "ImpactPoint", "GroundEllipse", "vacuum_iip",
           "drag_iip", "drag_fall", "iip_jacobian", "iip_covariance", "ground_ellipse",
           "J2_NODES", "MAX_FALL_S", "cut_motor", "impact_offset_en", "zero_aoa_state",
           "ground_impact"]

#: Gauss-Legendre nodes of the J2 correction's quadrature along the conic. The integrand
#: (the impact point's response to a velocity impulse, times the J2 acceleration) is
#: smooth over the arc; 16 nodes integrate a polynomial of degree 31 exactly, and
#: test/test_iip.py checks that 32 nodes move the impact point by under a millimetre.
J2_NODES = 16
#: the velocity step of the central differences (m/s) of the J2 correction's impulse
#: response: the impact point is a smooth function of the velocity on the scale of the
#: speed itself (km/s), so the truncation is ~(1/1000)^2 of the response, and the
#: round-off of a 6,400 km vector (~1e-9 m) over 2 m/s is far below a millimetre per m/s.
_IMPULSE_STEP_MPS = 1.0
#: the surface iteration stops when the local radius changes by less than this (m: a
#: micrometre, at the round-off of the 6,400 km vectors); each step shrinks the change
#: by ~3.4e-3 cot(flight-path angle) (docs/tracking.md, section 1), so 4-5 steps do for
#: any descent steeper than a degree and 30 leave room for a grazing one
_RADIUS_TOL_M = 1e-6
_RADIUS_ITERATIONS = 30
#: the IIP with drag gives up after this long a fall (s): a fall from a 1,500 km apogee,
#: beyond any sounding rocket's, takes under 20 minutes
MAX_FALL_S = 3600.0
#: central-difference steps of the IIP Jacobian: position (m), velocity (m/s). The IIP
#: moves by ~1 m per m and ~T (the time of flight, 1e2..1e3 s) per m/s; these steps keep
#: the truncation (second order, ~(step/scale)^2 with scales of 1e5 m and 1e3 m/s) below
#: 1e-8 and the round-off (1e-9 m over 2 steps) below 1e-8 of the derivatives.
JACOBIAN_STEP_M = 1.0
JACOBIAN_STEP_MPS = 0.01


class IipStatus(str, Enum):
    """How an IIP computation ended."""

    OK = "ok"
    NO_IMPACT = "no_impact"            # the conic does not meet the surface (orbit, escape)
    BELOW_SURFACE = "below_surface"    # the state is under the impact surface already
    FAILED = "failed"                  # the fall could not be computed (said in reason)

    def __str__(self) -> str:
        return self.value


@dataclass(frozen=True)
class TrackState:
    """A tracked state: the time since lift-off, the position (m) and the velocity
    relative to the Earth (m/s), both in the launch site's ENU frame on the
    Environment's Earth (``sim.rigid.InitialState``'s frame)."""

    time_s: float
    position_enu_m: tuple[float, float, float]
    velocity_enu_mps: tuple[float, float, float]

    def __post_init__(self) -> None:
        for name in ("position_enu_m", "velocity_enu_mps"):
            v = tuple(float(x) for x in getattr(self, name))
            if len(v) != 3 or not all(math.isfinite(x) for x in v):
                raise ValueError(f"TrackState.{name} = {v!r}: three finite numbers")
            object.__setattr__(self, name, v)
        if not math.isfinite(self.time_s):
            raise ValueError(f"TrackState.time_s = {self.time_s!r}: must be finite")
        object.__setattr__(self, "time_s", float(self.time_s))

    @property
    def vector(self) -> np.ndarray:
        """(east, north, up, v_east, v_north, v_up) as one array (m, m/s)."""
        return np.array(self.position_enu_m + self.velocity_enu_mps)

    @classmethod
    def from_vector(cls, time_s: float, x: np.ndarray) -> TrackState:
        x = np.asarray(x, float)
        return cls(time_s, (x[0], x[1], x[2]), (x[3], x[4], x[5]))

    @classmethod
    def from_ecef(cls, env: Environment, time_s: float, position_ecef_m,
                  velocity_ecef_mps) -> TrackState:
        """From an ECEF position and an Earth-relative velocity in ECEF axes (on the
        sphere: the sphere's Earth-centred, Earth-fixed axes)."""
        _refuse_flat(env, "an ECEF state")
        origin, rot = site_axes(env)
        p = rot.T @ (np.asarray(position_ecef_m, float) - origin)
        v = rot.T @ np.asarray(velocity_ecef_mps, float)
        return cls.from_vector(time_s, np.concatenate([p, v]))

    @classmethod
    def from_geodetic(cls, env: Environment, time_s: float, latitude_deg: float,
                      longitude_deg: float, height_m: float,
                      velocity_local_enu_mps=(0.0, 0.0, 0.0)) -> TrackState:
        """From a GNSS-like fix: latitude, longitude (deg; geodetic on WGS-84 and the
        flat Earth's tangent plane, geocentric on the sphere), the height (m) on the
        Environment's Earth and the velocity in the east/north/up axes at the vehicle
        (which turn away from the site's over the range: 1 deg per 111 km)."""
        lat, lon, h = float(latitude_deg), float(longitude_deg), float(height_m)
        vl = np.asarray(velocity_local_enu_mps, float)
        if env.earth.model is EarthModel.FLAT:
            e, n, u = geodetic_to_enu(env.site_frame(), lat, lon, h)
            return cls.from_vector(time_s, np.array([float(e), float(n), float(u), *vl]))
        r = _surface_point(env, lat, lon, h)
        rl = local_axes(math.radians(lat), math.radians(lon))
        return cls.from_ecef(env, time_s, r, rl @ vl)


@dataclass(frozen=True)
class ImpactPoint:
    """Where and when the vehicle would come down (``status`` OK), or why not."""

    status: IipStatus
    reason: str
    method: str                       # vacuum_kepler, vacuum_kepler_j2, vacuum_parabola, drag
    time_s: float                     # the state's time since lift-off
    impact_time_s: float = math.nan   # since lift-off
    latitude_deg: float = math.nan
    longitude_deg: float = math.nan
    east_m: float = math.nan          # in the site's ENU frame (its tangent plane)
    north_m: float = math.nan
    range_m: float = math.nan         # from the launcher along the Earth's surface
    j2_shift_m: float = 0.0           # the J2 correction's size (vacuum, WGS-84)

    @property
    def ok(self) -> bool:
        return self.status is IipStatus.OK

    @property
    def time_to_impact_s(self) -> float:
        return self.impact_time_s - self.time_s

    def summary(self) -> dict:
        def num(x: float) -> float | None:
            return None if not math.isfinite(x) else float(x)
        return {"status": self.status.value, "reason": self.reason, "method": self.method,
                "time_s": self.time_s, "impact_time_s": num(self.impact_time_s),
                "time_to_impact_s": num(self.time_to_impact_s),
                "latitude_deg": num(self.latitude_deg),
                "longitude_deg": num(self.longitude_deg), "east_m": num(self.east_m),
                "north_m": num(self.north_m), "range_m": num(self.range_m),
                "j2_shift_m": num(self.j2_shift_m)}


# -- frames -------------------------------------------------------------------------------

def _refuse_flat(env: Environment, what: str) -> None:
    if env.earth.model is EarthModel.FLAT:
        raise ValueError(f"{what} needs a round Earth; the Environment's Earth is flat")


def site_axes(env: Environment) -> tuple[np.ndarray, np.ndarray]:
    sf = env.site_frame()
    return (sf[SITE_ORIGIN_ECEF:SITE_ORIGIN_ECEF + 3].copy(),
            sf[SITE_R_ENU_TO_ECEF:SITE_R_ENU_TO_ECEF + 9].reshape(3, 3).copy())


def local_axes(lat_rad: float, lon_rad: float) -> np.ndarray:
    """Columns: east, north, up at a latitude (geodetic, or geocentric on a sphere)."""
    sl, cl, so, co = math.sin(lat_rad), math.cos(lat_rad), math.sin(lon_rad), math.cos(lon_rad)
    return np.array([[-so, -sl * co, cl * co], [co, -sl * so, cl * so], [0.0, cl, sl]])


def _surface_point(env: Environment, lat_deg: float, lon_deg: float,
                   h_m: float) -> np.ndarray:
    """ECEF of latitude/longitude/height on the Environment's (round) Earth."""
    lat, lon = math.radians(lat_deg), math.radians(lon_deg)
    if env.earth.model is EarthModel.SPHERE:
        r = env.earth.radius_m + h_m
        return np.array([r * math.cos(lat) * math.cos(lon), r * math.cos(lat) * math.sin(lon),
                         r * math.sin(lat)])
    return np.array(geodetic_to_ecef(lat, lon, h_m))


def _latlon_h(env: Environment, r_ecef: np.ndarray) -> tuple[float, float, float]:
    """(lat deg, lon deg, height m) of an ECEF point on the Environment's Earth."""
    x, y, z = (float(c) for c in r_ecef)
    if env.earth.model is EarthModel.SPHERE:
        rn = math.sqrt(x * x + y * y + z * z)
        return (math.degrees(math.asin(z / rn)), math.degrees(math.atan2(y, x)),
                rn - env.earth.radius_m)
    lat, lon, h = ecef_to_geodetic(x, y, z)
    return math.degrees(lat), math.degrees(lon), h


def _ecef_state(env: Environment, state: TrackState) -> tuple[np.ndarray, np.ndarray]:
    origin, rot = site_axes(env)
    return (origin + rot @ np.asarray(state.position_enu_m),
            rot @ np.asarray(state.velocity_enu_mps))


def _rotz(angle_rad: float, v: np.ndarray) -> np.ndarray:
    """The components of ``v`` in axes turned by ``angle_rad`` about z (an inertial
    vector seen from the Earth-fixed axes that turned that much since they coincided)."""
    c, s = math.cos(angle_rad), math.sin(angle_rad)
    return np.array([c * v[0] + s * v[1], -s * v[0] + c * v[1], v[2]])


def _range_m(env: Environment, lat_deg: float, lon_deg: float) -> float:
    s = env.site
    if env.earth.model is EarthModel.SPHERE:
        p1, p2 = math.radians(s.latitude_deg), math.radians(lat_deg)
        dl = math.radians(lon_deg - s.longitude_deg)
        hav = (math.sin((p2 - p1) / 2) ** 2
               + math.cos(p1) * math.cos(p2) * math.sin(dl / 2) ** 2)
        return 2.0 * env.earth.radius_m * math.asin(min(1.0, math.sqrt(hav)))
    return geodesic_distance_m(s.latitude_deg, s.longitude_deg, lat_deg, lon_deg)


# -- the Kepler conic ---------------------------------------------------------------------

@dataclass(frozen=True)
class _Conic:
    """An elliptic conic from (r0, v0), inertial: the elements the closed form uses."""

    r0: np.ndarray
    v0: np.ndarray
    a_m: float
    e: float
    e0_rad: float          # eccentric anomaly now, in [0, 2 pi)

    @property
    def mean_motion(self) -> float:
        return math.sqrt(GM_M3PS2 / self.a_m ** 3)

    def anomaly_time_s(self, e_rad: float) -> float:
        """Time from now to eccentric anomaly ``e_rad`` (>= e0) by Kepler's equation."""
        return ((e_rad - self.e * math.sin(e_rad)) - (self.e0_rad - self.e * math.sin(
            self.e0_rad))) / self.mean_motion

    def state_at(self, e_rad: float) -> tuple[np.ndarray, np.ndarray, float]:
        """(r, v, t from now) at eccentric anomaly ``e_rad``: the f and g functions."""
        a, r0n = self.a_m, float(np.linalg.norm(self.r0))
        de = e_rad - self.e0_rad
        t = self.anomaly_time_s(e_rad)
        f = 1.0 - a / r0n * (1.0 - math.cos(de))
        g = t - math.sqrt(a ** 3 / GM_M3PS2) * (de - math.sin(de))
        r = f * self.r0 + g * self.v0
        rn = float(np.linalg.norm(r))
        fdot = -math.sqrt(GM_M3PS2 * a) * math.sin(de) / (rn * r0n)
        gdot = 1.0 - a / rn * (1.0 - math.cos(de))
        return r, fdot * self.r0 + gdot * self.v0, t


def _conic(r0: np.ndarray, v0: np.ndarray) -> _Conic | str:
    """The ellipse of (r0, v0), or why there is none to fall on."""
    rn, v2 = float(np.linalg.norm(r0)), float(v0 @ v0)
    energy = 0.5 * v2 - GM_M3PS2 / rn
    if energy >= 0.0:
        return (f"escape: the specific orbital energy {energy:.6g} J/kg is not negative "
                "(a hyperbola or a parabola, not handled)")
    a = -GM_M3PS2 / (2.0 * energy)
    rv = float(r0 @ v0)
    ecos = 1.0 - rn / a                       # e cos E
    esin = rv / math.sqrt(GM_M3PS2 * a)       # e sin E
    e = math.hypot(ecos, esin)
    if e < 1e-12:
        return "a circular orbit: it never comes down"
    return _Conic(r0, v0, a, e, math.atan2(esin, ecos) % (2.0 * math.pi))


def _impact_anomaly(conic: _Conic, radius_m: float) -> float | str:
    """The eccentric anomaly where the conic comes down through ``radius_m``."""
    c = (1.0 - radius_m / conic.a_m) / conic.e
    if c >= 1.0:
        return (f"no impact: the perigee radius {conic.a_m * (1.0 - conic.e):,.0f} m is above "
                f"the surface ({radius_m:,.0f} m): an orbit")
    if c <= -1.0:
        return "the whole conic lies under the surface"
    return 2.0 * math.pi - math.acos(c)


def _kepler_fall(env: Environment, r0: np.ndarray, v0: np.ndarray,
                 ground_m: float) -> tuple[np.ndarray, float] | tuple[IipStatus, str]:
    """(impact ECEF at the impact time, time of flight), or (status, reason). ``r0``,
    ``v0``: inertial, in the axes of ECEF now."""
    conic = _conic(r0, v0)
    if isinstance(conic, str):
        if conic.startswith("escape") and float(r0 @ v0) < 0.0:
            return IipStatus.FAILED, ("a hyperbolic descent (faster than the escape "
                                      "speed, coming down): not handled")
        return IipStatus.NO_IMPACT, conic
    lat, lon, h_now = _latlon_h(env, r0)
    if h_now < ground_m - 1e-6:
        return IipStatus.BELOW_SURFACE, (f"the state is {ground_m - h_now:.3f} m under the "
                                         f"impact surface ({ground_m:g} m)")
    radius = float(np.linalg.norm(_surface_point(env, lat, lon, ground_m)))
    omega = OMEGA_EARTH_RADPS if env.earth.rotating else 0.0
    for _ in range(_RADIUS_ITERATIONS):
        e_imp = _impact_anomaly(conic, radius)
        if isinstance(e_imp, str):
            return IipStatus.NO_IMPACT, e_imp
        r_i, _, tof = conic.state_at(e_imp)
        r_fixed = _rotz(omega * tof, r_i)
        if env.earth.model is EarthModel.SPHERE:
            return r_fixed, tof
        # the ellipsoid: the radius of the ground (height ground_m) under the point found
        lat, lon, _ = _latlon_h(env, r_fixed)
        new = float(np.linalg.norm(_surface_point(env, lat, lon, ground_m)))
        if abs(new - radius) < _RADIUS_TOL_M:
            return r_fixed, tof
        radius = new
    return IipStatus.FAILED, (f"the surface iteration did not settle in "
                              f"{_RADIUS_ITERATIONS} steps")


def _inertial(env: Environment, r: np.ndarray, v_rel: np.ndarray) -> np.ndarray:
    """The inertial velocity (axes of ECEF now) of an Earth-relative one."""
    omega = OMEGA_EARTH_RADPS if env.earth.rotating else 0.0
    return v_rel + np.cross([0.0, 0.0, omega], r)


def _j2_acceleration(r: np.ndarray) -> np.ndarray:
    """The J2 part of the gravitation (m/s^2) at ``r``: the gradient of
    -GM/r J2 (a/r)^2 (3 sin^2(phi) - 1) / 2, the field of ``env.earth.gravity_j2_ecef``
    without its point mass. Zonal, so the same in inertial and Earth-fixed axes that
    share the z axis."""
    x, y, z = (float(c) for c in r)
    r2 = x * x + y * y + z * z
    k = -1.5 * J2 * GM_M3PS2 * WGS84_A_M ** 2 / (r2 * r2 * math.sqrt(r2))
    s2 = z * z / r2
    return np.array([k * x * (1.0 - 5.0 * s2), k * y * (1.0 - 5.0 * s2),
                     k * z * (3.0 - 5.0 * s2)])


def _j2_correction(env: Environment, r0: np.ndarray, v0: np.ndarray, r_imp: np.ndarray,
                   ground_m: float, nodes: int) -> tuple[np.ndarray, float] | str:
    """First-order change of the impact point (ECEF at the impact time) and of the time
    of flight from the J2 acceleration along the conic from (r0, v0) to its impact
    ``r_imp`` (docs/tracking.md, section 3): the J2 acceleration at each Gauss-Legendre
    node of the arc (in eccentric anomaly) as a velocity impulse, its effect on the
    closed-form impact by a central difference."""
    conic = _conic(r0, v0)
    assert not isinstance(conic, str)
    omega = OMEGA_EARTH_RADPS if env.earth.rotating else 0.0
    # the arc's end: the impact anomaly on the settled surface radius
    e_end = _impact_anomaly(conic, float(np.linalg.norm(r_imp)))
    assert not isinstance(e_end, str)
    x, w = np.polynomial.legendre.leggauss(nodes)
    e_lo = conic.e0_rad
    half = 0.5 * (e_end - e_lo)
    d_r = np.zeros(3)
    d_t = 0.0
    for xk, wk in zip(x, w):
        ek = e_lo + half * (xk + 1.0)
        rk, vk, tk = conic.state_at(ek)
        dt_de = (1.0 - conic.e * math.cos(ek)) / conic.mean_motion   # dt/dE
        acc = _j2_acceleration(rk)
        mag = float(np.linalg.norm(acc))
        u = acc / mag
        h = _IMPULSE_STEP_MPS
        # the node's state in the axes of ECEF at tk, where the fall from it starts
        rk_f, vk_f = _rotz(omega * tk, rk), _rotz(omega * tk, vk)
        ends = []
        for sgn in (1.0, -1.0):
            out = _kepler_fall(env, rk_f, vk_f + sgn * h * _rotz(omega * tk, u), ground_m)
            if not isinstance(out[0], np.ndarray):
                return f"the J2 correction's fall from a node failed: {out[1]}"
            ends.append((out[0], tk + float(out[1])))
        dr = (ends[0][0] - ends[1][0]) / (2.0 * h)
        dtt = (ends[0][1] - ends[1][1]) / (2.0 * h)
        d_r += wk * half * dt_de * mag * dr
        d_t += wk * half * dt_de * mag * dtt
    return d_r, d_t


# -- the vacuum IIP -----------------------------------------------------------------------

def _finish(env: Environment, state: TrackState, method: str, r_fixed: np.ndarray,
            impact_time_s: float, j2_shift_m: float = 0.0,
            ground_m: float | None = None) -> ImpactPoint:
    lat, lon, _ = _latlon_h(env, r_fixed)
    if ground_m is not None:        # on the surface exactly (a first-order shift off it)
        r_fixed = _surface_point(env, lat, lon, ground_m)
    origin, rot = site_axes(env)
    enu = rot.T @ (r_fixed - origin)
    return ImpactPoint(IipStatus.OK, "", method, state.time_s, impact_time_s, lat, lon,
                       float(enu[0]), float(enu[1]), _range_m(env, lat, lon), j2_shift_m)


def _ground(env: Environment, ground_altitude_m: float | None) -> float:
    return env.site.altitude_m if ground_altitude_m is None else float(ground_altitude_m)


def vacuum_iip(state: TrackState, env: Environment, *,
               ground_altitude_m: float | None = None, j2: bool | None = None,
               j2_nodes: int = J2_NODES) -> ImpactPoint:
    """The impact point of a thrust cut now, without the atmosphere, in closed form.

    ``ground_altitude_m``: the height of the impact surface (None: the site's, as the
    simulator's impact). ``j2``: add the first-order J2 correction (None: on the WGS-84
    Earth, whose gravitation has J2; the sphere's has none)."""
    ground = _ground(env, ground_altitude_m)
    if env.earth.model is EarthModel.FLAT:
        return _parabola(state, env, ground)
    r_fixed0, v_rel = _ecef_state(env, state)
    v_in = _inertial(env, r_fixed0, v_rel)
    out = _kepler_fall(env, r_fixed0, v_in, ground)
    if not isinstance(out[0], np.ndarray):
        return ImpactPoint(out[0], str(out[1]), "vacuum_kepler", state.time_s)
    r_imp, tof = out[0], float(out[1])
    use_j2 = env.earth.model is EarthModel.WGS84 if j2 is None else j2
    if not use_j2:
        return _finish(env, state, "vacuum_kepler", r_imp, state.time_s + tof)
    corr = _j2_correction(env, r_fixed0, v_in, r_imp, ground, j2_nodes)
    if isinstance(corr, str):
        return ImpactPoint(IipStatus.FAILED, corr, "vacuum_kepler_j2", state.time_s)
    d_r, d_t = corr
    return _finish(env, state, "vacuum_kepler_j2", r_imp + d_r, state.time_s + tof + d_t,
                   float(np.linalg.norm(d_r)), ground)


def _parabola(state: TrackState, env: Environment, ground: float) -> ImpactPoint:
    """The flat Earth: constant gravity, no rotation (the parabola)."""
    g = env.earth.gravity_mps2
    (e, n, u), (ve, vn, vu) = state.position_enu_m, state.velocity_enu_mps
    dz = u - (ground - env.site.altitude_m)
    if dz < -1e-6:
        return ImpactPoint(IipStatus.BELOW_SURFACE, f"the state is {-dz:.3f} m under the "
                           f"ground ({ground:g} m)", "vacuum_parabola", state.time_s)
    if g <= 0.0:
        return ImpactPoint(IipStatus.NO_IMPACT, "no gravity: it never comes down",
                           "vacuum_parabola", state.time_s)
    tof = (vu + math.sqrt(vu * vu + 2.0 * g * max(dz, 0.0))) / g
    ei, ni = e + ve * tof, n + vn * tof
    lat, lon, _ = enu_to_geodetic(env.site_frame(), ei, ni, ground - env.site.altitude_m)
    return ImpactPoint(IipStatus.OK, "", "vacuum_parabola", state.time_s,
                       state.time_s + tof, float(lat), float(lon), ei, ni, math.hypot(ei, ni))


# -- the IIP with drag --------------------------------------------------------------------

def cut_motor(rocket: Rocket, time_s: float) -> Rocket:
    """The vehicle with its thrust cut at ``time_s`` since lift-off: no motor, and the
    mass, centre of mass and inertia it has then kept (the propellant not burnt stays on
    board; after burnout that is the burnt-out vehicle). It then flies the power-off
    axial force (a rocket without a motor has no other)."""
    if rocket.staged:
        raise FlightError(f"rocket {rocket.name!r} has lower stages: the IIP with drag "
                          "flies a single stage (cut the stack to the stage flying)")
    m, cm, inertia = rocket.mass_state(np.array([max(time_s, 0.0)]))
    mp = MassProperties(float(m[0]), float(m[0]), float(cm[0]), float(cm[0]),
                        np.array(inertia[0]), np.array(inertia[0]))
    return replace(rocket, motor=None, mass=mp)


def zero_aoa_state(state: TrackState, env: Environment,
                   altitude_m: float | None = None) -> InitialState:
    """A tracked state as a 6-DoF free-flight state: the body's axis along the velocity
    through the air (a tracker knows no attitude: zero angle of attack), not turning.

    Parameters
    ----------
    state : TrackState
        Position and Earth-relative velocity in the site's ENU frame.
    env : Environment
        Its wind gives the air's velocity.
    altitude_m : float, optional
        The state's altitude (m above MSL) when the caller has it.

    Returns
    -------
    InitialState
        For ``simulate_from_state`` and ``simulate_mission_from_state``; straight up
        when the vehicle does not move through the air.
    """
    p = np.asarray(state.position_enu_m)
    v = np.asarray(state.velocity_enu_mps)
    alt = float(env.enu_to_latlon(p[0], p[1], p[2])[2]) if altitude_m is None \
        else float(altitude_m)
    air = v - env.wind_enu(alt).reshape(-1)[:3]
    speed = float(np.linalg.norm(air))
    if speed > 1e-9:
        elev = math.degrees(math.asin(max(-1.0, min(1.0, air[2] / speed))))
        azim = math.degrees(math.atan2(air[0], air[1]))
    else:
        elev, azim = 90.0, 0.0
    q = quaternion_from_dcm(attitude_dcm(elev, azim))
    return InitialState(state.time_s, state.position_enu_m, state.velocity_enu_mps,
                        (float(q[0]), float(q[1]), float(q[2]), float(q[3])),
                        (0.0, 0.0, 0.0))


def drag_iip(rocket: Rocket, state: TrackState, env: Environment, *,
             options: FlightOptions | None = None,
             ground_altitude_m: float | None = None,
             max_fall_s: float = MAX_FALL_S) -> ImpactPoint:
    """The impact point of a thrust cut now, then the fall with drag in the wind.

    The project's 6-DoF coast (``simulate_from_state``) of :func:`cut_motor`'s vehicle
    from the state, the body's axis along the velocity through the air (a tracker knows
    no attitude: the vehicle is taken as flying at zero angle of attack, not turning),
    stopped at the impact surface. ``options``: the flight's tolerances (its stop, start
    and end are set here)."""
    return drag_fall(rocket, state, env, options=options,
                     ground_altitude_m=ground_altitude_m, max_fall_s=max_fall_s)[0]


def drag_fall(rocket: Rocket, state: TrackState, env: Environment, *,
              options: FlightOptions | None = None,
              ground_altitude_m: float | None = None,
              max_fall_s: float = MAX_FALL_S) -> tuple[ImpactPoint, FlightResult | None]:
    """:func:`drag_iip` and the fall it flew (None when it flew none)."""
    ground = _ground(env, ground_altitude_m)
    cut = cut_motor(rocket, state.time_s)
    p = np.asarray(state.position_enu_m)
    alt = float(env.enu_to_latlon(p[0], p[1], p[2])[2])
    if alt < ground - 1e-6:
        return ImpactPoint(IipStatus.BELOW_SURFACE, f"the state is {ground - alt:.3f} m "
                           f"under the impact surface ({ground:g} m)", "drag",
                           state.time_s), None
    init = zero_aoa_state(state, env, alt)
    opts = replace(options or FlightOptions(), stop="impact", separation_trigger=None,
                   t_max_s=state.time_s + max_fall_s, ground_altitude_m=ground,
                   q_crossings_pa=(), observables=False)
    res = simulate_from_state(cut, init, env, options=opts)
    imp = res.event("impact")
    if imp is None:
        return ImpactPoint(IipStatus.FAILED, f"the fall did not reach the ground in "
                           f"{max_fall_s:g} s ({res.status})", "drag", state.time_s), res
    return ground_impact(env, state.time_s, float(imp.time_s), imp.state[0:3]), res


def ground_impact(env: Environment, time_s: float, impact_time_s: float,
                  position_enu_m, method: str = "drag") -> ImpactPoint:
    """The impact point of a fall that reached the ground at ``position_enu_m`` (site
    ENU, m) at ``impact_time_s``, flown from the state of ``time_s``: its latitude,
    longitude and range from the launcher along the ground (the Earth model's)."""
    e, n, u = (float(c) for c in position_enu_m)
    lat, lon, _ = env.enu_to_latlon(e, n, u)
    lat, lon = float(lat), float(lon)
    rng = (math.hypot(e, n) if env.earth.model is EarthModel.FLAT
           else _range_m(env, lat, lon))
    return ImpactPoint(IipStatus.OK, "", method, time_s, float(impact_time_s), lat, lon,
                       e, n, rng)


# -- the covariance -----------------------------------------------------------------------

@dataclass(frozen=True)
class GroundEllipse:
    """A 2x2 ground covariance (east, north at the impact point, m^2) and its 1-sigma
    ellipse: the semi-axes (m) and the major axis's azimuth (deg from north, east
    positive, in [0, 180))."""

    covariance_m2: np.ndarray
    sigma_major_m: float
    sigma_minor_m: float
    major_azimuth_deg: float


def ground_ellipse(cov_en: np.ndarray) -> GroundEllipse:
    """The ellipse of a 2x2 east/north covariance."""
    c = 0.5 * (np.asarray(cov_en, float) + np.asarray(cov_en, float).T)
    w, vec = np.linalg.eigh(c)
    major = vec[:, 1]
    az = math.degrees(math.atan2(major[0], major[1])) % 180.0
    return GroundEllipse(c, math.sqrt(max(w[1], 0.0)), math.sqrt(max(w[0], 0.0)), az)


def impact_offset_en(env: Environment, point: ImpactPoint, ref: ImpactPoint,
                     ground_m: float) -> np.ndarray:
    """East/north (m) of ``point`` from ``ref`` in the local axes at ``ref`` (its
    tangent plane), both on the impact surface of height ``ground_m``."""
    if env.earth.model is EarthModel.FLAT:
        return np.array([point.east_m - ref.east_m, point.north_m - ref.north_m])
    p = _surface_point(env, point.latitude_deg, point.longitude_deg, ground_m)
    p0 = _surface_point(env, ref.latitude_deg, ref.longitude_deg, ground_m)
    axes = local_axes(math.radians(ref.latitude_deg), math.radians(ref.longitude_deg))
    d = axes.T @ (p - p0)
    return d[:2]


def iip_jacobian(state: TrackState, env: Environment, *,
                 ground_altitude_m: float | None = None,
                 j2: bool | None = None) -> tuple[ImpactPoint, np.ndarray]:
    """(the vacuum IIP, its 2x6 Jacobian): east/north (m, local axes at the IIP) per
    site-ENU position (m) and velocity (m/s), by central differences."""
    ref = vacuum_iip(state, env, ground_altitude_m=ground_altitude_m, j2=j2)
    if not ref.ok:
        raise FlightError(f"no vacuum IIP to take the covariance to: {ref.status}: "
                          f"{ref.reason}")
    x0 = state.vector
    jac = np.empty((2, 6))
    for k in range(6):
        h = JACOBIAN_STEP_M if k < 3 else JACOBIAN_STEP_MPS
        cols = []
        for sgn in (1.0, -1.0):
            x = x0.copy()
            x[k] += sgn * h
            pt = vacuum_iip(TrackState.from_vector(state.time_s, x), env,
                            ground_altitude_m=ground_altitude_m, j2=j2)
            if not pt.ok:
                raise FlightError(f"the vacuum IIP's Jacobian: a step of state "
                                  f"component {k} gives no impact ({pt.reason})")
            cols.append(impact_offset_en(env, pt, ref, _ground(env, ground_altitude_m)))
        jac[:, k] = (cols[0] - cols[1]) / (2.0 * h)
    return ref, jac


def iip_covariance(state: TrackState, covariance: np.ndarray, env: Environment, *,
                   ground_altitude_m: float | None = None,
                   j2: bool | None = None) -> tuple[ImpactPoint, GroundEllipse]:
    """The vacuum IIP and the ground ellipse of a 6x6 state covariance (site-ENU
    position m, velocity m/s): J P J^T with :func:`iip_jacobian`'s J. Linear: right for
    a covariance small against the scales on which the IIP bends (the Monte Carlo check
    of test/test_iip.py). Used for the IIP with drag too, the vacuum Jacobian is an
    approximation there (the drag's sensitivities differ: it shortens the fall)."""
    p = np.asarray(covariance, float)
    if p.shape != (6, 6) or not np.all(np.isfinite(p)):
        raise ValueError(f"covariance: a finite 6x6 matrix, got shape {p.shape}")
    ref, jac = iip_jacobian(state, env, ground_altitude_m=ground_altitude_m, j2=j2)
    return ref, ground_ellipse(jac @ (0.5 * (p + p.T)) @ jac.T)
