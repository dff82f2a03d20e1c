"""An extended Kalman filter over GNSS fixes, and the IIP series a range safety officer
watches (docs/tracking.md, section 5: why an EKF).

State: the position (m) and the Earth-relative velocity (m/s) in the launch site's ENU
frame (``iip.TrackState``), with its 6x6 covariance. Process model: a point mass on the
Environment's Earth (its gravitation, Coriolis and centrifugal terms in the Earth-fixed
frame), the drag of the rocket's axial-force coefficient (power-on while the motor
burns, power-off after) in the Environment's air and wind, and while the a-priori motor
burns its thrust (the test-stand curve corrected for the ambient pressure at the
nozzle), with the mass of ``Rocket.mass_state``: along the launcher's axis on the rail
(where only the acceleration along the rail acts) and below ``LOW_SPEED_MPS`` through
the air, else along the velocity through the air (zero angle of attack). Fourth-order
Runge-Kutta steps of at most
``MAX_STEP_S``; the transition matrix from the model's Jacobian (central differences)
along the propagation, I + F h + (F h)^2 / 2 a piece. Fixes before lift-off are not
filtered (the point mass has no launcher to stand on).

Process noise: white acceleration noise of density ``q = sigma_a^2 * tau``, with
``sigma_a`` the model's acceleration error (in the burn the a-priori thrust
acceleration's, derived from config/uncertainty.yaml's thrust level, burn time, lift-off
mass and misalignment; the drag's 5 %; a floor for what the point mass leaves out) and
``tau`` its assumed correlation time. After ``REINIT_OUTLIERS`` measurements in a row
gated, the online filter starts again from them (``Outcome.REINITIALISED``).

Measurement: each fix's position (and velocity, when it has one), its sigmas or the
defaults; or a radar station's azimuth, elevation, range (and range rate), through the
station's nonlinear model (``tracking/radar_update.py``), from the stations the filter
knows (an unknown one, or one whose position disagrees with its file, is refused). A
measurement whose innovation's squared Mahalanobis distance exceeds the chi-square
``GATE_PROBABILITY`` quantile for its dimension is rejected, and the rejection recorded
with its distance; the filter goes on from its prediction. The batch :func:`track` runs
the online filter over the fixes and radar files merged in time order: one EKF.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field, replace
from enum import Enum

import numpy as np

from sounding_ros.env.earth import (
    OMEGA_EARTH_RADPS,
    SITE_LAT_RAD,
    centrifugal_enu_kernel,
    enu_to_ecef_kernel,
    enu_to_geodetic_kernel,
    gravity_enu_kernel,
    gravity_sphere_enu_kernel,
    sphere_position_kernel,
)
from sounding_ros.env.environment import EarthModel, Environment
from sounding_ros.errors import FlightError, InputDataError
from sounding_ros.numbers import finite_or_none
from sounding_ros.tracking.fixes import FixFile
from sounding_ros.tracking.iip import (
    ImpactPoint,
    TrackState,
    drag_iip,
    ground_ellipse,
    iip_jacobian,
    vacuum_iip,
)
from sounding_ros.tracking.radar import (
    MAX_RANGE_M,
    MAX_RANGE_RATE_MPS,
    RadarGeometry,
    RadarMeasurement,
    RadarStation,
)
from sounding_ros.tracking.radar_fixes import RadarFile
from sounding_ros.tracking.radar_update import (
    RADAR_SOURCE_PREFIX,
    STATION_TOLERANCE_M,
    radar_miss_text,
    radar_relinearised,
    radar_terms,
    station_offset_m,
)
from sounding_ros.vehicle.rocket import Rocket

__all__ = ["FilterSettings", "TrackEstimate", "Rejection", "TrackResult", "track",
           "IipRow", "iip_series", "predict", "GATE_PROBABILITY", "MAX_STEP_S"]

#: the gate: a fix is an outlier when its squared Mahalanobis distance is beyond the
#: chi-square quantile of this probability (a good fix is rejected once in 1000)
GATE_PROBABILITY = 0.999
#: the process model's Runge-Kutta step at most (s): the thrust curve changes on
#: ~0.1 s scales at ignition and burnout, the drag on the scale height / speed (>1 s)
MAX_STEP_S = 0.05


@dataclass(frozen=True)
class FilterSettings:
    """The filter's assumed numbers (each with its source)."""

    #: a fix without its own sigmas: a single-frequency GNSS receiver's horizontal and
    #: vertical error, a few metres (assumed: 10 m per axis covers the vertical, which
    #: is 1.5-2x the horizontal), and its Doppler velocity, 0.1-0.5 m/s (assumed 0.5)
    sigma_position_m: float = 10.0
    sigma_velocity_mps: float = 0.5
    #: the velocity's sigma at the first fix when it gives none (m/s; assumed: above a
    #: sounding rocket's speed at any fix rate of 1 Hz and more, its prior is loose)
    initial_sigma_velocity_mps: float = 300.0
    #: the relative uncertainty of the thrust level and of the drag
    #: (config/uncertainty.yaml: thrust_scale 1 %, axial_force_scale 5 %); the burn
    #: time's, the mass's and the misalignment's are added to the thrust's from the
    #: uncertainty model (``_thrust_sigma``)
    thrust_fraction: float = 0.01
    drag_fraction: float = 0.05
    #: the acceleration error the point mass leaves out (assumed: the normal force of a
    #: few tenths of a degree of angle of attack, thrust misalignment, wind error)
    floor_mps2: float = 0.5
    #: the acceleration errors' correlation time (s; assumed: the body's pitch period)
    correlation_s: float = 1.0
    gate_probability: float = GATE_PROBABILITY

    def __post_init__(self) -> None:
        for name in ("sigma_position_m", "sigma_velocity_mps", "initial_sigma_velocity_mps",
                     "floor_mps2", "correlation_s"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0.0):
                raise ValueError(f"FilterSettings.{name} = {v!r}: must be positive")
        if not 0.0 < self.gate_probability < 1.0:
            raise ValueError(f"FilterSettings.gate_probability = "
                             f"{self.gate_probability!r}: must be in (0, 1)")


@dataclass(frozen=True)
class TrackEstimate:
    """The filter's state after a used measurement (``source``: the filter's name of
    its source, ``gnss`` or ``radar/<station>``; "" when not said)."""

    state: TrackState
    covariance: np.ndarray          # 6x6, site-ENU position (m) and velocity (m/s)
    line: int                       # the measurement's line in its file (0: none)
    mahalanobis_d2: float           # its squared distance (0: the first measurement)
    source: str = ""


@dataclass(frozen=True)
class Rejection:
    """A measurement the filter refused: gated (its distance and the gate), or refused
    before the gate (late, duplicate, invalid, an unknown station...: both NaN)."""

    line: int
    time_s: float
    mahalanobis_d2: float
    threshold_d2: float
    reason: str
    source: str = ""
    outcome: str = "outlier"

    def summary(self) -> dict:
        return {"line": self.line, "time_s": self.time_s, "source": self.source,
                "outcome": self.outcome,
                "mahalanobis_d2": finite_or_none(self.mahalanobis_d2),
                "threshold_d2": finite_or_none(self.threshold_d2), "reason": self.reason}


@dataclass(frozen=True)
class TrackInput:
    """One input of the batch :func:`track`: the filter's source name, its file, the
    station (radar; "" for GNSS), the measurements read and those before lift-off (not
    filtered)."""

    source: str
    file: str
    station: str
    measurements: int
    before_liftoff: int = 0


@dataclass(frozen=True)
class TrackResult:
    """The estimates, one per used measurement, the rejected ones, the files' drops;
    ``source`` the fixes file ("" without one), ``inputs`` every file fed,
    ``reinitialisations`` the reasons of the filter's restarts."""

    source: str
    estimates: tuple[TrackEstimate, ...]
    rejected: tuple[Rejection, ...]
    notes: tuple[str, ...]
    settings: FilterSettings
    inputs: tuple[TrackInput, ...] = ()
    reinitialisations: tuple[str, ...] = ()

    def counts(self) -> dict[str, dict[str, int]]:
        """Per source: measurements read, before lift-off, used, rejected."""
        out = {i.source: {"measurements": i.measurements,
                          "before_liftoff": i.before_liftoff, "used": 0, "rejected": 0}
               for i in self.inputs}
        for e in self.estimates:
            out.setdefault(e.source, {"measurements": 0, "before_liftoff": 0, "used": 0,
                                      "rejected": 0})["used"] += 1
        for r in self.rejected:
            out.setdefault(r.source, {"measurements": 0, "before_liftoff": 0, "used": 0,
                                      "rejected": 0})["rejected"] += 1
        return out


# -- the process model --------------------------------------------------------------------

#: the process model's air: the atmosphere's own table (ln p, ln rho linear between
#: 20 m points: 1e-6 relative, env/atmosphere.py), from 2 km under sea level to 150 km
#: (above it the last values are held: rho there is 2e-9 kg/m^3, a drag 1e-7 of the
#: weight of a sounding rocket at 2 km/s)
_AIR_TABLE_M = (-2000.0, 150_000.0, 20.0)
#: the mass through the burn on this many points (linear between them: the mass is
#: smooth between the thrust curve's points, which the grid is given as well)
_MASS_POINTS = 2001


@dataclass(frozen=True)
class SeparatedBody:
    """The tracked body after the separation: from ``time_s`` (s since lift-off) the
    process model flies it instead of the rocket, a point mass of ``mass_kg`` with the
    drag area ``drag_area_m2`` (C_D S, m^2) and no thrust (``name``: motor, sonde)."""

    name: str
    time_s: float
    mass_kg: float
    drag_area_m2: float

    def __post_init__(self) -> None:
        for k in ("time_s", "mass_kg", "drag_area_m2"):
            v = getattr(self, k)
            if not (math.isfinite(v) and (v >= 0.0 if k == "time_s" else v > 0.0)):
                raise ValueError(f"SeparatedBody.{k} = {v!r}: a positive number")


@dataclass(frozen=True)
class PointMassModel:
    """The point mass's tables: read once, interpolated at each right-hand side."""

    rocket: Rocket
    env: Environment
    site: np.ndarray
    omega_enu: np.ndarray
    air_h: np.ndarray
    air: np.ndarray          # rows: ln p, ln rho, speed of sound
    wind_h: np.ndarray
    wind: np.ndarray         # rows: east, north, up
    mass_t: np.ndarray
    mass_kg: np.ndarray
    #: the launcher's axis (unit, site ENU) and the nominal time the rocket leaves the
    #: rail (s since lift-off; 0: no rail, or a model without thrust)
    launcher_axis: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, 1.0]))
    rail_exit_s: float = 0.0
    #: the a-priori thrust acceleration's 1-sigma against time (on ``mass_t``, m/s^2):
    #: the thrust level, the burn time and the lift-off mass of config/uncertainty.yaml
    thrust_sigma_mps2: np.ndarray | None = None
    #: the body flown after the separation (None: the rocket throughout)
    separated: SeparatedBody | None = None

    @classmethod
    def of(cls, rocket: Rocket, env: Environment,
           launcher_deg: tuple[float, float] | None = None,
           thrust_fraction: float = 0.01,
           separated: SeparatedBody | None = None) -> PointMassModel:
        """``launcher_deg``: the launcher's (elevation, azimuth) (None: vertical, the
        azimuth unknown); ``separated``: the tracked body after the separation."""
        site = env.site_frame()
        lat = float(site[SITE_LAT_RAD])
        rotating = env.earth.rotating and env.earth.model is not EarthModel.FLAT
        w = OMEGA_EARTH_RADPS if rotating else 0.0
        tab = env.atmosphere.table(*_AIR_TABLE_M)
        air_h = tab.h0_m + tab.step_m * np.arange(tab.log_pressure.size)
        wind_h, wind = env.wind_table()
        burn = rocket.burn_time_s
        grid = np.unique(np.concatenate([np.linspace(0.0, max(burn, 1e-9), _MASS_POINTS),
                                         [] if rocket.motor is None
                                         else np.asarray(rocket.motor.time_s, float)]))
        mass = np.asarray(rocket.mass_state(grid)[0], float)
        el, az = (90.0, 0.0) if launcher_deg is None else map(float, launcher_deg)
        ce = math.cos(math.radians(el))
        axis = np.array([ce * math.sin(math.radians(az)), ce * math.cos(math.radians(az)),
                         math.sin(math.radians(el))])
        g0 = env.earth.gravity_mps2 if env.earth.model is EarthModel.FLAT else 9.80665
        rail_s = _rail_exit_s(rocket, grid, mass, g0 * axis[2])
        sig = _thrust_sigma(rocket, grid, mass, thrust_fraction)
        return cls(rocket, env, site, np.array([0.0, w * math.cos(lat), w * math.sin(lat)]),
                   air_h, np.vstack([tab.log_pressure, tab.log_density,
                                     tab.speed_of_sound_mps]),
                   np.asarray(wind_h, float), np.asarray(wind, float), grid, mass,
                   axis, rail_s, sig, separated)

    def on_rail(self, t: float) -> bool:
        return 0.0 <= t < self.rail_exit_s

    def thrust_sigma(self, t0: float, t1: float) -> float:
        """The thrust acceleration's 1-sigma, root-mean-square over [t0, t1] (m/s^2):
        a white noise of a density varying in time adds its integral to the velocity's
        variance, so its mean density is the one of the interval."""
        if self.thrust_sigma_mps2 is None or self.rocket.motor is None:
            return 0.0
        lo, hi = min(t0, t1), max(t0, t1)
        if hi <= 0.0 or lo >= self.rocket.burn_time_s:
            return 0.0
        ts = np.linspace(lo, hi, 17) if hi > lo else np.array([lo])
        inside = (ts >= 0.0) & (ts < self.rocket.burn_time_s)
        s = np.where(inside, np.interp(ts, self.mass_t, self.thrust_sigma_mps2), 0.0)
        return float(math.sqrt(np.mean(s * s)))

    def altitude_m(self, p: np.ndarray) -> float:
        e = self.env.earth
        if e.model is EarthModel.FLAT:
            return self.env.site.altitude_m + float(p[2])
        if e.model is EarthModel.SPHERE:
            return float(sphere_position_kernel(self.site, p[0], p[1], p[2])[2])
        return float(enu_to_geodetic_kernel(self.site, p[0], p[1], p[2])[2])

    def forces(self, t: float, p: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, float,
                                                                      float]:
        """(the specific force of thrust + drag (m/s^2), |thrust|/m, |drag|/m)."""
        rk = self.rocket
        h = self.altitude_m(p)
        pressure = math.exp(np.interp(h, self.air_h, self.air[0]))
        rho = math.exp(np.interp(h, self.air_h, self.air[1]))
        sound = float(np.interp(h, self.air_h, self.air[2]))
        wind = np.array([np.interp(h, self.wind_h, self.wind[k]) for k in range(3)])
        v_air = v - wind
        speed = float(np.linalg.norm(v_air))
        sb = self.separated
        if sb is not None and t >= sb.time_s:        # the tracked body, no thrust
            drag = 0.5 * rho * speed * speed * sb.drag_area_m2 / sb.mass_kg
            axis = v_air / speed if speed > 0.0 else np.zeros(3)
            return -drag * axis, 0.0, drag
        mass = float(np.interp(t, self.mass_t, self.mass_kg))
        burning = rk.motor is not None and 0.0 <= t < rk.burn_time_s
        table = rk.aero.axial_power_on if burning else rk.aero.axial_power_off
        ca = float(np.interp(speed / sound, rk.aero.mach, table)) * rk.aero.axial_scale
        drag = 0.5 * rho * speed * speed * ca * rk.reference_area_m2 / mass
        thrust = 0.0
        if burning and rk.motor is not None:
            m = rk.motor
            thrust = (float(np.interp(t, m.time_s, m.thrust_n))
                      + (m.test_pressure_pa - pressure) * m.nozzle_exit_area_m2) / mass
        # the body axis: the launcher's on the rail (the velocity through the air is
        # ill-defined there: on the pad it is minus the wind), then along the velocity
        # through the air (zero angle of attack: the vehicle weathercocks)
        if (burning and self.on_rail(t)) or speed < LOW_SPEED_MPS:
            axis = self.launcher_axis
        else:
            axis = v_air / speed
        return (thrust - drag) * axis, thrust, drag

    def gravity(self, p: np.ndarray) -> np.ndarray:
        e = self.env.earth
        if e.model is EarthModel.FLAT:
            return np.array([0.0, 0.0, -e.gravity_mps2])
        if e.model is EarthModel.SPHERE:
            x, y, z = enu_to_ecef_kernel(self.site, p[0], p[1], p[2])
            g = np.array(gravity_sphere_enu_kernel(self.site, x, y, z))
        else:
            g = np.array(gravity_enu_kernel(self.site, p[0], p[1], p[2]))
        if e.rotating:
            g = g + np.array(centrifugal_enu_kernel(self.site, p[0], p[1], p[2]))
        return g

    def rhs(self, t: float, x: np.ndarray) -> np.ndarray:
        p, v = x[:3], x[3:]
        f, _, _ = self.forces(t, p, v)
        w = self.omega_enu              # Coriolis -2 w x v, written out (np.cross is slow)
        cor = -2.0 * np.array([w[1] * v[2] - w[2] * v[1], w[2] * v[0] - w[0] * v[2],
                               w[0] * v[1] - w[1] * v[0]])
        a = self.gravity(p) + f + cor
        if self.rocket.motor is not None and self.on_rail(t):
            # the rail holds the vehicle: only the acceleration along it acts, and not
            # backwards (friction, 0.2 of the normal force, is left out: ~0.2 m/s^2)
            u = self.launcher_axis
            a = max(float(a @ u), 0.0) * u
        return np.concatenate([v, a])

    def propagate(self, t0: float, x0: np.ndarray, t1: float) -> np.ndarray:
        """RK4 from t0 to t1, steps of at most MAX_STEP_S."""
        n = max(1, math.ceil(abs(t1 - t0) / MAX_STEP_S - 1e-9))
        h = (t1 - t0) / n
        x, t = np.array(x0, float), t0
        for _ in range(n):
            k1 = self.rhs(t, x)
            k2 = self.rhs(t + h / 2, x + h / 2 * k1)
            k3 = self.rhs(t + h / 2, x + h / 2 * k2)
            k4 = self.rhs(t + h, x + h * k3)
            x = x + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
            t += h
        return x


#: below this speed through the air the thrust is along the launcher's axis also off the
#: rail (m/s; assumed: 10 sigma of a 0.5 m/s Doppler velocity, so that the direction
#: of the velocity is known to 0.1 rad before the thrust is put along it)
LOW_SPEED_MPS = 5.0


def _rail_exit_s(rocket: Rocket, grid: np.ndarray, mass: np.ndarray,
                 g_along: float) -> float:
    """The nominal time the rocket leaves the rail (its aft button): the rail's travel
    flown in one dimension, thrust over mass less gravity along the rail (friction and
    drag left out: a few tenths of m/s^2 against ~100), steps of 1 ms."""
    mt = rocket.motor
    rail = getattr(rocket, "rail", None)
    if mt is None or rail is None or not rail.length_m > 0.0:
        return 0.0
    travel = rail.travel_to_aft_exit_m(rocket.length_m)
    if not travel > 0.0:
        return 0.0
    t, s, v, h = 0.0, 0.0, 0.0, 1e-3
    while s < travel and t < rocket.burn_time_s:
        acc = float(np.interp(t, mt.time_s, mt.thrust_n)) / float(
            np.interp(t, grid, mass)) - g_along
        v = max(v + acc * h, 0.0)
        s += v * h
        t += h
    return t


def _thrust_sigma(rocket: Rocket, grid: np.ndarray, mass: np.ndarray,
                  thrust_fraction: float) -> np.ndarray | None:
    """The a-priori thrust acceleration's 1-sigma at the times ``grid`` (m/s^2), from
    the uncertainty model's defaults (config/uncertainty.yaml, which a test holds equal
    to them): the thrust level (``thrust_fraction``), the burn time (2 %, the impulse
    kept: the curve stretched in time and lowered, so at ignition and burnout, where
    the curve is steep, the thrust at a given time is uncertain by far more than 2 %),
    the lift-off mass (0.5 %) and the thrust's misalignment (0.05 deg per axis, across
    the axis). Each input's effect is the thrust acceleration of the rocket with it at
    +1 sigma (``perturb_rocket``, as the dispersion flies it) less the nominal; the
    inputs are independent, so their variances add."""
    mt = rocket.motor
    if mt is None:
        return None
    from sounding_ros.planning.dispersion.sampling import perturb_rocket
    from sounding_ros.planning.dispersion.uncertainty import UncertaintyModel
    dists = dict(UncertaintyModel.default().distributions)

    def sigma(name: str) -> float:
        d = dists[name]
        return float(d.ppf(0.8413447460685429) - d.nominal)

    def accel(rk: Rocket) -> np.ndarray:
        m = rk.motor
        assert m is not None
        f = np.where(grid <= m.time_s[-1], np.interp(grid, m.time_s, m.thrust_n), 0.0)
        return f / np.asarray(rk.mass_state(grid)[0], float)

    a0 = accel(rocket)
    var = (thrust_fraction * a0) ** 2
    for name in ("motor.burn_time_scale", "mass.liftoff_mass_scale"):
        s = sigma(name)
        if s > 0.0:
            var += (accel(perturb_rocket(rocket, {name: 1.0 + s})) - a0) ** 2
    for name in ("motor.misalignment_y_deg", "motor.misalignment_z_deg"):
        var += (math.radians(sigma(name)) * a0) ** 2
    return np.sqrt(var)


def predict(rocket: Rocket, env: Environment, state: TrackState,
            time_s: float) -> TrackState:
    """The process model's prediction of ``state`` at ``time_s``."""
    x = PointMassModel.of(rocket, env).propagate(state.time_s, state.vector, time_s)
    return TrackState.from_vector(time_s, x)


#: central-difference steps of the model's Jacobian: 1 m and 0.01 m/s (the model is
#: nearly linear over them: gravity's gradient is 3e-6 /s^2, the drag's scale 1e3 m/s)
_JAC_STEPS = np.array([1.0, 1.0, 1.0, 0.01, 0.01, 0.01])
#: the transition matrix is the product of I + F h + (F h)^2 / 2 over pieces of at most
#: this (s): the truncation (F h)^3 / 6 is ~1e-9 with the model's |F| ~ 1e-3 /s (gravity
#: gradient, drag's velocity derivative 2 D / v), far below what the covariance needs
_STM_PIECE_S = 0.5


def _jacobian(model: PointMassModel, t: float, x: np.ndarray) -> np.ndarray:
    f = np.empty((6, 6))
    for k in range(6):
        d = np.zeros(6)
        d[k] = _JAC_STEPS[k]
        f[:, k] = (model.rhs(t, x + d) - model.rhs(t, x - d)) / (2.0 * _JAC_STEPS[k])
    return f


def _transition(model: PointMassModel, t0: float, x0: np.ndarray, t1: float) -> tuple[np.ndarray,
                                                                              np.ndarray]:
    """(the state at t1, the transition matrix from t0)."""
    n = max(1, math.ceil(abs(t1 - t0) / _STM_PIECE_S - 1e-9))
    h = (t1 - t0) / n
    x, t, phi = np.array(x0, float), t0, np.eye(6)
    for _ in range(n):
        fh = _jacobian(model, t, x) * h
        phi = (np.eye(6) + fh + 0.5 * fh @ fh) @ phi
        x = model.propagate(t, x, t + h)
        t += h
    return x, phi


def _process_noise(model: PointMassModel, settings: FilterSettings, t: float, x: np.ndarray,
                   dt: float) -> np.ndarray:
    _, thrust, drag = model.forces(t, x[:3], x[3:])
    st = model.thrust_sigma(t, t + dt)
    sa = math.sqrt(st ** 2 + (settings.drag_fraction * drag) ** 2
                   + settings.floor_mps2 ** 2)
    q = sa * sa * settings.correlation_s
    dt = abs(dt)
    i3 = np.eye(3)
    return q * np.block([[dt ** 3 / 3.0 * i3, dt ** 2 / 2.0 * i3],
                         [dt ** 2 / 2.0 * i3, dt * i3]])


def _gate(dim: int, probability: float) -> float:
    from scipy.stats import chi2  # the chi-square quantile
    return float(chi2.ppf(probability, dim))


def _stations_of(radar: Sequence[RadarFile]) -> dict[str, RadarStation]:
    """The stations of the radar files, by name; a file without its station, or two
    files naming one station at two positions: InputDataError naming both."""
    stations: dict[str, tuple[RadarStation, str]] = {}
    for rf in radar:
        st = rf.station
        if st is None:
            raise InputDataError(f"{rf.source}: a radar track without its station (give "
                                 "the station file with it)")
        seen = stations.get(st.name)
        if seen is not None and station_offset_m(seen[0], st) > STATION_TOLERANCE_M:
            raise InputDataError(
                f"{rf.source}: station {st.name!r} ({st.source or 'no file'}) is "
                f"{station_offset_m(seen[0], st):,.1f} m from the station of that name of "
                f"{seen[1]} ({seen[0].source or 'no file'}; tolerance "
                f"{STATION_TOLERANCE_M:g} m): one name, two stations")
        stations.setdefault(st.name, (st, rf.source))
    return {k: v[0] for k, v in stations.items()}


def _batch_inputs(fixes: FixFile | None, radar: Sequence[RadarFile]
                  ) -> tuple[list[tuple[float, int, int, Measurement]], list[TrackInput],
                             list[str]]:
    """Every measurement at or after lift-off as (time, input, line, Measurement), in
    time order (ties: the fixes first, then the radar files in their order); the
    inputs; the notes (the files' drops, what came before lift-off)."""
    items: list[tuple[float, int, int, Measurement]] = []
    inputs: list[TrackInput] = []
    notes: list[str] = []
    if fixes is not None:
        notes += fixes.notes()
        ms = [(f.line, Measurement(
            f.time_s, "gnss", (f.latitude_deg, f.longitude_deg, f.altitude_m),
            None if not math.isfinite(f.sigma_position_m)
            else f.sigma_position_m ** 2 * np.eye(3), f.velocity_enu_mps,
            None if f.velocity_enu_mps is None or not math.isfinite(f.sigma_velocity_mps)
            else f.sigma_velocity_mps ** 2 * np.eye(3))) for f in fixes.fixes]
        items += [(m.time_s, 0, line, m) for line, m in ms if m.time_s >= 0.0]
        inputs.append(TrackInput("gnss", fixes.source, "", len(ms),
                                 sum(m.time_s < 0.0 for _, m in ms)))
    for k, rf in enumerate(radar, start=1):
        notes += rf.notes()
        assert rf.station is not None          # (_stations_of refused it)
        ms = [(r.line, Measurement.of_radar(r, rf.station)) for r in rf.measurements]
        items += [(m.time_s, k, line, m) for line, m in ms if m.time_s >= 0.0]
        inputs.append(TrackInput(RADAR_SOURCE_PREFIX + rf.station.name, rf.source,
                                 rf.station.name, len(ms),
                                 sum(m.time_s < 0.0 for _, m in ms)))
    for i in inputs:
        if i.before_liftoff:
            notes.append(f"{i.file}: {i.before_liftoff} measurement(s) before lift-off "
                         "(time_s < 0) not filtered: the process model flies")
    items.sort(key=lambda it: (it[0], it[1], it[2]))
    return items, inputs, notes


def track(rocket: Rocket, env: Environment, fixes: FixFile | None,
          settings: FilterSettings | None = None, *,
          radar: Sequence[RadarFile] = ()) -> TrackResult:
    """Filter a flight's files: the GNSS fixes and each radar station's track, merged
    in time order, through :class:`OnlineFilter` (one EKF for both: the batch is the
    online filter fed from files, its re-initialisation included).

    Parameters
    ----------
    rocket : Rocket
        The tracked vehicle (a single stage): its a-priori thrust, mass and drag.
    env : Environment
        The process model's environment; the state is in its site's ENU frame.
    fixes : FixFile or None
        The GNSS fixes (None: radar only).
    settings : FilterSettings, optional
        The filter's assumed numbers (default: ``FilterSettings()``).
    radar : sequence of RadarFile
        The radar tracks, each with its station (the stations the filter knows).

    Returns
    -------
    TrackResult
        One estimate per used measurement, every refused one with its reason, the
        notes, the inputs' counts, the re-initialisations.

    Raises
    ------
    InputDataError
        No measurement at or after lift-off; a radar file without its station; one
        station name at two positions.
    FlightError
        A staged rocket (the process model flies one stage).
    """
    settings = settings or FilterSettings()
    stations = _stations_of(radar)
    filt = OnlineFilter(rocket, env, settings, stations=stations.values())
    items, inputs, notes = _batch_inputs(fixes, radar)
    if not items:
        names = ", ".join(i.file for i in inputs) or "no input"
        raise InputDataError(f"{names}: no measurement at or after lift-off (time_s >= 0)")
    estimates: list[TrackEstimate] = []
    rejected: list[Rejection] = []
    restarts: list[str] = []
    for _, _, line, m in items:
        r = filt.update(m)
        if r.used and r.estimate is not None:
            estimates.append(replace(r.estimate, line=line, source=m.source,
                                     mahalanobis_d2=r.mahalanobis_d2))
            if r.outcome is Outcome.REINITIALISED:
                restarts.append(r.reason)
        else:
            rejected.append(Rejection(line, m.time_s, r.mahalanobis_d2, r.threshold_d2,
                                      r.reason, m.source, r.outcome.value))
    notes += [f"re-initialised: {why}" for why in restarts]
    return TrackResult(fixes.source if fixes is not None else "", tuple(estimates),
                       tuple(rejected), tuple(notes), settings, tuple(inputs),
                       tuple(restarts))


# -- the IIP series -----------------------------------------------------------------------

@dataclass(frozen=True)
class IipRow:
    """The IIPs of one estimate: with drag (the ellipse from the vacuum Jacobian: an
    approximation for the drag IIP, docs/tracking.md) and in vacuum."""

    time_s: float
    drag: ImpactPoint
    vacuum: ImpactPoint
    sigma_major_m: float
    sigma_minor_m: float
    major_azimuth_deg: float

    def csv_row(self) -> list[str]:
        def f(x: float, fmt: str) -> str:
            return "" if not math.isfinite(x) else format(x, fmt)
        d, v = self.drag, self.vacuum
        return [f(self.time_s, ".3f"), f(d.latitude_deg, ".7f"), f(d.longitude_deg, ".7f"),
                f(d.time_to_impact_s, ".3f"), f(d.range_m, ".1f"),
                f(self.sigma_major_m, ".1f"), f(self.sigma_minor_m, ".1f"),
                f(self.major_azimuth_deg, ".2f"), f(v.latitude_deg, ".7f"),
                f(v.longitude_deg, ".7f")]


IIP_COLUMNS = ("time_s", "iip_latitude_deg", "iip_longitude_deg", "iip_time_to_impact_s",
               "iip_range_m", "iip_sigma_major_m", "iip_sigma_minor_m",
               "iip_major_azimuth_deg", "vacuum_iip_latitude_deg", "vacuum_iip_longitude_deg")
__all__ += ["IIP_COLUMNS"]


def iip_series(rocket: Rocket, env: Environment, result: TrackResult, *,
               ground_altitude_m: float | None = None) -> tuple[IipRow, ...]:
    """The IIP (with drag and in vacuum) and its ellipse at every estimate, on the
    impact surface ``ground_altitude_m`` above the ellipsoid (None: the site's)."""
    rows = []
    g = ground_altitude_m
    for est in result.estimates:
        drag = drag_iip(rocket, est.state, env, ground_altitude_m=g)
        vac = vacuum_iip(est.state, env, ground_altitude_m=g)
        major = minor = az = math.nan
        if vac.ok:
            # the bare Kepler Jacobian: J2 moves the point by 0.15-1.5 % of the range
            # (docs/tracking.md, section 3) and its derivatives by as little, so the
            # sigmas by ~1 %; 13 bare IIPs cost 2 ms, with J2 90 ms
            try:
                _, jac = iip_jacobian(est.state, env, ground_altitude_m=g, j2=False)
            except FlightError:      # a step of the state off the conic's impact
                jac = None
            if jac is not None:
                el = ground_ellipse(jac @ est.covariance @ jac.T)
                major, minor, az = el.sigma_major_m, el.sigma_minor_m, el.major_azimuth_deg
        rows.append(IipRow(est.state.time_s, drag, vac, major, minor, az))
    return tuple(rows)


# -- the online filter: one measurement at a time ---------------------------------------------

#: a measurement later than the caller's clock by more than this is refused as from the
#: future (s; assumed: a receiver's clock is GNSS time, within microseconds, and the
#: node's clock NTP-disciplined, within milliseconds; 0.5 s is far beyond both, and far
#: below the 10-100 s a wrong epoch or a week roll-over gives)
FUTURE_TOLERANCE_S = 0.5
#: a time since the last accepted measurement beyond this is a gap, bridged by the
#: prediction and said (s; assumed: 10 intervals of a 10 Hz receiver)
GAP_S = 1.0

__all__ += ["Measurement", "Outcome", "UpdateResult", "OnlineFilter", "FUTURE_TOLERANCE_S",
            "GAP_S", "LiftoffDetector"]


@dataclass(frozen=True)
class Measurement:
    """One measurement of a source, at ``time_s`` since lift-off: a position (geodetic
    latitude, longitude, deg, and height, m, with its 3x3 covariance, m^2, in the local
    east/north/up axes at the receiver) and/or a velocity relative to the Earth (east,
    north, up in those local axes, m/s, with its 3x3 covariance, m^2/s^2); or a radar
    measurement (``radar``: azimuth, elevation, range, range rate and their sigmas) with
    the station that says it made it (``station``: its name and antenna position, which
    must be those of a station the filter knows). A covariance None takes the filter's
    default sigmas, a radar sigma NaN the known station's. ``time_s`` is the filter's
    time of it (``radar.time_s`` is not read). ``source`` names it for duplicate checks
    and reports (``gnss``, ``velocity``, ``radar/<station>``)."""

    time_s: float
    source: str
    position_lla: tuple[float, float, float] | None = None
    position_cov_m2: np.ndarray | None = None
    velocity_local_mps: tuple[float, float, float] | None = None
    velocity_cov_m2ps2: np.ndarray | None = None
    radar: RadarMeasurement | None = None
    station: RadarStation | None = None

    @classmethod
    def of_radar(cls, m: RadarMeasurement, station: RadarStation,
                 source: str | None = None) -> Measurement:
        """A radar measurement of ``station`` at its own time.

        Parameters
        ----------
        m : RadarMeasurement
            The measurement (its ``time_s``: s since lift-off).
        station : RadarStation
            The station that made it, as the measurement names it.
        source : str, optional
            The filter's source name (default ``radar/<station name>``).

        Returns
        -------
        Measurement
        """
        return cls(float(m.time_s), source or RADAR_SOURCE_PREFIX + station.name,
                   radar=m, station=station)

    def problem(self) -> str | None:
        """Why it cannot be used (NaN, infinite, out of range, nothing measured, a
        radar measurement without its station), or None."""
        if not math.isfinite(self.time_s):
            return f"time {self.time_s!r} is not finite"
        if self.radar is not None or self.station is not None:
            return self._radar_problem()
        if self.position_lla is None and self.velocity_local_mps is None:
            return "neither a position nor a velocity"
        for name in ("position_lla", "velocity_local_mps", "position_cov_m2",
                     "velocity_cov_m2ps2"):
            v = getattr(self, name)
            if v is not None and not np.all(np.isfinite(np.asarray(v, float))):
                return f"{name} = {np.asarray(v, float).tolist()!r}: not finite (NaN: no fix)"
        if self.position_lla is not None:
            lat, lon, _ = self.position_lla
            if not (-90.0 <= lat <= 90.0 and -180.0 <= lon <= 360.0):
                return f"latitude/longitude ({lat!r}, {lon!r}) out of range"
        for name in ("position_cov_m2", "velocity_cov_m2ps2"):
            c = getattr(self, name)
            if c is not None:
                c = np.asarray(c, float)
                if c.shape != (3, 3):
                    return f"{name}: a 3x3 matrix, got shape {c.shape}"
                if np.any(np.linalg.eigvalsh(0.5 * (c + c.T)) <= 0.0):
                    return f"{name} = {c.tolist()!r}: not positive definite"
        return None

    def _radar_problem(self) -> str | None:
        r, st = self.radar, self.station
        if r is None:
            return "a radar station without a radar measurement"
        if st is None:
            return "a radar measurement without its station"
        if self.position_lla is not None or self.velocity_local_mps is not None:
            return "a radar measurement with a position or a velocity: one kind each"
        checks = (("azimuth_deg", r.azimuth_deg, -360.0, 360.0, "deg"),
                  ("elevation_deg", r.elevation_deg, -90.0, 90.0, "deg"),
                  ("range_m", r.range_m, 0.0, MAX_RANGE_M, "m"))
        for name, v, lo, hi, unit in checks:
            if not (isinstance(v, (int, float)) and math.isfinite(v)):
                return f"station {st.name!r}: {name} = {v!r}: not finite"
            if not lo <= v <= hi:
                return f"station {st.name!r}: {name} = {v!r}: outside [{lo:g}, {hi:g}] {unit}"
        if not r.range_m > 0.0:
            return f"station {st.name!r}: range_m = {r.range_m!r}: a range must be positive"
        rate = r.range_rate_mps
        if not (math.isnan(rate) or abs(rate) <= MAX_RANGE_RATE_MPS):
            return (f"station {st.name!r}: range_rate_mps = {rate!r}: beyond "
                    f"{MAX_RANGE_RATE_MPS:,.0f} m/s (or infinite)")
        for name in ("sigma_azimuth_deg", "sigma_elevation_deg", "sigma_range_m",
                     "sigma_range_rate_mps"):
            v = getattr(r, name)
            if not (math.isnan(v) or (math.isfinite(v) and v > 0.0)):
                return (f"station {st.name!r}: {name} = {v!r}: a standard deviation must "
                        "be positive (NaN: the station's)")
        return None


class Outcome(str, Enum):
    """What the filter did with a measurement."""

    INITIALISED = "initialised"        # the first position: the filter starts from it
    ACCEPTED = "accepted"
    OUTLIER = "outlier"                # beyond the Mahalanobis gate
    LATE = "late"                      # older than the filter's time (out of order)
    DUPLICATE = "duplicate"            # the same source and time as one already used
    INVALID = "invalid"                # NaN, infinite, nothing measured
    FUTURE = "future"                  # beyond the caller's clock by the tolerance
    BEFORE_LIFTOFF = "before_liftoff"  # time < 0: not filtered (the point mass flies)
    NOT_STARTED = "not_started"        # a velocity before any position
    REINITIALISED = "reinitialised"    # a run of outliers: started again from it
    UNKNOWN_STATION = "unknown_station"  # a radar station the filter does not know
    STATION_MISMATCH = "station_mismatch"  # its position is not its station file's

    def __str__(self) -> str:
        return self.value


@dataclass(frozen=True)
class UpdateResult:
    """The outcome of one measurement, with its reason; ``gap_s`` the time it bridged
    since the measurement accepted before it (NaN for the first, 0 for one at the same
    time); ``estimate`` the filter's state after it (None before the first)."""

    outcome: Outcome
    reason: str
    source: str
    time_s: float
    mahalanobis_d2: float = math.nan
    threshold_d2: float = math.nan
    gap_s: float = math.nan
    estimate: TrackEstimate | None = None

    @property
    def used(self) -> bool:
        return self.outcome in (Outcome.INITIALISED, Outcome.ACCEPTED,
                                Outcome.REINITIALISED)

    @property
    def bridged_gap(self) -> bool:
        return self.used and math.isfinite(self.gap_s) and self.gap_s > GAP_S


def local_to_site_axes(env: Environment, lat_deg: float, lon_deg: float) -> np.ndarray:
    """The rotation from the local east/north/up axes at (lat, lon) to the site's ENU
    axes (the identity on the flat Earth, whose axes are the site's everywhere)."""
    if env.earth.model is EarthModel.FLAT:
        return np.eye(3)
    from sounding_ros.tracking.iip import local_axes, site_axes
    _, rot = site_axes(env)
    return rot.T @ local_axes(math.radians(lat_deg), math.radians(lon_deg))


class OnlineFilter:
    """The EKF of :func:`track` taking one measurement at a time: predict to its time,
    gate, update. Its faults, each an :class:`UpdateResult` with a reason:

    * a measurement older than the filter's time (late, out of order) is **rejected**,
      not re-processed: re-processing needs the history of states and covariances to
      roll back to; at 10 Hz the information lost is one fix, while a rollback would
      cost up to the history's length of updates at once, and the IIP already
      published from the newer state would move back;
    * the same source at the same time again: a duplicate, rejected (another source at
      the filter's time is an update with no prediction: two sources of one epoch are
      applied one after the other, which for independent errors is the joint update);
    * NaN or infinite values, a non-positive covariance: invalid, rejected;
    * a time beyond ``now_s`` (the caller's clock, s since lift-off) by more than
      ``future_tolerance_s``: from the future, rejected;
    * a radar measurement of a station not among ``stations``: ``UNKNOWN_STATION``; of
      one whose antenna the measurement places more than ``station_tolerance_m`` from
      the known station's: ``STATION_MISMATCH`` (both rejected, the filter goes on);
    * a jump: the gate (squared Mahalanobis distance beyond the chi-square quantile)
      rejects it and the filter goes on from its prediction;
    * a gap: the prediction bridges it (the process noise grows the covariance as
      dt^3) and the update says how long it was (:attr:`UpdateResult.bridged_gap`).

    The filter starts from the first position: a GNSS fix's, or a radar measurement's
    (:meth:`~sounding_ros.tracking.radar.RadarGeometry.position_of`, its covariance
    from the sigmas; the velocity then the wide prior). Each known station's geometry in
    the environment is computed once, and again at :meth:`set_environment`.
    """

    def __init__(self, rocket: Rocket, env: Environment,
                 settings: FilterSettings | None = None, *,
                 future_tolerance_s: float = FUTURE_TOLERANCE_S,
                 launcher_deg: tuple[float, float] | None = None,
                 stations: Iterable[RadarStation] = (),
                 station_tolerance_m: float = STATION_TOLERANCE_M) -> None:
        if rocket.staged:
            raise FlightError(f"rocket {rocket.name!r} has lower stages: the tracker's "
                              "process model flies a single stage")
        self.rocket = rocket
        self.settings = settings or FilterSettings()
        self.future_tolerance_s = float(future_tolerance_s)
        self.station_tolerance_m = float(station_tolerance_m)
        self.env = env
        self.launcher_deg = None if launcher_deg is None else (float(launcher_deg[0]),
                                                               float(launcher_deg[1]))
        #: the tracked body after the separation (None: the rocket throughout)
        self.separated: SeparatedBody | None = None
        self.model = self._model(env)
        #: the gated measurements in a row (a used one ends the run) and the last
        #: position and velocity among them, (time, z, R, what), to restart from
        self.consecutive_outliers = 0
        self._run: dict[str, tuple[float, np.ndarray, np.ndarray, str]] = {}
        self.reinitialisations = 0
        self.x: np.ndarray | None = None
        self.p: np.ndarray | None = None
        self.time_s = math.nan
        self._last: dict[str, float] = {}           # source -> its last time used
        #: the last update's linearisations (1: the EKF's step; more: iterated, radar)
        self.linearisations = 0
        self._gates = {d: _gate(d, self.settings.gate_probability) for d in range(1, 7)}
        self.stations: dict[str, RadarStation] = {}
        self._geometry: dict[str, RadarGeometry] = {}
        self.set_stations(stations)

    @property
    def started(self) -> bool:
        return self.x is not None

    def estimate(self) -> TrackEstimate | None:
        if self.x is None or self.p is None:
            return None
        return TrackEstimate(TrackState.from_vector(self.time_s, self.x), self.p.copy(), 0,
                             0.0)

    def set_stations(self, stations: Iterable[RadarStation]) -> None:
        """The radar stations the filter knows (replacing those it knew).

        Parameters
        ----------
        stations : iterable of RadarStation
            The stations (from their station files), their names unique.

        Raises
        ------
        ValueError
            Two stations of one name.
        """
        known: dict[str, RadarStation] = {}
        for st in stations:
            if st.name in known and known[st.name] != st:
                raise ValueError(f"radar station {st.name!r} given twice ("
                                 f"{known[st.name].source or 'no file'} and "
                                 f"{st.source or 'no file'}): names must be unique")
            known[st.name] = st
        self.stations = known
        self._geometry = {n: st.geometry(self.env) for n, st in known.items()}

    def set_environment(self, env: Environment) -> None:
        """Fly the process model in a new environment (a new wind profile) from now on.
        The site must stay: the state is in its ENU frame."""
        old, new = self.env.site, env.site
        if (old.latitude_deg, old.longitude_deg, old.altitude_m) != \
                (new.latitude_deg, new.longitude_deg, new.altitude_m) and self.started:
            raise ValueError(f"the environment's site moved ({old.latitude_deg}, "
                             f"{old.longitude_deg}, {old.altitude_m} m -> "
                             f"{new.latitude_deg}, {new.longitude_deg}, {new.altitude_m} m)"
                             " while tracking: the state is in the launcher's ENU frame")
        self.env = env
        self.model = self._model(env)
        self._geometry = {n: st.geometry(env) for n, st in self.stations.items()}

    def set_separated(self, body: SeparatedBody | None) -> None:
        """Fly ``body`` after its separation time from now on (None: the rocket
        throughout): the tracked body of the planned sequence (``tracking.landing``)."""
        self.separated = body
        self.model = self._model(self.env)

    def geometry(self, station_name: str) -> RadarGeometry | None:
        """A known station's geometry in the filter's environment (None: unknown)."""
        return self._geometry.get(station_name)

    def _model(self, env: Environment) -> PointMassModel:
        return PointMassModel.of(self.rocket, env, self.launcher_deg,
                                 self.settings.thrust_fraction, self.separated)

    def predict(self, time_s: float) -> tuple[np.ndarray, np.ndarray]:
        """(x, P) predicted to ``time_s`` (not kept)."""
        if self.x is None or self.p is None:
            raise ValueError("the filter has not started: no position yet")
        if time_s == self.time_s:
            return self.x.copy(), self.p.copy()
        x, phi = _transition(self.model, self.time_s, self.x, time_s)
        q = _process_noise(self.model, self.settings, self.time_s, self.x,
                           time_s - self.time_s)
        return x, phi @ self.p @ phi.T + q

    def _zhr(self, m: Measurement, x_ref: np.ndarray | None):
        """(z, H, R) of a GNSS measurement in the site's ENU frame."""
        s = self.settings
        zs, hs, rs = [], [], []
        env = self.env
        if m.position_lla is not None:
            lat, lon, h = m.position_lla
            st = TrackState.from_geodetic(env, m.time_s, lat, lon, h)
            rot = local_to_site_axes(env, lat, lon)
            cov = (np.asarray(m.position_cov_m2, float) if m.position_cov_m2 is not None
                   else s.sigma_position_m ** 2 * np.eye(3))
            zs.append(np.array(st.position_enu_m))
            hs.append(np.hstack([np.eye(3), np.zeros((3, 3))]))
            rs.append(rot @ cov @ rot.T)
        else:
            assert x_ref is not None
            lat_a, lon_a, _ = env.enu_to_latlon(x_ref[0], x_ref[1], x_ref[2])
            lat, lon = float(lat_a), float(lon_a)
        if m.velocity_local_mps is not None:
            rot = local_to_site_axes(env, lat, lon)
            cov = (np.asarray(m.velocity_cov_m2ps2, float) if m.velocity_cov_m2ps2
                   is not None else s.sigma_velocity_mps ** 2 * np.eye(3))
            zs.append(rot @ np.asarray(m.velocity_local_mps, float))
            hs.append(np.hstack([np.zeros((3, 3)), np.eye(3)]))
            rs.append(rot @ cov @ rot.T)
        z = np.concatenate(zs)
        h_ = np.vstack(hs)
        r = np.zeros((z.size, z.size))
        k = 0
        for blk in rs:
            r[k:k + 3, k:k + 3] = 0.5 * (blk + blk.T)
            k += 3
        return z, h_, r

    def _innovation(self, m: Measurement, x_pred: np.ndarray, p_pred: np.ndarray
                    ) -> _Innovation:
        """The innovation, H and R of a measurement at the predicted state; what it
        measured (for the outlier's reason and the restart)."""
        if m.radar is not None and m.station is not None:
            geo = self._geometry[m.station.name]
            t = radar_terms(geo, m.radar, x_pred, p_pred)
            pos, cov = geo.position_of(m.radar)
            radar = m.radar
            return _Innovation(t.y, t.h, t.r, t.note,
                               f"station {m.station.name!r} missed by {radar_miss_text(t)}",
                               {"position": (pos, cov, f"the radar position of station "
                                                       f"{m.station.name!r}")},
                               lambda x: radar_relinearised(geo, radar, t, x))
        z, h, r = self._zhr(m, x_pred)
        y = z - h @ x_pred
        run: dict[str, tuple[np.ndarray, np.ndarray, str]] = {}
        k = 0
        if m.position_lla is not None:
            run["position"] = (z[:3], r[:3, :3], "the GNSS position")
            k = 3
        if m.velocity_local_mps is not None:
            run["velocity"] = (z[k:k + 3], r[k:k + 3, k:k + 3], "the GNSS velocity")
        what, unit = (("position", "m") if m.position_lla is not None
                      else ("velocity", "m/s"))
        return _Innovation(y, h, r, "", f"{what} {float(np.linalg.norm(y[:3])):,.1f} "
                           f"{unit} from the prediction", run)

    def _refusal(self, m: Measurement, now_s: float | None) -> UpdateResult | None:
        """The refusals before the prediction (invalid, from the future, before
        lift-off, an unknown or misplaced station, late, a duplicate), or None."""
        def out(outcome: Outcome, reason: str) -> UpdateResult:
            return UpdateResult(outcome, f"{m.source}: {reason}", m.source, float(m.time_s))
        problem = m.problem()
        if problem:
            return out(Outcome.INVALID, problem)
        if now_s is not None and m.time_s > now_s + self.future_tolerance_s:
            return out(Outcome.FUTURE, f"its time {m.time_s:.3f} s is "
                       f"{m.time_s - now_s:.3f} s after the clock's ({now_s:.3f} s; "
                       f"tolerance {self.future_tolerance_s:g} s)")
        if m.time_s < 0.0:
            return out(Outcome.BEFORE_LIFTOFF, f"{m.time_s:.3f} s before lift-off: not "
                       "filtered (the process model flies)")
        if m.station is not None:
            st = m.station
            known = self.stations.get(st.name)
            if known is None:
                names = ", ".join(f"{n!r} ({s.source or 'no file'})" for n, s in
                                  sorted(self.stations.items())) or "none"
                return out(Outcome.UNKNOWN_STATION, f"station {st.name!r} is not a known "
                           f"station (known: {names}): rejected")
            off = station_offset_m(st, known)
            if off > self.station_tolerance_m:
                return out(Outcome.STATION_MISMATCH, (
                    f"station {st.name!r} at ({st.latitude_deg!r}, {st.longitude_deg!r}, "
                    f"{st.altitude_m!r} m) is {off:,.2f} m from its station file's "
                    f"({known.latitude_deg!r}, {known.longitude_deg!r}, "
                    f"{known.altitude_m!r} m; {known.source or 'no file'}; tolerance "
                    f"{self.station_tolerance_m:g} m): rejected"))
        if not self.started:
            return None
        if m.time_s < self.time_s:
            return out(Outcome.LATE, f"its time {m.time_s:.3f} s is "
                       f"{self.time_s - m.time_s:.3f} s before the filter's "
                       f"({self.time_s:.3f} s): late, out of order; rejected, not "
                       "re-processed")
        if self._last.get(m.source) == m.time_s:
            return out(Outcome.DUPLICATE, f"a second measurement stamped "
                       f"{m.time_s:.3f} s: a duplicate, rejected")
        return None

    def _start(self, m: Measurement) -> UpdateResult:
        """The first position: a fix's (and its velocity), or a radar measurement's."""
        st = self.settings
        x = np.zeros(6)
        p = np.diag([0.0] * 3 + [st.initial_sigma_velocity_mps ** 2] * 3)
        if m.radar is not None and m.station is not None:
            pos, cov = self._geometry[m.station.name].position_of(m.radar)
            x[:3], p[:3, :3] = pos, cov
            what = (f"the radar position of station {m.station.name!r} (the velocity: "
                    f"its {st.initial_sigma_velocity_mps:g} m/s prior)")
        elif m.position_lla is None:
            return UpdateResult(Outcome.NOT_STARTED, f"{m.source}: a velocity before any "
                                "position: the filter starts from a position", m.source,
                                float(m.time_s))
        else:
            z, _, r = self._zhr(m, None)
            x[:3], p[:3, :3] = z[:3], r[:3, :3]
            if z.size == 6:
                x[3:], p[3:, 3:] = z[3:], r[3:, 3:]
            what = "the GNSS " + ("position and velocity" if z.size == 6 else "position")
        self.x, self.p, self.time_s = x, 0.5 * (p + p.T), float(m.time_s)
        self._last[m.source] = float(m.time_s)
        return UpdateResult(Outcome.INITIALISED, f"{m.source}: the filter starts at "
                            f"{m.time_s:.3f} s from {what}", m.source, float(m.time_s),
                            mahalanobis_d2=0.0, estimate=self.estimate())

    def update(self, m: Measurement, now_s: float | None = None) -> UpdateResult:
        """Take one measurement.

        Parameters
        ----------
        m : Measurement
            A GNSS position and/or velocity, or a radar measurement of a known station.
        now_s : float, optional
            The caller's clock, s since lift-off, for the check against a measurement
            from the future (None: no check).

        Returns
        -------
        UpdateResult
            What became of it (``outcome``), with its reason and the estimate after it.
        """
        refused = self._refusal(m, now_s)
        if refused is not None:
            return refused
        if not self.started:
            return self._start(m)
        gap = float(m.time_s - self.time_s)
        with np.errstate(over="ignore", invalid="ignore"):
            x_pred, p_pred = self.predict(float(m.time_s))
        if not (np.all(np.isfinite(x_pred)) and np.all(np.isfinite(p_pred))):
            return self._diverged(m, gap)
        inn = self._innovation(m, x_pred, p_pred)
        y, h, r = inn.y, inn.h, inn.r
        s = h @ p_pred @ h.T + r
        d2 = float(y @ np.linalg.solve(s, y))
        limit = self._gates.get(y.size) or _gate(y.size, self.settings.gate_probability)
        self.x, self.p, self.time_s = x_pred, p_pred, float(m.time_s)
        note = f"; {inn.note}" if inn.note else ""
        if d2 > limit:
            self.consecutive_outliers += 1
            for kind, (z_k, r_k, what) in inn.run.items():
                self._run[kind] = (float(m.time_s), z_k, r_k, what)
            if self.consecutive_outliers >= REINIT_OUTLIERS and "position" in self._run:
                return self._reinitialise(m, d2, limit, gap)
            return UpdateResult(Outcome.OUTLIER, (
                f"{m.source}: outlier: squared Mahalanobis distance {d2:.4g} beyond the "
                f"gate {limit:.4g} (chi-square {self.settings.gate_probability:g}, "
                f"{y.size} dof); {inn.miss}; the filter goes on from its prediction"
                f"{note}"), m.source, float(m.time_s), mahalanobis_d2=d2,
                threshold_d2=limit, gap_s=gap, estimate=self.estimate())
        if inn.relinearise is None:
            gain = np.linalg.solve(s, h @ p_pred).T
            self.x, self.linearisations = x_pred + gain @ y, 1
        else:
            self.x, gain, h, self.linearisations = _iterated_gain(inn, x_pred, p_pred)
        i_kh = np.eye(6) - gain @ h
        self.p = i_kh @ p_pred @ i_kh.T + gain @ r @ gain.T
        self._last[m.source] = float(m.time_s)
        self.consecutive_outliers = 0
        self._run.clear()
        reason = "; ".join(w for w in (
            f"{m.source}: a gap of {gap:.2f} s bridged by the prediction"
            if gap > GAP_S else "", f"{m.source}: {inn.note}" if inn.note else "") if w)
        return UpdateResult(Outcome.ACCEPTED, reason, m.source, float(m.time_s),
                            mahalanobis_d2=d2, threshold_d2=limit, gap_s=gap,
                            estimate=self.estimate())

    def _diverged(self, m: Measurement, gap: float) -> UpdateResult:
        """The prediction left the numbers (a state the process model cannot fly: a
        body it does not describe, far off its path): started again from this
        measurement, as at the first, and said."""
        t0 = self.time_s
        self.x = self.p = None
        self.time_s = math.nan
        self.consecutive_outliers = 0
        self._run.clear()
        res = self._start(m)
        why = (f"{m.source}: the prediction from {t0:.3f} s to {m.time_s:.3f} s diverged "
               "(not finite: the process model cannot fly the state)")
        if res.outcome is not Outcome.INITIALISED:
            return replace(res, reason=f"{why}; {res.reason}")
        self.reinitialisations += 1
        return replace(res, outcome=Outcome.REINITIALISED, gap_s=gap, reason=(
            f"{why}; {res.reason.split(': ', 1)[-1]} (re-initialisation "
            f"{self.reinitialisations})"))

    def _reinitialise(self, m: Measurement, d2: float, limit: float,
                      gap: float) -> UpdateResult:
        """Start again from the measurements of the run of outliers: the last position
        (a GNSS fix's, or a radar measurement's; carried to now by the last velocity,
        when there is one), the last velocity (else none: the wide prior of the first
        start), each covariance ``REINIT_INFLATION`` times the measurement's, so that
        the measurements after it, not the restart, make the estimate."""
        n = self.consecutive_outliers
        t = float(m.time_s)
        tp, zp, rp, from_what = self._run["position"]
        x = np.zeros(6)
        p = np.zeros((6, 6))
        vel = self._run.get("velocity")
        x[:3] = zp
        p[:3, :3] = rp
        if vel is not None:
            tv, zv, rv, _ = vel
            x[:3] = zp + zv * (t - tp)
            p[:3, :3] = rp + rv * (t - tp) ** 2
            x[3:] = zv
            p[3:, 3:] = rv
            what = f"the velocity of {tv:.3f} s"
        else:
            p[3:, 3:] = self.settings.initial_sigma_velocity_mps ** 2 * np.eye(3)
            what = (f"no velocity (its prior "
                    f"{self.settings.initial_sigma_velocity_mps:g} m/s)")
        p *= REINIT_INFLATION
        self.x, self.p, self.time_s = x, 0.5 * (p + p.T), t
        self._last[m.source] = t
        self.consecutive_outliers = 0
        self._run.clear()
        self.reinitialisations += 1
        reason = (f"{m.source}: {n} measurements in a row gated as outliers (this one "
                  f"d^2 {d2:.4g} against {limit:.4g}): the track is lost; the filter "
                  f"starts again at {t:.3f} s from {from_what} of {tp:.3f} s and {what},"
                  f" sigmas {math.sqrt(REINIT_INFLATION):g} times the measurements' "
                  f"(re-initialisation {self.reinitialisations})")
        return UpdateResult(Outcome.REINITIALISED, reason, m.source, t, mahalanobis_d2=d2,
                            threshold_d2=limit, gap_s=gap, estimate=self.estimate())


@dataclass(frozen=True)
class _Innovation:
    """A measurement's innovation ``y``, Jacobian ``h`` and covariance ``r`` at the
    predicted state; ``note`` what was left out of it; ``miss`` the innovation in words;
    ``run`` what to restart from should it be gated ({"position"/"velocity": (z, R,
    what)}, site ENU)."""

    y: np.ndarray
    h: np.ndarray
    r: np.ndarray
    note: str
    miss: str
    run: dict[str, tuple[np.ndarray, np.ndarray, str]]
    #: a nonlinear model's (residual z - h(x), H(x)) at another state: the update is
    #: then iterated (None: a linear model, one step)
    relinearise: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]] | None = None


#: an iterated update stops when a relinearisation moves the state by less than this
#: (m, m/s; assumed: 1e-3 of the smallest sigma the filter reaches, ~1 m and 0.1 m/s) ...
ITERATION_TOL = np.array([1e-3] * 3 + [1e-4] * 3)
#: ... or after this many linearisations (a Gauss-Newton step on a model this smooth
#: converges in 2-4 from the wide prior of a start; measured in test_tracking_radar)
MAX_ITERATIONS = 10


def _iterated_gain(inn: _Innovation, x_pred: np.ndarray, p_pred: np.ndarray
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    """The iterated EKF's update (Bell & Cathey 1993: Gauss-Newton on the MAP cost):
    ``x_(i+1) = x_pred + K_i (z - h(x_i) - H_i (x_pred - x_i))``, ``K_i`` with ``H_i =
    H(x_i)``; the first step is the EKF's. (state, gain, H, linearisations)."""
    x_i, h_i, y_i = x_pred, inn.h, inn.y
    n = 1
    while True:
        s_i = h_i @ p_pred @ h_i.T + inn.r
        gain = np.linalg.solve(s_i, h_i @ p_pred).T
        x_next = x_pred + gain @ (y_i - h_i @ (x_pred - x_i))
        done = bool(np.all(np.abs(x_next - x_i) <= ITERATION_TOL))
        x_i = x_next
        if done or inn.relinearise is None or n >= MAX_ITERATIONS:
            return x_i, gain, h_i, n
        y_i, h_i = inn.relinearise(x_i)
        n += 1


#: after this many measurements in a row gated as outliers the track is taken as lost
#: and the filter starts again from the measurements. A good measurement is gated with
#: probability 1 - GATE_PROBABILITY = 1e-3, so a right filter sees 5 in a row of them
#: once in 1e15; true outliers at the few-% rate of a poor receiver make a run of 5 once
#: in ~1e7-1e8 measurements (weeks of 10 Hz tracking); and at 10 Hz with a position and a
#: velocity a fix, 5 measurements are 0.25-0.5 s lost (the IIP moves ~1 km/s in the burn)
REINIT_OUTLIERS = 5
#: the restart's covariance: this times the measurements' (10 times their sigmas)
REINIT_INFLATION = 100.0
__all__ += ["REINIT_OUTLIERS", "LOW_SPEED_MPS", "SeparatedBody"]


# -- lift-off from the first fixes -----------------------------------------------------------

#: a fix is off the launcher when its speed exceeds this (m/s; assumed: 20 sigma of a
#: 0.5 m/s Doppler velocity, so that noise on the pad never triggers it) ...
LIFTOFF_SPEED_MPS = 10.0
#: ... or, from positions alone, its distance from the launcher this (m; assumed: 5
#: sigma of a 10 m single-frequency position)
LIFTOFF_DISTANCE_M = 50.0


class LiftoffDetector:
    """The lift-off epoch from the first fixes off the launcher: the first measurement
    whose speed exceeds ``LIFTOFF_SPEED_MPS`` (or whose distance from the launcher
    exceeds ``LIFTOFF_DISTANCE_M``) is placed on the nominal flight's speed (distance)
    against time since lift-off (``sim.ascent.simulate`` of the rocket at the nominal
    setting, in the environment), and the epoch is its stamp minus that time. The
    first seconds of a flight are the thrust's, nearly independent of the setting and
    the wind (the gravity term g sin(elevation) is 0.15 m/s^2 apart between 80 and 90
    deg, against ~100 m/s^2 of thrust)."""

    def __init__(self, rocket: Rocket, env: Environment, elevation_deg: float = 80.0,
                 azimuth_deg: float = 0.0) -> None:
        from sounding_ros.sim.ascent import simulate
        res = simulate(rocket, env, elevation_deg=elevation_deg, azimuth_deg=azimuth_deg)
        # the rail (its travel and speed), then the free flight (its history begins at
        # the rail's exit): the distance from the launcher is the rail's travel plus the
        # centre of mass's start up the rail
        rail = res.rail
        if rail is None:
            raise FlightError(f"rocket {rocket.name!r}: the nominal flight has no rail "
                              "phase to find the lift-off on")
        p = np.asarray(res.state, float)[:, :3]
        d_fly = np.linalg.norm(p, axis=1)
        start = float(d_fly[0]) - float(rail.travel_m[-1])
        t = np.concatenate([rail.time_s, res.time_s[1:]])
        v = np.concatenate([np.abs(rail.velocity_mps),
                            np.linalg.norm(np.asarray(res.velocity_enu_mps, float)[1:],
                                           axis=1)])
        d = np.concatenate([np.asarray(rail.travel_m) + start, d_fly[1:]])
        # the monotonic start: up to the first maximum of the speed (burnout)
        end = int(np.argmax(v)) + 1
        self._t, self._v = t[:end], np.maximum.accumulate(v[:end])
        self._d = np.maximum.accumulate(d[:end])
        self.env = env
        self.epoch_s = math.nan
        self.reason = ""

    @property
    def detected(self) -> bool:
        return math.isfinite(self.epoch_s)

    def offer(self, stamp_s: float, *, speed_mps: float = math.nan,
              position_lla: tuple[float, float, float] | None = None) -> bool:
        """A measurement at ``stamp_s`` (any clock: POSIX s): True when it fixed the
        epoch (then ``epoch_s`` and ``reason`` say it)."""
        if self.detected or not math.isfinite(stamp_s):
            return False
        if math.isfinite(speed_mps) and speed_mps >= LIFTOFF_SPEED_MPS:
            t = float(np.interp(speed_mps, self._v, self._t))
            what = f"speed {speed_mps:.1f} m/s"
        elif position_lla is not None and all(math.isfinite(c) for c in position_lla):
            st = TrackState.from_geodetic(self.env, 0.0, *position_lla)
            dist = float(np.linalg.norm(st.position_enu_m))
            if dist < LIFTOFF_DISTANCE_M:
                return False
            t = float(np.interp(dist, self._d, self._t))
            what = f"{dist:.1f} m from the launcher"
        else:
            return False
        self.epoch_s = stamp_s - t
        self.reason = (f"lift-off at {self.epoch_s:.3f} s (POSIX): the fix at {stamp_s:.3f} s"
                       f" ({what}) is {t:.3f} s into the nominal flight")
        return True
