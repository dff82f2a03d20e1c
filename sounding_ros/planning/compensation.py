"""Rapid wind compensation: wind weighting plus pattern search (paper eqs 26-28).

1. **Weighting factors** (eq 27). For the rocket at its nominal launcher setting, a
   constant wind W is applied from the ground up to layer i (calm above) and the flight
   is simulated to the target dynamic pressure; the factor of that layer is the share
   of the full-profile effect on the velocity's elevation angle there,
   p_i = (gamma_0 - gamma_i) / (gamma_0 - gamma_full), with gamma_0 the no-wind angle
   (printed eq 27 writes the launch elevation phi_0 where the no-wind gamma_pk is meant:
   with phi_0 the factor of "no wind at all" would not be 0). The same is done for the
   cross wind with the velocity's azimuth. The factors form the weighting curve
   (Figure 4): 0 at the ground, 1 at the target altitude.
2. **Ballistic wind** (eq 26): W_b = sum_i (p_i - p_{i-1}) w_i, w_i the mean wind of the
   profile between layers i-1 and i; split into its range (along the launch azimuth)
   and cross components.
3. **Preliminary setting**: unit-wind effect coefficients (the change of the objective per
   m/s of ballistic wind, and per degree of elevation or azimuth, from the same
   simulations) give the launcher correction, as ranges do with their ballistic tables.
4. **Pattern search** (eq 28): from the preliminary setting, poll x +- l along each
   parameter, move and expand the mesh on success, contract it by beta on failure; stop
   when the mesh is below its tolerance or the objective below its error tolerance.

Objectives: ``separation_altitude`` (the paper's f = |h - h0|, h the altitude at which
the dynamic pressure falls to the target on the way up; elevation only, azimuth from the
cross-wind correction) and ``impact`` (the spent rocket's impact point, or the sonde's
landing point, brought to its no-wind position; elevation and azimuth).

Environments: the solution is flown in the environment it is given (its site, Earth,
atmosphere, wind and above-top policy). The weighting curve is a property of the rocket
at the site: its unit-wind flights are flown over the same site and Earth in the
standard atmosphere (calm above the step), whatever the measured atmosphere, so that one
curve serves every sounding; the pattern search then works in the real environment.

The weighting factors and coefficients are cached on disk, keyed by everything they
depend on (the rocket's content hash, the curve's environment, the nominal setting, the
target, the layer grid, this module's version), and recomputed when any changes.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import tempfile
import threading
import time
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import asdict, dataclass, field, fields, replace
from functools import partial
from pathlib import Path
from typing import TYPE_CHECKING, Protocol

import numpy as np

from sounding_ros.env.environment import Environment
from sounding_ros.env.site import LaunchSite
from sounding_ros.env.wind import WindProfile
from sounding_ros.errors import OutOfReachError
from sounding_ros.sim.ascent import FlightOptions, dcm_from_quaternions, simulate
from sounding_ros.sim.mission import MissionOptions, simulate_mission
from sounding_ros.vehicle.rocket import Rocket

__all__ = ["CompensationSettings", "WeightingCurve", "WeightingCoefficients",
           "CompensationResult", "Evaluator", "LocalEvaluator", "weighting_curve",
           "ballistic_wind", "compensate", "rocket_fingerprint", "curve_key",
           "curve_environment", "OBJECTIVES", "OBJECTIVE_METHODS", "Objective",
           "CACHE_VERSION", "tilt_from_setting", "setting_from_tilt"]

# 7: point-mass steps clipped onto wind knots; 6: the non-rolling ascent and refined event
# roots; 5: the motor's impact is the mission's tumbling motor; 4: content keys
CACHE_VERSION = "7"

#: Default layer tops for the weighting curve, m above the launcher.
DEFAULT_LAYERS_M = tuple([250.0, 500.0, 1000.0, 1500.0, 2000.0, 3000.0, 4000.0, 5000.0,
                          6000.0, 7000.0, 8000.0, 9000.0, 10000.0, 12000.0, 14000.0,
                          16000.0, 18000.0, 20000.0, 23000.0, 26000.0, 30000.0,
                          35000.0, 40000.0, 45000.0, 50000.0, 55000.0, 60000.0,
                          65000.0, 70000.0, 80000.0])


@dataclass(frozen=True)
class CompensationSettings:
    target_q_pa: float = 10.0
    target_altitude_m: float = 66000.0
    objective: str = "separation_altitude"
    impact_body: str = "motor"                # "motor" or "sonde" (impact objective)
    # the no-wind setting the compensation starts from; None: the elevation that meets
    # the target in calm air (separation_altitude), or 85 deg (impact)
    nominal_elevation_deg: float | None = None
    nominal_azimuth_deg: float = 0.0
    # the unit wind of the weighting simulations: small, because the response of a slow
    # rail exit to wind is far from linear beyond a few m/s
    weighting_wind_mps: float = 2.0
    layers_m: tuple[float, ...] = DEFAULT_LAYERS_M
    initial_mesh_deg: float = 0.1
    mesh_tolerance_deg: float = 1e-4
    error_tolerance_m: float = 0.5
    # a solution that misses the target by more is reported as failed, whatever the
    # search did. Separation altitude: the paper reports its solutions "almost within
    # 10 m". Impact point: assumed, 100 m, two orders below the spent motor's 1-sigma
    # landing dispersion (~10 km, docs/dispersion.md)
    acceptable_residual_m: float = 10.0
    acceptable_impact_residual_m: float = 100.0

    @property
    def acceptable_m(self) -> float:
        return (self.acceptable_residual_m if self.objective == "separation_altitude"
                else self.acceptable_impact_residual_m)
    expansion: float = 2.0
    contraction: float = 0.5                  # beta
    max_iterations: int = 60
    rtol: float = 1e-7
    threads: int = 2
    # the launcher's largest tilt from the vertical, deg (90 - its lowest elevation): no
    # setting beyond it is flown, and a solution that would need more is refused,
    # saying so. The default, 80 (elevations down to 10 deg), is no launcher's: give
    # the range's own
    max_tilt_deg: float = 80.0

    @property
    def min_elevation_deg(self) -> float:
        return 90.0 - self.max_tilt_deg

    def __post_init__(self) -> None:
        if self.objective not in OBJECTIVES:
            raise ValueError(f"objective = {self.objective!r}: must be one of {OBJECTIVES}")
        if self.impact_body not in ("motor", "sonde"):
            raise ValueError(f"impact_body = {self.impact_body!r}: must be motor or sonde")
        if not self.target_q_pa > 0.0:
            raise ValueError(f"target_q_pa = {self.target_q_pa!r}: must be positive")
        if not (0.0 < self.max_tilt_deg <= 80.0):
            raise ValueError(f"max_tilt_deg = {self.max_tilt_deg!r}: must be in (0, 80] "
                             "(deg from the vertical; elevations down to 10 deg)")
        if not (0.0 < self.contraction < 1.0):
            raise ValueError(f"contraction = {self.contraction!r}: must be in (0, 1)")
        if not self.expansion >= 1.0:
            raise ValueError(f"expansion = {self.expansion!r}: must be >= 1")
        if self.nominal_elevation_deg is not None and not (
                0.0 < self.nominal_elevation_deg <= 90.0):
            raise ValueError(f"nominal_elevation_deg = {self.nominal_elevation_deg!r}: "
                             "must be in (0, 90]")


@dataclass(frozen=True)
class WeightingCoefficients:
    """The unit-wind and unit-angle effects at the nominal setting, and its nominal
    values (step 3 of the method), from the weighting curve's own flights: central
    differences about calm air. The impact objective's (ENU east, north; None for
    separation_altitude) are forward differences of the landing point."""

    nominal_elevation_deg: float
    h_nominal_m: float                  # altitude at the target q, calm air
    gamma_nominal_deg: float            # the velocity's elevation there
    psi_nominal_deg: float              # and its azimuth
    dh_dwind_range_m_per_mps: float
    dh_delev_m_per_deg: float
    dpsi_dwind_cross_deg_per_mps: float
    dgamma_dwind_range_deg_per_mps: float
    impact_nominal_en_m: tuple[float, float] | None = None
    dimpact_dwind_range_en_m_per_mps: tuple[float, float] | None = None
    dimpact_dwind_cross_en_m_per_mps: tuple[float, float] | None = None
    dimpact_delev_en_m_per_deg: tuple[float, float] | None = None

    def to_json(self) -> dict:
        """By field name; the impact objective's only when set, as lists."""
        out: dict = {}
        for f in fields(self):
            value = getattr(self, f.name)
            if value is not None:
                out[f.name] = list(value) if isinstance(value, tuple) else value
        return out

    @classmethod
    def from_json(cls, d: dict) -> WeightingCoefficients:
        """The inverse of :meth:`to_json` (TypeError on a name it does not know)."""
        values: dict = {k: tuple(v) if isinstance(v, list) else v for k, v in d.items()}
        return cls(**values)


@dataclass(frozen=True)
class WeightingCurve:
    """Weighting factors against altitude (Figure 4) and unit-wind coefficients."""

    altitude_m: np.ndarray          # layer tops, m above MSL
    factor_range: np.ndarray        # p_i for wind along the launch azimuth
    factor_cross: np.ndarray        # p_i for wind across it
    coefficients: WeightingCoefficients
    key: str
    simulations: int
    wall_time_s: float
    from_cache: bool = False

    def to_json(self) -> dict:
        return {"altitude_m": self.altitude_m.tolist(),
                "factor_range": self.factor_range.tolist(),
                "factor_cross": self.factor_cross.tolist(),
                "coefficients": self.coefficients.to_json(), "key": self.key,
                "simulations": self.simulations, "wall_time_s": self.wall_time_s}


@dataclass
class CompensationResult:
    elevation_deg: float
    azimuth_deg: float
    preliminary_elevation_deg: float
    preliminary_azimuth_deg: float
    nominal_elevation_deg: float
    nominal_azimuth_deg: float
    objective: str
    target_q_pa: float
    target_altitude_m: float
    altitude_at_target_q_before_m: float
    altitude_at_target_q_after_m: float
    residual_m: float
    ballistic_wind_east_mps: float
    ballistic_wind_north_mps: float
    ballistic_wind_range_mps: float
    ballistic_wind_cross_mps: float
    iterations: int
    simulations: int
    wall_time_s: float
    weighting_simulations: int
    weighting_from_cache: bool
    converged: bool
    message: str = ""
    trace: list = field(default_factory=list)    # (elevation, azimuth, objective)
    notes: tuple[str, ...] = ()                  # what the method assumed
    method: str = "pattern search"              # or "newton-broyden" (impact), or both
    #: the weighting curve the compensation used (None: pattern search only); not in
    #: to_json() (its own to_json() is the report's weighting.json)
    weighting: WeightingCurve | None = field(default=None, repr=False, compare=False)

    def to_json(self) -> dict:
        d = asdict(replace(self, weighting=None))
        d.pop("weighting")
        d["trace"] = [list(map(float, t)) for t in self.trace]
        return d


# -- simulations -------------------------------------------------------------------------

class Evaluator(Protocol):
    """What the compensation asks of whatever runs its simulations (:class:`LocalEvaluator`
    here; ``sounding_ros.ros.service_evaluator.ServiceEvaluator``, the
    ``wind_compensator`` node's, calls the simulator service). ``count``: the simulations
    run so far; ``at_target_q``: altitude_m, gamma_deg and psi_deg where the dynamic
    pressure falls to the target on the way up (NaN where it does not); ``impact``: the
    landing point, ENU (east, north), m."""

    count: int

    def fingerprint(self) -> str: ...

    def at_target_q(self, elev: float, az: float, env: Environment) -> dict: ...

    def impact(self, elev: float, az: float, env: Environment) -> np.ndarray: ...


def _evaluator(evaluator: Evaluator | None, rocket: Rocket | None,
               settings: CompensationSettings) -> Evaluator:
    """``evaluator``, else a :class:`LocalEvaluator` of ``rocket``."""
    if evaluator is not None:
        return evaluator
    if rocket is None:
        raise TypeError("no rocket and no evaluator: the simulations need one of them")
    return LocalEvaluator(rocket, settings)


class LocalEvaluator:
    """Runs (and counts) the simulations the method needs, in this process.

    Each call names the environment to fly in. Any :class:`Evaluator` can stand in for
    it: the ``wind_compensator`` node passes one that calls the trajectory-simulator
    service (``sounding_ros.ros.service_evaluator``). Methods may be called from several
    threads.
    """

    def __init__(self, rocket: Rocket, settings: CompensationSettings):
        self.rocket, self.s = rocket, settings
        self.count = 0
        self._lock = threading.Lock()
        self._ascent_opts = FlightOptions(
            rtol=settings.rtol, stop="apogee", q_crossings_pa=(),
            separation_trigger="dynamic_pressure", separation_value=settings.target_q_pa)

    def fingerprint(self) -> str:
        return rocket_fingerprint(self.rocket)

    def _counted(self) -> None:
        with self._lock:
            self.count += 1

    def at_target_q(self, elev: float, az: float, env: Environment) -> dict:
        """Altitude, velocity elevation and azimuth where q falls to the target."""
        self._counted()
        res = simulate(self.rocket, env, elevation_deg=elev, azimuth_deg=az,
                       options=self._ascent_opts)
        ev = res.event("separation")
        if ev is None:
            return {"altitude_m": math.nan, "gamma_deg": math.nan, "psi_deg": math.nan}
        v = dcm_from_quaternions(ev.state[None, 6:10])[0] @ ev.state[3:6]
        return {"altitude_m": ev.altitude_m,
                "gamma_deg": math.degrees(math.atan2(v[2], math.hypot(v[0], v[1]))),
                "psi_deg": math.degrees(math.atan2(v[0], v[1]))}

    def impact(self, elev: float, az: float, env: Environment) -> np.ndarray:
        """ENU (east, north) of the chosen body's landing point."""
        self._counted()
        if self.rocket.recovery is not None:
            # the bodies of the mission (the spent motor tumbles down after separation),
            # as the graph's simulator and the dispersion fly them -- not the whole
            # rocket flown ballistically to the ground, which lands elsewhere (964 m on
            # the shear profile)
            m = simulate_mission(self.rocket, env, elevation_deg=elev, azimuth_deg=az,
                                 options=MissionOptions(
                                     flight=FlightOptions(rtol=self.s.rtol,
                                                          q_crossings_pa=()),
                                     close_approach_window_s=0.0))
            track = m.sonde if self.s.impact_body == "sonde" else m.motor
            p = (track.position_enu_m[-1] if track is not None and track.landed
                 else (math.nan,) * 3)
        else:
            res = simulate(self.rocket, env, elevation_deg=elev, azimuth_deg=az,
                           options=FlightOptions(rtol=self.s.rtol, q_crossings_pa=()))
            ev = res.event("impact")
            p = ev.state[:3] if ev is not None else (math.nan,) * 3
        return np.array([p[0], p[1]])


if TYPE_CHECKING:   # mypy: the local evaluator is an Evaluator
    _AN_EVALUATOR: type[Evaluator] = LocalEvaluator


def curve_environment(env: Environment) -> Environment:
    """The environment of the weighting curve's flights: the site, Earth and policy of
    ``env`` in calm standard air (module docstring)."""
    return Environment(site=env.site, earth=env.earth, above_top=env.above_top)


def _unit_vectors(azimuth_deg: float) -> tuple[np.ndarray, np.ndarray]:
    """(range, cross) horizontal unit vectors (east, north) for a launch azimuth.

    Range points downrange; cross points to the right of it."""
    a = math.radians(azimuth_deg)
    rng = np.array([math.sin(a), math.cos(a)])
    cross = np.array([math.cos(a), -math.sin(a)])
    return rng, cross


def _step_wind(site: LaunchSite, top_m: float, vec_en: np.ndarray,
               ceiling_m: float = 150_000.0) -> WindProfile:
    """A constant wind from the ground up to ``top_m`` (above MSL), calm above (up to
    ``ceiling_m``; the environment's policy above that blends it into calm anyway)."""
    lo = min(site.altitude_m, top_m - 2.0)
    if top_m >= ceiling_m - 1.0:
        alts = [lo, ceiling_m]
        e = [vec_en[0]] * 2
        n = [vec_en[1]] * 2
    else:
        alts = [lo, top_m, top_m + 1.0, ceiling_m]
        e = [vec_en[0], vec_en[0], 0.0, 0.0]
        n = [vec_en[1], vec_en[1], 0.0, 0.0]
    return WindProfile(altitude_m=alts, east_mps=e, north_mps=n, source="synthetic",
                       provenance=f"step wind to {top_m:.0f} m")


# -- weighting curve -------------------------------------------------------------------

def _cache_dir() -> Path:
    base = os.environ.get("SOUNDING_CACHE_DIR")
    if base:
        return Path(base)
    return Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "sounding_ros"


def rocket_fingerprint(rocket: Rocket) -> str:
    """The rocket's content hash (:meth:`Rocket.fingerprint`): every mass, motor,
    aerodynamic, rail and recovery value, whichever file or edit it came from."""
    return rocket.fingerprint()


def curve_key(rocket: Rocket | str, env: Environment, s: CompensationSettings) -> str:
    """The cache key: a rocket (or its fingerprint), the curve's environment (its
    content hash: site, Earth, atmosphere, policy) and the settings."""
    fp = rocket if isinstance(rocket, str) else rocket_fingerprint(rocket)
    parts = {"v": CACHE_VERSION, "rocket": fp,
             "environment": curve_environment(env).fingerprint(),
             "elev": s.nominal_elevation_deg, "az": s.nominal_azimuth_deg,
             "target_m": s.target_altitude_m if s.nominal_elevation_deg is None else None,
             "q": s.target_q_pa, "rtol": s.rtol,
             "layers": list(s.layers_m), "w": s.weighting_wind_mps,
             "objective": s.objective, "body": s.impact_body}
    return hashlib.sha256(json.dumps(parts, sort_keys=True).encode()).hexdigest()[:24]


def weighting_curve(rocket: Rocket | None, env: Environment,
                    settings: CompensationSettings, *, use_cache: bool = True,
                    evaluator: Evaluator | None = None) -> WeightingCurve:
    """The weighting factors and unit-wind coefficients at ``env``'s site, from the disk
    cache if valid (flown in :func:`curve_environment`)."""
    ev = _evaluator(evaluator, rocket, settings)
    calm = curve_environment(env)
    key = curve_key(ev.fingerprint(), calm, settings)
    path = _cache_dir() / f"weighting-{key}.json"
    cached = _read_cached_curve(path, key) if use_cache else None
    if cached is not None:
        return cached
    t0 = time.perf_counter()
    count0 = ev.count
    s = settings
    e0 = _nominal_elevation(ev, s, calm)
    tops = [calm.site.altitude_m + h for h in s.layers_m]
    jobs = _weighting_flights(calm, s, e0, tops)
    with ThreadPoolExecutor(max_workers=s.threads) as pool:
        out = dict(zip([j[0] for j in jobs],
                       pool.map(lambda j: ev.at_target_q(j[1], j[2], j[3]), jobs)))
    fr, fc = _weighting_factors(out, len(tops))
    impact = _impact_coefficients(ev, calm, s, e0) if s.objective == "impact" else {}
    coeff = WeightingCoefficients(**_unit_wind_coefficients(out, e0, s.weighting_wind_mps),
                                  **impact)
    curve = WeightingCurve(np.array(tops), fr, fc, coeff, key, ev.count - count0,
                           time.perf_counter() - t0, False)
    if use_cache:
        _write_cached_curve(path, curve)
    return curve


def _read_cached_curve(path: Path, key: str) -> WeightingCurve | None:
    """The curve cached at ``path``; None when there is none or it is damaged (it is
    then recomputed)."""
    if not path.exists():
        return None
    try:
        d = json.loads(path.read_text())
        return WeightingCurve(np.array(d["altitude_m"]), np.array(d["factor_range"]),
                              np.array(d["factor_cross"]),
                              WeightingCoefficients.from_json(d["coefficients"]), key,
                              int(d["simulations"]), float(d["wall_time_s"]), True)
    except (ValueError, KeyError, TypeError, OSError):
        return None


def _write_cached_curve(path: Path, curve: WeightingCurve) -> None:
    """The curve written whole (a temporary file of its own, renamed: two processes
    caching one curve never write into one file); a read-only cache only costs time."""
    tmp = None
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, name = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
        tmp = Path(name)
        with os.fdopen(fd, "w") as fh:
            fh.write(json.dumps(curve.to_json()))
        tmp.replace(path)
    except OSError:
        if tmp is not None:
            tmp.unlink(missing_ok=True)


def _step_environment(calm: Environment, top_m: float, vec_en: np.ndarray) -> Environment:
    """``calm`` with a constant wind ``vec_en`` up to ``top_m`` (:func:`_step_wind`)."""
    return calm.with_wind(_step_wind(calm.site, top_m, vec_en))


def _weighting_flights(calm: Environment, s: CompensationSettings, e0: float,
                       tops: list[float]) -> list[tuple[str, float, float, Environment]]:
    """The curve's flights to the target q, (name, elevation, azimuth, environment):
    the nominal, the unit wind up to each layer top (range ``r<i>``, cross ``c<i>``),
    the full unit winds both ways and the elevation half a degree either side."""
    a0 = s.nominal_azimuth_deg
    rng, cross = _unit_vectors(a0)
    w = s.weighting_wind_mps
    jobs = [("nominal", e0, a0, calm), ("elev+", e0 + 0.5, a0, calm)]
    jobs += [(f"r{i}", e0, a0, _step_environment(calm, h, w * rng))
             for i, h in enumerate(tops)]
    jobs += [(f"c{i}", e0, a0, _step_environment(calm, h, w * cross))
             for i, h in enumerate(tops)]
    jobs += [("r_full", e0, a0, _step_environment(calm, 150_000.0, w * rng)),
             ("r_full-", e0, a0, _step_environment(calm, 150_000.0, -w * rng)),
             ("c_full", e0, a0, _step_environment(calm, 150_000.0, w * cross)),
             ("c_full-", e0, a0, _step_environment(calm, 150_000.0, -w * cross)),
             ("elev-", e0 - 0.5, a0, calm)]
    return jobs


def _weighting_factors(out: dict[str, dict], n: int) -> tuple[np.ndarray, np.ndarray]:
    """Eq 27 for each of the ``n`` layers, range and cross (module docstring)."""
    g0, p0 = out["nominal"]["gamma_deg"], out["nominal"]["psi_deg"]
    dg_full = g0 - out["r_full"]["gamma_deg"]
    dp_full = _wrap(p0 - out["c_full"]["psi_deg"])
    fr = np.array([(g0 - out[f"r{i}"]["gamma_deg"]) / dg_full for i in range(n)])
    fc = np.array([_wrap(p0 - out[f"c{i}"]["psi_deg"]) / dp_full for i in range(n)])
    return fr, fc


def _unit_wind_coefficients(out: dict[str, dict], e0: float, w: float) -> dict:
    """The fields of :class:`WeightingCoefficients` from the curve's flights: the
    nominal values and central differences about calm air."""
    return {
        "nominal_elevation_deg": e0,
        "h_nominal_m": out["nominal"]["altitude_m"],
        "gamma_nominal_deg": out["nominal"]["gamma_deg"],
        "psi_nominal_deg": out["nominal"]["psi_deg"],
        "dh_dwind_range_m_per_mps": (out["r_full"]["altitude_m"]
                                     - out["r_full-"]["altitude_m"]) / (2 * w),
        "dh_delev_m_per_deg": (out["elev+"]["altitude_m"] - out["elev-"]["altitude_m"]) / 1.0,
        "dpsi_dwind_cross_deg_per_mps": _wrap(out["c_full"]["psi_deg"]
                                              - out["c_full-"]["psi_deg"]) / (2 * w),
        "dgamma_dwind_range_deg_per_mps": (out["r_full"]["gamma_deg"]
                                           - out["r_full-"]["gamma_deg"]) / (2 * w),
    }


def _impact_coefficients(ev: Evaluator, calm: Environment, s: CompensationSettings,
                         e0: float) -> dict:
    """The impact objective's fields of :class:`WeightingCoefficients`: the nominal
    landing point and its change per m/s of full range and cross wind and per degree of
    elevation (four more flights)."""
    a0 = s.nominal_azimuth_deg
    rng, cross = _unit_vectors(a0)
    w = s.weighting_wind_mps
    base = ev.impact(e0, a0, calm)
    d_range = ev.impact(e0, a0, _step_environment(calm, 150_000.0, w * rng)) - base
    d_cross = ev.impact(e0, a0, _step_environment(calm, 150_000.0, w * cross)) - base
    d_elev = ev.impact(e0 - 0.5, a0, calm) - base
    return {"impact_nominal_en_m": tuple(base.tolist()),
            "dimpact_dwind_range_en_m_per_mps": tuple((d_range / w).tolist()),
            "dimpact_dwind_cross_en_m_per_mps": tuple((d_cross / w).tolist()),
            "dimpact_delev_en_m_per_deg": tuple((d_elev / -0.5).tolist())}


def _nominal_elevation(ev: Evaluator, s: CompensationSettings, calm: Environment) -> float:
    """The given nominal elevation, or the one that meets the target in calm air."""
    if s.nominal_elevation_deg is not None:
        return s.nominal_elevation_deg
    if s.objective != "separation_altitude":
        return 85.0
    from scipy.optimize import brentq

    def altitude_over_target(e: float) -> float:
        return ev.at_target_q(e, s.nominal_azimuth_deg, calm)["altitude_m"] - \
            s.target_altitude_m
    hi = altitude_over_target(90.0)
    if not hi >= 0.0:
        raise OutOfReachError(f"target altitude {s.target_altitude_m:.0f} m at q = "
                              f"{s.target_q_pa:g} Pa is out of reach: a vertical launch "
                              f"reaches it at {hi + s.target_altitude_m:.0f} m")
    lo_e = 90.0
    lowest = (90.0, hi)           # the lowest altitude at the target q found so far
    for lo_e in (80.0, 70.0, 60.0, 45.0, 30.0):
        g_lo = altitude_over_target(lo_e)
        if g_lo < 0.0:
            break
        if math.isnan(g_lo):      # q never falls to the target on the way up
            raise OutOfReachError(
                f"target altitude {s.target_altitude_m:.0f} m at q = {s.target_q_pa:g} Pa "
                f"is out of reach: the lowest found is {lowest[1] + s.target_altitude_m:.0f}"
                f" m (at {lowest[0]:g} deg); at {lo_e:g} deg q does not fall to "
                f"{s.target_q_pa:g} Pa before apogee")
        lowest = (lo_e, g_lo)
    else:
        raise OutOfReachError(f"target altitude {s.target_altitude_m:.0f} m at q = "
                              f"{s.target_q_pa:g} Pa is out of reach: even at 30 deg it is "
                              f"reached at {lowest[1] + s.target_altitude_m:.0f} m")
    return float(brentq(altitude_over_target, lo_e, 90.0, xtol=1e-6))


def _azimuth(deg: float) -> float:
    """An azimuth in [0, 360), with a hair below 0 (rounding) taken as 0."""
    a = round(float(deg), 9) % 360.0
    return 0.0 if a >= 360.0 - 1e-9 else a


def _wrap(deg: float) -> float:
    return (deg + 180.0) % 360.0 - 180.0


def ballistic_wind(curve: WeightingCurve, env: Environment,
                   azimuth_deg: float) -> dict[str, float]:
    """Eq 26: the ballistic wind of the environment's wind (its policies included),
    east/north and range/cross, m/s."""
    rng, cross = _unit_vectors(azimuth_deg)
    base = env.site.altitude_m
    edges = np.concatenate([[min(base, curve.altitude_m[0] - 1.0)], curve.altitude_m])
    out: dict[str, float] = {}
    for name, factors, unit in (("range", curve.factor_range, rng),
                                ("cross", curve.factor_cross, cross)):
        p = np.concatenate([[0.0], factors])
        total = np.zeros(2)
        for i in range(1, len(edges)):
            # mean wind of the layer (edges[i-1], edges[i]]: Simpson on the profile
            hs = np.linspace(edges[i - 1], edges[i], 5)
            wv = env.wind_enu(hs)[:, :2]
            mean = (wv[0] + 4 * wv[1] + 2 * wv[2] + 4 * wv[3] + wv[4]) / 12.0
            total += (p[i] - p[i - 1]) * mean
        out[name] = float(total @ unit)
    east_north = out["range"] * rng + out["cross"] * cross
    return {"east_mps": float(east_north[0]), "north_mps": float(east_north[1]),
            "range_mps": out["range"], "cross_mps": out["cross"]}


# -- pattern search (eq 28) ------------------------------------------------------------------

def _pattern_search(objective: Callable[[np.ndarray], float], x0: np.ndarray,
                    s: CompensationSettings, threads: int, slope: float | None = None,
                    progress: Callable[[int, np.ndarray, float], None] | None = None):
    """Poll x +- l e_k; move and expand on success, contract by beta on failure, on
    ``objective(x)`` (m).

    The first mesh is ``initial_mesh_deg``, or, given the objective's slope (m/deg),
    the step that the slope predicts would close the error (bounded to [mesh_tol, 2])."""
    x = _clamp_elevation(np.array(x0, float), s.min_elevation_deg)
    fx = objective(x)
    mesh = s.initial_mesh_deg
    if slope and math.isfinite(fx) and abs(slope) > 0.0:
        mesh = min(2.0, max(s.mesh_tolerance_deg * 2.0, fx / abs(slope)))
    trace = [(*x, fx)]
    it = 0
    converged = False
    with ThreadPoolExecutor(max_workers=max(1, threads)) as pool:
        while it < s.max_iterations:
            if fx <= s.error_tolerance_m or mesh < s.mesh_tolerance_deg:
                # the search has ended; whether it found a solution is the caller's
                # check of the residual (a mesh that shrank around NaN found nothing)
                converged = True
                break
            it += 1
            polls = []
            for k in range(len(x)):
                for sign in (1.0, -1.0):
                    p = x.copy()
                    p[k] += sign * mesh
                    if k == 0 and not (s.min_elevation_deg <= p[0] <= 90.0):
                        continue  # outside the launcher's range: not polled
                    polls.append(p)
            values = list(pool.map(objective, polls))
            j = int(np.nanargmin(values)) if not all(map(math.isnan, values)) else -1
            if j >= 0 and values[j] < fx:
                gain = fx - values[j]
                x, fx = polls[j], values[j]
                if slope and gain > 0.0:
                    # expand, but only as far as the secant of this success says the
                    # remaining error needs (a poll that far would land near the optimum)
                    mesh = min(mesh * s.expansion,
                               max(mesh * fx / gain, s.mesh_tolerance_deg))
                else:
                    mesh *= s.expansion
            else:
                mesh *= s.contraction
            trace.append((*x, fx))
            if progress is not None:
                progress(it, x, fx)
    return x, fx, it, converged, trace


#: a Newton step this small (deg) that lowers no landing error is the landing point's
#: numerical noise, not a failed step (assumed: 1e-3 deg moves a 100 km impact ~2 m)
NOISE_STEP_DEG = 1e-3


def _clamp_elevation(x: np.ndarray, lowest_deg: float = 10.0) -> np.ndarray:
    """The setting x (elevation first) with its elevation in [lowest_deg, 90]."""
    x[0] = min(max(x[0], lowest_deg), 90.0)
    return x


def tilt_from_setting(elevation_deg: float, azimuth_deg: float) -> np.ndarray:
    """The launcher as its tilt vector (deg east, deg north): its tilt from the vertical,
    90 - elevation, towards its azimuth. Near the vertical the landing point is close to
    linear in it, not in (elevation, azimuth): there a small move of the launcher can be
    a large change of azimuth (Calisto in profile A: 85 deg at azimuth 0 is compensated
    at 85.4 deg, azimuth 270)."""
    r, a = 90.0 - float(elevation_deg), math.radians(float(azimuth_deg))
    return np.array([r * math.sin(a), r * math.cos(a)])


def setting_from_tilt(tilt: np.ndarray, azimuth_if_vertical_deg: float = 0.0
                      ) -> tuple[float, float]:
    """(elevation, azimuth) of a tilt vector (:func:`tilt_from_setting`)."""
    r = float(math.hypot(tilt[0], tilt[1]))
    if r == 0.0:
        return 90.0, float(azimuth_if_vertical_deg)
    return 90.0 - r, math.degrees(math.atan2(tilt[0], tilt[1]))


def _clamp_tilt(t: np.ndarray, max_tilt_deg: float = 80.0) -> np.ndarray:
    """The tilt vector t shortened to at most ``max_tilt_deg``."""
    r = float(math.hypot(t[0], t[1]))
    if r > max_tilt_deg:
        t *= max_tilt_deg / r
    return t


def _broyden(error: Callable[[np.ndarray], np.ndarray], x0: np.ndarray, J0: np.ndarray,
             s: CompensationSettings, max_evals: int = 16,
             progress: Callable[[int, np.ndarray, float], None] | None = None,
             f0: np.ndarray | None = None,
             clamp: Callable[[np.ndarray], np.ndarray] = _clamp_elevation):
    """Roots of the 2-D landing-point error(x) (m, east/north) by Newton steps with
    Broyden's rank-one updates of the Jacobian (m/deg), started from the wind-weighting
    preliminary and its Jacobian; x is the caller's launcher coordinates in degrees
    (the tilt vector, or elevation and azimuth), kept in bounds by ``clamp``. A step
    that does not reduce |error| is halved (three times at most); then the search gives
    up. Returns (x, |error|, steps taken, converged, trace); converged when |error| <=
    ``error_tolerance_m``, or when the next Newton step is below ``mesh_tolerance_deg``
    in both coordinates, or below ``NOISE_STEP_DEG`` and no fraction of it lowers
    |error| (the landing point's integration noise: a long-range vehicle's sits above
    the error tolerance, 0.66 m for the Nike-Apache at 1.4e-4 deg). The caller's
    verdict still holds the residual to the acceptable miss."""
    x = np.array(x0, float)
    fx = error(x) if f0 is None else np.asarray(f0, float)
    n = 1
    best = float(np.linalg.norm(fx))
    trace = [(*x, best)]
    J = np.array(J0, float)
    resolved = False
    while best > s.error_tolerance_m and n < max_evals:
        try:
            dx = np.linalg.solve(J, -fx)
        except np.linalg.LinAlgError:
            break
        if not np.all(np.isfinite(dx)):
            break
        size = float(np.max(np.abs(dx)))
        if size <= s.mesh_tolerance_deg:
            resolved = True
            break
        big = float(np.max(np.abs(dx)))
        if big > 5.0:                   # a step beyond the linear region: shorten it
            dx *= 5.0 / big
        for _ in range(4):
            xn = clamp(x + dx)
            fn = error(xn)
            n += 1
            if np.all(np.isfinite(fn)) and np.linalg.norm(fn) < best:
                break
            dx *= 0.5
            if n >= max_evals:
                break
        else:
            resolved = size <= NOISE_STEP_DEG
            break
        if not (np.all(np.isfinite(fn)) and np.linalg.norm(fn) < best):
            break
        step = xn - x
        J = J + np.outer((fn - fx) - J @ step, step) / float(step @ step)
        x, fx, best = xn, fn, float(np.linalg.norm(fn))
        trace.append((*x, best))
        if progress is not None:
            progress(len(trace) - 1, x, best)
    return x, best, len(trace) - 1, resolved or best <= s.error_tolerance_m, trace

# -- the objectives ------------------------------------------------------------------------

class ProgressReport:
    """``progress(phase, iteration, elevation_deg, azimuth_deg, residual_m)`` of
    :func:`compensate`, called with floats after each step; nothing when None."""

    def __init__(self, progress: Callable[[str, int, float, float, float], None] | None
                 ) -> None:
        self.progress = progress

    def __call__(self, phase: str, it: int, elev: float, az: float, miss: float) -> None:
        if self.progress is not None:
            self.progress(phase, it, float(elev), float(az), float(miss))


@dataclass(frozen=True)
class SearchProblem:
    """What an objective's search starts from: the evaluator, the environment of the
    solution, the settings, the weighting curve (None: pattern search only), the nominal
    and the preliminary settings (elevation, azimuth; deg) and the progress report."""

    evaluator: Evaluator
    env: Environment
    settings: CompensationSettings
    curve: WeightingCurve | None
    nominal: tuple[float, float]
    preliminary: tuple[float, float]
    report: ProgressReport


@dataclass(frozen=True)
class SearchOutcome:
    """The setting a search ended at, the search's own objective there (``miss``, m),
    its iterations, whether it ended (mesh or error tolerance; not yet whether the miss
    is acceptable: :func:`_verdict`), its trace of (elevation, azimuth, objective) and
    the method that found it."""

    elevation_deg: float
    azimuth_deg: float
    miss: float
    iterations: int
    ended: bool
    trace: list
    method: str


@dataclass(frozen=True)
class Objective:
    """One objective of the compensation, as :data:`OBJECTIVE_METHODS` holds it.

    ``correction(coefficients, ballistic wind, azimuth, settings)``: the preliminary
    (elevation, azimuth) correction of the nominal setting, deg; ``search(problem)``:
    the setting, from the preliminary; ``residual(outcome, after, settings)``: the miss
    reported (``after``: the flight to the target q at the setting found);
    ``needs_preliminary``: a weighting that gives no preliminary is an error (else the
    search starts from the nominal setting); ``unmet``: what a non-finite residual
    means."""

    correction: Callable[[WeightingCoefficients, dict[str, float], float,
                          CompensationSettings], tuple[float, float]]
    search: Callable[[SearchProblem], SearchOutcome]
    residual: Callable[[SearchOutcome, dict, CompensationSettings], float]
    needs_preliminary: bool
    unmet: Callable[[CompensationSettings], str]


def _separation_altitude_correction(c: WeightingCoefficients, bw: dict[str, float],
                                    azimuth_deg: float, s: CompensationSettings
                                    ) -> tuple[float, float]:
    """The elevation that the unit-wind coefficients say meets the target altitude in
    the ballistic range wind; the azimuth turned against the cross wind's drift of the
    flight azimuth (a cross wind also lowers the separation point: the tilt adds in
    quadrature); the pattern search then meets the altitude by the elevation alone
    (eq 28)."""
    de = (s.target_altitude_m - c.h_nominal_m
          - c.dh_dwind_range_m_per_mps * bw["range_mps"]) / c.dh_delev_m_per_deg
    da = -c.dpsi_dwind_cross_deg_per_mps * bw["cross_mps"]
    return de, da


def _en(vector: tuple[float, float] | None) -> np.ndarray:
    if vector is None:
        raise ValueError("the weighting curve holds no impact coefficients (it was "
                         "computed for the separation_altitude objective)")
    return np.array(vector)


def _impact_correction(c: WeightingCoefficients, bw: dict[str, float], azimuth_deg: float,
                       s: CompensationSettings) -> tuple[float, float]:
    """The landing point's shift by the ballistic wind, taken back: the range error by
    the elevation, the cross error by the azimuth (a rotation about the pad)."""
    shift = (_en(c.dimpact_dwind_range_en_m_per_mps) * bw["range_mps"]
             + _en(c.dimpact_dwind_cross_en_m_per_mps) * bw["cross_mps"])
    rng, cross = _unit_vectors(azimuth_deg)
    radius = float(np.linalg.norm(_en(c.impact_nominal_en_m)))
    de_dir = _en(c.dimpact_delev_en_m_per_deg)
    de = -float(shift @ rng) / float(de_dir @ rng) if abs(de_dir @ rng) > 1e-9 else 0.0
    da = -math.degrees(float(shift @ cross) / radius) if radius > 1.0 else 0.0
    return de, da


class AltitudeMiss:
    """Eq 28's objective, |h - h0|: the miss of the target altitude at the target q, at
    an elevation (x[0]; no more than 90 deg) and the azimuth held."""

    def __init__(self, ev: Evaluator, env: Environment, azimuth_deg: float,
                 target_altitude_m: float) -> None:
        self.ev, self.env = ev, env
        self.azimuth_deg, self.target_altitude_m = azimuth_deg, target_altitude_m

    def __call__(self, x: np.ndarray) -> float:
        r = self.ev.at_target_q(min(90.0, float(x[0])), self.azimuth_deg, self.env)
        return abs(r["altitude_m"] - self.target_altitude_m)


class LandingError:
    """The landing point's error from its target, ENU (east, north), m: at a setting
    (elevation no more than 90 deg, azimuth), at a tilt vector (:func:`tilt_from_setting`;
    the vertical at ``azimuth_if_vertical_deg``), and as a distance (the pattern
    search's objective)."""

    def __init__(self, ev: Evaluator, env: Environment, target_en_m: np.ndarray,
                 azimuth_if_vertical_deg: float) -> None:
        self.ev, self.env, self.target_en_m = ev, env, target_en_m
        self.azimuth_if_vertical_deg = azimuth_if_vertical_deg

    def at_setting(self, x: np.ndarray) -> np.ndarray:
        return self.ev.impact(min(90.0, float(x[0])), float(x[1]), self.env) - \
            self.target_en_m

    def at_tilt(self, tilt: np.ndarray) -> np.ndarray:
        e, a = setting_from_tilt(tilt, self.azimuth_if_vertical_deg)
        return self.at_setting(np.array([e, a]))

    def distance(self, x: np.ndarray) -> float:
        return float(np.linalg.norm(self.at_setting(x)))


def _search_separation_altitude(p: SearchProblem) -> SearchOutcome:
    """Eq 28: the pattern search on the elevation, the preliminary azimuth held; its
    first mesh from the weighting's altitude-per-degree slope."""
    s, az_fixed = p.settings, p.preliminary[1]
    slope = None if p.curve is None else p.curve.coefficients.dh_delev_m_per_deg

    def report(i: int, x: np.ndarray, miss: float) -> None:
        p.report("pattern search", i, x[0], az_fixed, miss)
    x, fx, it, ended, trace = _pattern_search(
        AltitudeMiss(p.evaluator, p.env, az_fixed, s.target_altitude_m),
        np.array([p.preliminary[0]]), s, s.threads, slope, report)
    return SearchOutcome(float(x[0]), az_fixed, fx, it, ended,
                         [(t[0], az_fixed, t[1]) for t in trace], "pattern search")


def _tilt_jacobian(error: LandingError, tilt0: np.ndarray, at_tilt0: np.ndarray,
                   step_deg: float = 0.25) -> np.ndarray:
    """The landing error's Jacobian in the tilt vector (m/deg), by forward differences
    of ``step_deg`` of tilt east, then north."""
    cols = []
    for k in range(2):
        tk = tilt0.copy()
        tk[k] += step_deg
        cols.append((error.at_tilt(tk) - at_tilt0) / step_deg)
    return np.column_stack(cols)


def _newton_in_tilt(error: LandingError, p: SearchProblem) -> SearchOutcome:
    """2-D root finding on the landing point: Newton with Broyden updates from the
    preliminary, the Jacobian from finite differences there (in wind the landing point
    does not just turn with the launcher: measured on profile B, 5 deg less azimuth
    moved the motor 1.7 km east where a rotation says 2.9 km west), reused and updated
    by every step. The steps are taken in the launcher's tilt vector
    (tilt_from_setting), in which the landing point is close to linear even near the
    vertical."""
    s, az_v = p.settings, error.azimuth_if_vertical_deg

    def report(i: int, tilt: np.ndarray, miss: float) -> None:
        p.report("newton", i, *setting_from_tilt(tilt, az_v), miss)
    tilt0 = tilt_from_setting(*p.preliminary)
    at_tilt0 = error.at_tilt(tilt0)
    tt, fx, it, ended, ttrace = _broyden(
        error.at_tilt, tilt0, _tilt_jacobian(error, tilt0, at_tilt0), s, f0=at_tilt0,
        clamp=partial(_clamp_tilt, max_tilt_deg=s.max_tilt_deg), progress=report)
    elev, az = setting_from_tilt(tt, az_v)
    trace = [(*setting_from_tilt(np.array(t[:2]), az_v), t[2]) for t in ttrace]
    return SearchOutcome(elev, az, fx, it, ended, trace,
                         "newton-broyden" if ended else "newton-broyden, then pattern search")


def _search_impact(p: SearchProblem) -> SearchOutcome:
    """The landing point brought to its no-wind position: Newton-Broyden in the tilt
    vector from the wind-weighting preliminary; where it finds no root (or there is no
    weighting curve), the pattern search in (elevation, azimuth) from where it ended."""
    e0, a0 = p.nominal
    target = (_en(p.curve.coefficients.impact_nominal_en_m) if p.curve is not None
              else p.evaluator.impact(e0, a0, curve_environment(p.env)))
    error = LandingError(p.evaluator, p.env, target, float(p.preliminary[1]))
    newton = None if p.curve is None else _newton_in_tilt(error, p)
    if newton is not None and newton.ended:
        return newton

    def report(i: int, x: np.ndarray, miss: float) -> None:
        p.report("pattern search", i, x[0], x[1], miss)
    start = (np.array(p.preliminary) if newton is None
             else np.array([newton.elevation_deg, newton.azimuth_deg]))
    x, fx, it, ended, trace = _pattern_search(error.distance, start, p.settings,
                                              p.settings.threads, None, report)
    if newton is None:
        return SearchOutcome(float(x[0]), float(x[1]), fx, it, ended, trace,
                             "pattern search")
    return SearchOutcome(float(x[0]), float(x[1]), fx, it + newton.iterations, ended,
                         newton.trace + trace, newton.method)


def _altitude_residual(found: SearchOutcome, after: dict, s: CompensationSettings
                       ) -> float:
    return abs(after["altitude_m"] - s.target_altitude_m)


def _landing_residual(found: SearchOutcome, after: dict, s: CompensationSettings
                      ) -> float:
    return found.miss


def _target_q_unmet(s: CompensationSettings) -> str:
    return f"q = {s.target_q_pa:g} Pa is never reached on the way up"


#: the objectives, by name (CompensationSettings.objective)
OBJECTIVE_METHODS: dict[str, Objective] = {
    "separation_altitude": Objective(
        correction=_separation_altitude_correction, search=_search_separation_altitude,
        residual=_altitude_residual, needs_preliminary=True, unmet=_target_q_unmet),
    "impact": Objective(
        correction=_impact_correction, search=_search_impact, residual=_landing_residual,
        needs_preliminary=False, unmet=lambda s: "the body does not land"),
}
OBJECTIVES = tuple(OBJECTIVE_METHODS)


# -- the steps of compensate -------------------------------------------------------------

def _nominal_start(rocket: Rocket | None, env: Environment, s: CompensationSettings,
                   ev: Evaluator, *, use_cache: bool, pattern_search_only: bool
                   ) -> tuple[WeightingCurve | None, float]:
    """The weighting curve (None: pattern search only) and the nominal elevation."""
    if pattern_search_only:
        return None, (s.nominal_elevation_deg if s.nominal_elevation_deg is not None
                      else 85.0)
    curve = weighting_curve(rocket, env, s, use_cache=use_cache, evaluator=ev)
    return curve, curve.coefficients.nominal_elevation_deg


def _no_ballistic_wind() -> dict[str, float]:
    return {"east_mps": math.nan, "north_mps": math.nan, "range_mps": math.nan,
            "cross_mps": math.nan}


def _preliminary_setting(objective: Objective, curve: WeightingCurve | None,
                         bw: dict[str, float], nominal: tuple[float, float],
                         s: CompensationSettings
                         ) -> tuple[tuple[float, float], tuple[str, ...]]:
    """The preliminary setting (the nominal one without a weighting curve) and a note
    when the weighting gives none (the search then starts from the nominal setting)."""
    e0, a0 = nominal
    if curve is None:           # pattern_search_only
        return (e0, a0), ()
    de, da = objective.correction(curve.coefficients, bw, a0, s)
    prelim = (min(90.0, max(s.min_elevation_deg, e0 + de)), a0 + da)
    if all(map(math.isfinite, prelim)):
        return prelim, ()
    if objective.needs_preliminary:
        raise OutOfReachError(f"the wind weighting gives no preliminary setting: "
                              f"{_target_q_unmet(s)}")
    # the weighting factors are flight-path angles at the target q: undefined for a
    # rocket that never falls to it on the way up (Calisto at 10 Pa); the impact search
    # needs them only for its start
    return (e0, a0), (f"no wind-weighting preliminary (q = {s.target_q_pa:g} Pa is "
                      "never reached on the way up): the search starts from the "
                      f"nominal setting {e0:g} deg, azimuth {a0:g} deg",)


def _notes(env: Environment, curve: WeightingCurve | None) -> tuple[str, ...]:
    if curve is not None and math.isfinite(env.atmosphere.top_m):
        return ("the weighting factors (the preliminary setting) are the rocket's in US "
                "1976 calm air; the pattern search flies the measured atmosphere",)
    return ()


def _verdict(objective: Objective, search_ended: bool, iterations: int, residual: float,
             s: CompensationSettings) -> tuple[bool, str]:
    """Converged only when the search ended and the residual is acceptable; else why."""
    if not math.isfinite(residual):
        return False, (f"no solution: at the best setting found {objective.unmet(s)} "
                       f"(residual {residual}); the search polled {iterations} iterations")
    if residual > s.acceptable_m:
        return False, (f"no solution: the best setting misses the target by "
                       f"{residual:,.1f} m (acceptable: {s.acceptable_m:g} m)"
                       + ("" if search_ended else
                          f"; the search stopped after {iterations} iterations"))
    if not search_ended:
        return False, (f"pattern search stopped after {iterations} iterations (residual "
                       f"{residual:.2f} m)")
    return True, ""


def _tilt_limit_note(elevation_deg: float, s: CompensationSettings) -> str:
    """What a failed solution at the launcher's tilt limit adds to its message."""
    if 90.0 - elevation_deg < s.max_tilt_deg - 1e-6:
        return ""
    return (f"; the launcher's tilt limit stops it: {s.max_tilt_deg:g} deg from the "
            f"vertical (elevation {s.min_elevation_deg:g} deg), where the best setting "
            "lies")


def compensate(rocket: Rocket | None, env: Environment,
               settings: CompensationSettings | None = None, *, use_cache: bool = True,
               pattern_search_only: bool = False, evaluator: Evaluator | None = None,
               progress: Callable[[str, int, float, float, float], None] | None = None
               ) -> CompensationResult:
    """Find the launcher setting that compensates the wind (the combined method).

    The wind weighting (the ballistic wind, eqs 26-28) gives a preliminary setting; a
    pattern search (and, near the solution, Newton steps) then flies the full phase
    model until the objective is met: the separation altitude at the target dynamic
    pressure, or the impact of a body at its no-wind point (docs/compensation.md).

    Parameters
    ----------
    rocket : Rocket or None
        The vehicle; None only with an ``evaluator`` that knows it.
    env : Environment
        Site, Earth, atmosphere and the wind to compensate.
    settings : CompensationSettings, optional
        Objective, target q and altitude, tilt limit, tolerances (default:
        ``CompensationSettings()``).
    use_cache : bool, default True
        Keep and reuse the weighting factors of the rocket (SOUNDING_CACHE_DIR).
    pattern_search_only : bool, default False
        Skip the wind weighting and start the pattern search from the uncompensated
        nominal setting (the comparison of the paper's method).
    evaluator : Evaluator, optional
        Runs the simulations elsewhere (the graph's simulator service); default: in this
        process.
    progress : callable, optional
        ``progress(phase, iteration, elevation_deg, azimuth_deg, residual_m)`` after
        each step (phases: weighting, preliminary, pattern search, newton); an exception
        it or the evaluator raises ends the compensation (a cancelled goal).

    Returns
    -------
    CompensationResult
        The setting, the preliminary and nominal ones, the residual measured by flying
        it, ``converged`` and the message of a search that did not reach the objective
        (a tilt limit, a target never reached), the trace and the simulation count.

    Raises
    ------
    OutOfReachError
        The target cannot be reached at any setting (the target altitude is never
        crossed at the target q, or the wind weighting gives no preliminary setting).
    ValueError
        The settings are not valid.
    TypeError
        Neither a rocket nor an evaluator is given.
    """
    t0 = time.perf_counter()
    s = settings or CompensationSettings()
    objective = OBJECTIVE_METHODS[s.objective]
    a0 = s.nominal_azimuth_deg
    ev = _evaluator(evaluator, rocket, s)
    count0 = ev.count
    report = ProgressReport(progress)
    curve, e0 = _nominal_start(rocket, env, s, ev, use_cache=use_cache,
                               pattern_search_only=pattern_search_only)
    if curve is not None:
        report("weighting", 0, e0, a0, math.nan)
    before = ev.at_target_q(e0, a0, env)
    bw = _no_ballistic_wind() if curve is None else ballistic_wind(curve, env, a0)
    prelim, prelim_notes = _preliminary_setting(objective, curve, bw, (e0, a0), s)
    report("preliminary", 0, prelim[0], prelim[1], math.nan)
    found = objective.search(SearchProblem(ev, env, s, curve, (e0, a0), prelim, report))
    after = ev.at_target_q(found.elevation_deg, found.azimuth_deg, env)
    residual = objective.residual(found, after, s)
    conv, msg = _verdict(objective, found.ended, found.iterations, residual, s)
    if not conv:
        msg += _tilt_limit_note(found.elevation_deg, s)
    return CompensationResult(
        elevation_deg=found.elevation_deg, azimuth_deg=_azimuth(found.azimuth_deg),
        preliminary_elevation_deg=prelim[0], preliminary_azimuth_deg=_azimuth(prelim[1]),
        nominal_elevation_deg=e0, nominal_azimuth_deg=a0, objective=s.objective,
        target_q_pa=s.target_q_pa, target_altitude_m=s.target_altitude_m,
        altitude_at_target_q_before_m=before["altitude_m"],
        altitude_at_target_q_after_m=after["altitude_m"], residual_m=float(residual),
        ballistic_wind_east_mps=bw["east_mps"], ballistic_wind_north_mps=bw["north_mps"],
        ballistic_wind_range_mps=bw["range_mps"], ballistic_wind_cross_mps=bw["cross_mps"],
        iterations=found.iterations, simulations=ev.count - count0,
        wall_time_s=time.perf_counter() - t0,
        weighting_simulations=0 if curve is None else curve.simulations,
        weighting_from_cache=bool(curve is not None and curve.from_cache), converged=conv,
        message=msg, trace=found.trace, notes=_notes(env, curve) + prelim_notes,
        method=found.method, weighting=curve)
