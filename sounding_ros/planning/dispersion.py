"""Monte Carlo landing dispersion of the full phase model (ascent and recovery).

An :class:`UncertaintyModel` (``config/uncertainty.yaml``, :meth:`UncertaintyModel.default`)
gives a distribution (normal, uniform, truncated normal, or a fixed value) for each
uncertain input; :func:`run_dispersion` flies N samples of
:func:`sounding_ros.sim.mission.simulate_mission` (rail, 6-DoF ascent, separation, the sonde's
deployment, inflation and descent, the spent motor's fall) with perturbed inputs and
returns a :class:`DispersionResult`: every sample's inputs and outputs (landing points of
both bodies in ENU and lat/lon, apogee, separation), its failure if any, and the landing
statistics (:func:`landing_statistics`: mean, covariance, 1/2/3-sigma ellipses, CEP50/90,
probability of landing outside a range-safety polygon).

Reproducibility
---------------
Sample ``i`` draws its inputs from ``numpy.random.SeedSequence(seed).spawn(N)[i]``: one
uniform variate per scalar input, always in the order of :data:`PARAMETERS`, transformed
by that input's inverse CDF, then ``2 G`` standard normals for the wind layers (east, then
north, on the model's altitude grid of G levels). The draws of a sample depend only on
(seed, i): not on N, on the number of workers, on the order in which chunks complete, or
on where they run (local processes or a Dask cluster); the first n samples of a run of N
are the run of n. Because every input consumes its own variate whatever its distribution,
changing one input's distribution leaves the draws of all others unchanged (common random
numbers). All draws are made in the calling process; workers receive the drawn values.

Uncertain inputs (see ``docs/dispersion.md`` for the defaults and their sources)
------------------------------------------------------------------------------
* ``motor.thrust_scale``: thrust level s_F (the thrust curve times s_F).
* ``motor.burn_time_scale``: s_t, the thrust curve's time axis times s_t. With
  ``motor.burn_time_keeps_impulse`` (default) the thrust is also divided by s_t, so the
  total impulse is s_F I (a grain-temperature effect: faster burn, same impulse);
  otherwise it is s_F s_t I.
* ``motor.misalignment_deg``: drawn twice, for the body-y and body-z components of the
  thrust misalignment, added to the rocket's own misalignment vector.
* ``mass.liftoff_mass_scale``: s_m; an inert mass (s_m - 1) m0 is added at lift-off and
  burnout alike (the propellant and the inertia tensor are unchanged).
* ``aerodynamics.axial_force_scale``, ``aerodynamics.normal_force_scale``: factors on the
  axial-force coefficient (on top of the rocket's own ``axial_force_scale``) and on the
  normal-force slope; ``aerodynamics.cp_shift_calibers``: the centre of pressure moved aft
  by this many diameters (all Mach numbers alike).
* ``launcher.elevation_error_deg``, ``launcher.azimuth_error_deg``: added to the setting;
  an elevation beyond 90 degrees is folded back over the vertical (azimuth + 180).
* ``wind.forecast_error_scale``: the whole profile's horizontal wind times this factor;
  then per-layer perturbations: a Gaussian process in altitude per component with
  standard deviation ``wind.layer_sigma_mps`` (constant, or a table against altitude)
  and exponential correlation exp(-|dh|/L), L = ``wind.correlation_length_m``, sampled
  exactly (a first-order Markov chain) on a grid of the profile's own levels plus a
  regular grid of step ``wind.grid_step_m`` (default min(L/4, 500 m)) up to
  ``wind.top_m`` (or the profile's top if higher); linear in between, as the profile.
* ``separation.delay_s``: the separation happens this long after its trigger (the
  sample's own trigger, or with ``separation.timing: timer`` the nominal flight's trigger
  time, as a sequencer timer set before launch would). With a q or altitude trigger the
  default ``separation.delay_method: linear`` moves the trigger value on at the nominal
  flight's rate for the delay (first order in the delay, no extra flight);
  ``exact`` flies the sample's ascent to its trigger first (a second ascent);
  ``separation.velocity_scale``: factor on the ejection velocity.
* ``parachute.drag_scale``: factor on the canopy's drag coefficient (so on q_min, eq 25);
  ``parachute.inflation_scale``: factor on the fill constant (the filling time, eq 14).

Failures
--------
A sample fails when the simulation raises (its exception is kept), when
``simulate_mission`` reports a failure reason (e.g. the separation point misses the
inflation condition of eq 25 because the drawn canopy drag is too low), or when a body
never lands. Failed samples are counted, keep their inputs, their kind (``error``,
``condition``, ``not_landed``) and reason, and are excluded from all statistics.

Speed and cancellation
----------------------
Samples run in chunks on a ``concurrent.futures.ProcessPoolExecutor`` (``spawn``: safe
beside the threads of a ROS node; the numba core loads from its cache, so a worker is
ready in about a second) with all cores by default, in this process when ``workers=1``,
or on a Dask distributed cluster when ``scheduler`` is given (an address or a
``distributed.Client``): the same chunks, the same per-sample function. ``progress(done,
total)`` is called in the calling thread as chunks complete; ``cancel`` (a
``threading.Event``) is checked between chunks: a cancelled run stops submitting, waits
for the chunks already running, and **returns the partial result** with ``cancelled``
true (samples never run have status ``not_run``); it does not raise.
"""

from __future__ import annotations

import math
import multiprocessing
import os
import signal
import threading
import time
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any, Callable

import numpy as np
from scipy.special import ndtr, ndtri

from sounding_ros.config import ConfigError, Section, load_yaml
from sounding_ros.env.earth import SITE_H_M, enu_to_geodetic, site_frame
from sounding_ros.sim.ascent import FlightOptions, simulate
from sounding_ros.paths import config_dir
from sounding_ros.sim.mission import MissionOptions, simulate_mission
from sounding_ros.vehicle.rocket import Rocket
from sounding_ros.env.environment import Environment
from sounding_ros.env.site import LaunchSite
from sounding_ros.env.wind import WindProfile

__all__ = ["Distribution", "WindUncertainty", "SafetyArea", "UncertaintyModel",
           "DispersionResult", "run_dispersion", "ellipse_from_covariance",
           "ellipse_points", "landing_statistics", "points_in_polygon", "perturb_rocket",
           "sample_inputs", "default_options", "add_dispersion_parser", "cmd_dispersion",
           "PARAMETERS", "DISTRIBUTIONS", "SIGMAS", "UNCERTAINTY_YAML"]

#: The shipped model; ``UncertaintyModel.default()`` equals ``from_yaml`` of this file.
UNCERTAINTY_YAML = config_dir() / "uncertainty.yaml"

DISTRIBUTIONS = ("normal", "uniform", "truncated_normal", "fixed")
#: The ellipses reported: k = 1, 2, 3 (Mahalanobis radius; P = 1 - exp(-k^2/2)).
SIGMAS = (1.0, 2.0, 3.0)
BODIES = ("sonde", "motor")
_TINY = 2.0 ** -54          # keeps the uniform variates strictly inside (0, 1)


# -- distributions -------------------------------------------------------------------

@dataclass(frozen=True)
class Distribution:
    """One uncertain input.

    ``normal``: mean, sigma. ``uniform``: low, high. ``truncated_normal``: the normal
    (mean, sigma) restricted to [low, high]. ``fixed``: always ``mean``. A draw is the
    inverse CDF of one uniform variate u in (0, 1), so every input consumes exactly one.
    """

    kind: str = "normal"
    mean: float = 0.0
    sigma: float = 0.0
    low: float = -math.inf
    high: float = math.inf

    def __post_init__(self) -> None:
        if self.kind not in DISTRIBUTIONS:
            raise ValueError(f"distribution {self.kind!r}: must be one of {DISTRIBUTIONS}")
        for name in ("mean", "sigma"):
            if not math.isfinite(getattr(self, name)):
                raise ValueError(f"{name} = {getattr(self, name)!r}: must be finite")
        if self.sigma < 0.0:
            raise ValueError(f"sigma = {self.sigma!r}: must be >= 0")
        if self.kind == "uniform" and not (math.isfinite(self.low) and math.isfinite(self.high)
                                           and self.low <= self.high):
            raise ValueError(f"uniform [{self.low!r}, {self.high!r}]: needs finite low <= "
                             "high")
        if self.kind == "truncated_normal":
            if not self.low < self.high:
                raise ValueError(f"truncated_normal [{self.low!r}, {self.high!r}]: needs "
                                 "low < high")
            if self.sigma > 0.0 and self._mass() < 1e-12:
                raise ValueError(f"truncated_normal [{self.low!r}, {self.high!r}] holds no "
                                 f"probability of normal({self.mean!r}, {self.sigma!r})")
            if self.sigma == 0.0 and not self.low <= self.mean <= self.high:
                raise ValueError(f"truncated_normal with sigma 0: mean {self.mean!r} must "
                                 f"lie within [{self.low!r}, {self.high!r}]")

    @classmethod
    def normal(cls, mean: float, sigma: float) -> Distribution:
        return cls("normal", float(mean), float(sigma))

    @classmethod
    def uniform(cls, low: float, high: float) -> Distribution:
        return cls("uniform", 0.5 * (low + high), 0.0, float(low), float(high))

    @classmethod
    def truncated_normal(cls, mean: float, sigma: float, low: float,
                         high: float) -> Distribution:
        return cls("truncated_normal", float(mean), float(sigma), float(low), float(high))

    @classmethod
    def fixed(cls, value: float) -> Distribution:
        return cls("fixed", float(value), 0.0)

    def _mass(self) -> float:
        a = (self.low - self.mean) / self.sigma
        b = (self.high - self.mean) / self.sigma
        return float(ndtr(b) - ndtr(a)) if a <= 0 else float(ndtr(-a) - ndtr(-b))

    @property
    def is_constant(self) -> bool:
        """True when every draw gives the same value."""
        if self.kind == "uniform":
            return self.low == self.high
        return self.kind == "fixed" or self.sigma == 0.0

    @property
    def nominal(self) -> float:
        """The value of a constant distribution, else the centre (mean; uniform: mid)."""
        return self.mean

    def ppf(self, u) -> np.ndarray:
        """The value at cumulative probability u (array-like, in (0, 1))."""
        u = np.asarray(u, dtype=float)
        if self.kind == "fixed" or (self.kind != "uniform" and self.sigma == 0.0):
            return np.full(u.shape, self.mean)
        if self.kind == "normal":
            return self.mean + self.sigma * ndtri(u)
        if self.kind == "uniform":
            return self.low + u * (self.high - self.low)
        a = (self.low - self.mean) / self.sigma
        b = (self.high - self.mean) / self.sigma
        if a <= 0.0:            # the lower side: precise where the mass is
            pa, pb = ndtr(a), ndtr(b)
            x = self.mean + self.sigma * ndtri(pa + u * (pb - pa))
        else:                   # both bounds above the mean: mirror for the tail's sake
            qa, qb = ndtr(-a), ndtr(-b)
            x = self.mean - self.sigma * ndtri(qa - u * (qa - qb))
        return np.clip(x, self.low, self.high)

    def to_json(self) -> dict:
        d: dict[str, Any] = {"distribution": self.kind}
        if self.kind in ("normal", "truncated_normal"):
            d.update(mean=self.mean, sigma=self.sigma)
        if self.kind in ("uniform", "truncated_normal"):
            d.update(low=self.low, high=self.high)
        if self.kind == "fixed":
            d["value"] = self.mean
        return d

    def describe(self) -> str:
        if self.kind == "normal":
            return f"normal({self.mean:g}, {self.sigma:g})"
        if self.kind == "uniform":
            return f"uniform[{self.low:g}, {self.high:g}]"
        if self.kind == "truncated_normal":
            return f"truncated normal({self.mean:g}, {self.sigma:g}) in [{self.low:g}, " \
                   f"{self.high:g}]"
        return f"fixed {self.mean:g}"

    @classmethod
    def from_config(cls, sec: Section, key: str, default: Distribution,
                    positive: bool = False) -> Distribution:
        """Read ``key`` of ``sec``: a number (fixed value) or a mapping with
        ``distribution`` and its parameters; absent: ``default``."""
        if key not in sec:
            sec.raw(key, None)
            return default
        raw = sec.raw(key)
        if isinstance(raw, (int, float)) and not isinstance(raw, bool):
            d = cls.fixed(sec.float(key))
            if positive and not d.mean > 0.0:
                raise sec.error(key, "a scale factor must be > 0", raw)
            return d
        s = sec.section(key)
        kind = s.str("distribution", "normal", choices=DISTRIBUTIONS)
        allowed = {"normal": ("mean", "sigma"), "uniform": ("low", "high"),
                   "truncated_normal": ("mean", "sigma", "low", "high"),
                   "fixed": ("value",)}[kind]
        for k in ("mean", "sigma", "low", "high", "value"):
            if k in s and k not in allowed:
                raise s.error(k, f"is not a parameter of a {kind} distribution (its "
                              f"parameters: {', '.join(allowed)})", s.raw(k))
        try:
            if kind == "normal":
                d = cls.normal(s.float("mean", default.mean), s.float("sigma", min=0.0))
            elif kind == "uniform":
                low = s.float("low")
                d = cls.uniform(low, s.float("high", min=low))
            elif kind == "truncated_normal":
                mean = s.float("mean", default.mean)
                sigma = s.float("sigma", min=0.0)
                low = s.float("low")
                high = s.float("high", gt=low)
                d = cls.truncated_normal(mean, sigma, low, high)
            else:
                d = cls.fixed(s.float("value"))
        except ValueError as exc:
            if isinstance(exc, ConfigError):
                raise
            raise s.error("distribution", str(exc), kind) from None
        s.finish()
        if positive:
            top = d.high if d.kind in ("uniform", "truncated_normal") else d.mean
            if not top > 0.0:
                raise sec.error(key, "a scale factor must be able to be > 0 (draws <= 0 "
                                "fail their sample)", d.to_json())
        return d


N_ = Distribution.normal
TN_ = Distribution.truncated_normal


# -- the model ------------------------------------------------------------------------

#: The scalar inputs in draw order (name, default, is a scale factor, unit, meaning).
#: Never reorder: the order fixes which variate each input gets. Append new ones.
PARAMETERS: tuple[tuple[str, Distribution, bool, str, str], ...] = (
    ("motor.thrust_scale", N_(1.0, 0.01), True, "-", "thrust level factor"),
    ("motor.burn_time_scale", N_(1.0, 0.02), True, "-", "burn time factor"),
    ("motor.misalignment_y_deg", N_(0.0, 0.05), False, "deg",
     "thrust misalignment, body-y component"),
    ("motor.misalignment_z_deg", N_(0.0, 0.05), False, "deg",
     "thrust misalignment, body-z component"),
    ("mass.liftoff_mass_scale", N_(1.0, 0.005), True, "-",
     "lift-off mass factor (inert mass)"),
    ("aerodynamics.axial_force_scale", N_(1.0, 0.05), True, "-", "axial-force factor"),
    ("aerodynamics.normal_force_scale", N_(1.0, 0.05), True, "-",
     "normal-force slope factor"),
    ("aerodynamics.cp_shift_calibers", N_(0.0, 0.1), False, "cal",
     "centre of pressure shift aft"),
    ("launcher.elevation_error_deg", N_(0.0, 0.1), False, "deg", "elevation error"),
    ("launcher.azimuth_error_deg", N_(0.0, 0.1), False, "deg", "azimuth error"),
    ("wind.forecast_error_scale", N_(1.0, 0.1), False, "-", "whole-profile wind factor"),
    ("separation.delay_s", N_(0.0, 0.1), False, "s", "separation delay after trigger"),
    ("separation.velocity_scale", TN_(1.0, 0.1, 0.5, 1.5), True, "-",
     "ejection velocity factor"),
    ("parachute.drag_scale", TN_(1.0, 0.05, 0.7, 1.3), True, "-",
     "canopy drag coefficient factor"),
    ("parachute.inflation_scale", TN_(1.0, 0.15, 0.5, 2.0), True, "-",
     "fill constant (filling time) factor"),
)
_PARAM_NAMES = tuple(p[0] for p in PARAMETERS)
_PARAM_DEFAULTS = {p[0]: p[1] for p in PARAMETERS}
_PARAM_SCALE = {p[0]: p[2] for p in PARAMETERS}
# the YAML key of each parameter: the misalignment's two components share one
_YAML_KEY = {n: n for n in _PARAM_NAMES}
_YAML_KEY["motor.misalignment_y_deg"] = "motor.misalignment_deg"
_YAML_KEY["motor.misalignment_z_deg"] = "motor.misalignment_deg"
_IDENTITY = {n: (1.0 if _PARAM_SCALE[n] or n == "wind.forecast_error_scale" else 0.0)
             for n in _PARAM_NAMES}
_SECTIONS = {"motor": ("thrust_scale", "burn_time_scale", "misalignment_deg",
                       "burn_time_keeps_impulse"),
             "mass": ("liftoff_mass_scale",),
             "aerodynamics": ("axial_force_scale", "normal_force_scale", "cp_shift_calibers"),
             "launcher": ("elevation_error_deg", "azimuth_error_deg"),
             "wind": ("forecast_error_scale", "layer_sigma_mps", "correlation_length_m",
                      "grid_step_m", "top_m"),
             "separation": ("delay_s", "velocity_scale", "timing", "delay_method"),
             "parachute": ("drag_scale", "inflation_scale")}

#: Default 1-sigma per-component wind perturbation against altitude (m MSL, m/s).
DEFAULT_WIND_SIGMA = ((0.0, 2.0), (5000.0, 3.0), (12000.0, 4.0), (30000.0, 4.0),
                      (50000.0, 8.0), (80000.0, 10.0))


@dataclass(frozen=True)
class WindUncertainty:
    """Per-layer wind perturbations: sigma against altitude and the correlation length
    (the whole-profile factor is the scalar input ``wind.forecast_error_scale``)."""

    sigma_table: tuple[tuple[float, float], ...] = DEFAULT_WIND_SIGMA
    correlation_length_m: float = 2000.0
    grid_step_m: float | None = None
    top_m: float = 100_000.0

    def __post_init__(self) -> None:
        if not self.sigma_table:
            raise ValueError("sigma_table needs at least one (altitude, sigma) pair")
        alts = [a for a, _ in self.sigma_table]
        if any(b <= a for a, b in zip(alts, alts[1:])):
            raise ValueError("sigma_table altitudes must increase strictly")
        if any(not (math.isfinite(s) and s >= 0.0) for _, s in self.sigma_table):
            raise ValueError("sigma_table sigmas must be finite and >= 0")
        if not (self.correlation_length_m > 0.0 and math.isfinite(self.correlation_length_m)):
            raise ValueError(f"correlation_length_m = {self.correlation_length_m!r}: must "
                             "be > 0")
        if self.grid_step_m is not None and not self.grid_step_m >= 10.0:
            raise ValueError(f"grid_step_m = {self.grid_step_m!r}: must be >= 10 m")

    @property
    def is_zero(self) -> bool:
        return all(s == 0.0 for _, s in self.sigma_table)

    @property
    def step_m(self) -> float:
        if self.grid_step_m is not None:
            return float(self.grid_step_m)
        return float(max(50.0, min(500.0, self.correlation_length_m / 4.0)))

    def sigma_at(self, h_m) -> np.ndarray:
        a = np.array([p[0] for p in self.sigma_table])
        s = np.array([p[1] for p in self.sigma_table])
        return np.interp(np.asarray(h_m, float), a, s)

    def grid(self, env: Environment) -> np.ndarray:
        """The perturbation levels: the profile's own and a regular grid to the top (the
        draws depend on these levels, not on the environment's policies)."""
        wind = env.wind
        layers = np.zeros(0) if wind is None else wind.altitude_m
        lo = min(float(layers[0]) if layers.size else env.site.altitude_m,
                 env.site.altitude_m)
        hi = max(float(layers[-1]) if layers.size else lo, self.top_m, lo + self.step_m)
        n = int(math.ceil((hi - lo) / self.step_m))
        reg = lo + self.step_m * np.arange(n + 1)
        g = np.unique(np.concatenate([layers, reg[reg <= hi], [hi]]))
        # merge levels closer than a metre (the profile's and the grid's)
        keep = np.concatenate([[True], np.diff(g) > 1.0])
        return g[keep]

    def to_json(self) -> dict:
        return {"layer_sigma_mps": {"altitude_m": [a for a, _ in self.sigma_table],
                                    "sigma_mps": [s for _, s in self.sigma_table]},
                "correlation_length_m": self.correlation_length_m,
                "grid_step_m": self.step_m, "top_m": self.top_m}


@dataclass(frozen=True)
class SafetyArea:
    """A range-safety polygon: vertices (lat_deg, lon_deg) or (east_m, north_m).

    A geodetic polygon is tested in (lon, lat) with straight edges in those coordinates
    (as GeoJSON draws them); an ENU polygon in the launcher's ENU plane. Points exactly on
    an edge count as either. No antimeridian or pole crossing.
    """

    vertices: tuple[tuple[float, float], ...]
    frame: str = "geodetic"       # geodetic | enu
    name: str = "safety area"

    def __post_init__(self) -> None:
        if self.frame not in ("geodetic", "enu"):
            raise ValueError(f"frame = {self.frame!r}: must be geodetic or enu")
        v = [tuple(map(float, p)) for p in self.vertices]
        if len(v) > 3 and v[0] == v[-1]:
            v = v[:-1]
        if len(v) < 3:
            raise ValueError("a safety polygon needs at least 3 vertices")
        object.__setattr__(self, "vertices", tuple(v))

    def contains(self, *, east=None, north=None, lat_deg=None, lon_deg=None) -> np.ndarray:
        if self.frame == "enu":
            if east is None or north is None:
                raise ValueError("an ENU safety area needs east/north points")
            return points_in_polygon(east, north, self.vertices)
        if lat_deg is None or lon_deg is None:
            raise ValueError("a geodetic safety area needs lat/lon points")
        lonlat = [(lon, lat) for lat, lon in self.vertices]
        return points_in_polygon(lon_deg, lat_deg, lonlat)

    def lonlat(self, site: LaunchSite) -> list[tuple[float, float]]:
        """The vertices as (lon, lat) degrees."""
        if self.frame == "geodetic":
            return [(lon, lat) for lat, lon in self.vertices]
        sf = site_frame(site.latitude_deg, site.longitude_deg, site.altitude_m)
        e = np.array([p[0] for p in self.vertices])
        n = np.array([p[1] for p in self.vertices])
        lat, lon = _ground_geodetic(sf, e, n, site.altitude_m)
        return list(zip(lon.tolist(), lat.tolist()))

    def to_json(self) -> dict:
        return {"name": self.name, "frame": self.frame,
                "vertices": [list(p) for p in self.vertices]}

    @classmethod
    def from_section(cls, sec: Section) -> SafetyArea:
        frame = sec.str("frame", "geodetic", choices=("geodetic", "enu"))
        name = sec.str("name", "safety area")
        raw = sec.raw("vertices")
        if not isinstance(raw, (list, tuple)) or len(raw) < 3:
            raise sec.error("vertices", "must be a list of at least 3 [a, b] pairs "
                            "([lat_deg, lon_deg] or [east_m, north_m])", raw)
        verts = []
        for i, p in enumerate(raw):
            key = f"vertices[{i}]"
            if (not isinstance(p, (list, tuple)) or len(p) != 2 or any(
                    isinstance(x, bool) or not isinstance(x, (int, float))
                    or not math.isfinite(x) for x in p)):
                raise sec.error(key, "must be a pair of finite numbers", p)
            a, b = float(p[0]), float(p[1])
            if frame == "geodetic" and not (-90.0 <= a <= 90.0 and -180.0 <= b <= 180.0):
                raise sec.error(key, "must be [lat_deg in [-90, 90], lon_deg in "
                                "[-180, 180]]", p)
            verts.append((a, b))
        sec.finish()
        try:
            return cls(tuple(verts), frame, name)
        except ValueError as exc:
            raise sec.error("vertices", str(exc), raw) from None


#: The notional impact range of ``config/uncertainty.yaml`` around the default site.
DEFAULT_SAFETY_AREA = SafetyArea(vertices=((39.70, 99.50), (39.70, 101.50), (42.50, 101.50),
                                           (42.50, 99.50)),
                                 frame="geodetic", name="notional impact range")


@dataclass(frozen=True)
class UncertaintyModel:
    """Distributions of the uncertain inputs, the wind perturbation model, options."""

    distributions: tuple[tuple[str, Distribution], ...] = tuple(
        (p[0], p[1]) for p in PARAMETERS)
    wind: WindUncertainty = field(default_factory=WindUncertainty)
    burn_time_keeps_impulse: bool = True
    separation_timing: str = "trigger"          # trigger | timer
    separation_delay_method: str = "linear"     # linear | exact
    safety_area: SafetyArea | None = None
    source: str = ""

    def __post_init__(self) -> None:
        names = [n for n, _ in self.distributions]
        if sorted(names) != sorted(_PARAM_NAMES):
            missing = set(_PARAM_NAMES) - set(names)
            extra = set(names) - set(_PARAM_NAMES)
            raise ValueError(f"distributions: missing {sorted(missing)}, unknown "
                             f"{sorted(extra)}")
        if self.separation_timing not in ("trigger", "timer"):
            raise ValueError(f"separation_timing = {self.separation_timing!r}: must be "
                             "trigger or timer")
        if self.separation_delay_method not in ("linear", "exact"):
            raise ValueError(f"separation_delay_method = {self.separation_delay_method!r}:"
                             " must be linear or exact")
        order = {n: i for i, n in enumerate(_PARAM_NAMES)}
        object.__setattr__(self, "distributions",
                           tuple(sorted(self.distributions, key=lambda x: order[x[0]])))

    # -- construction -----------------------------------------------------------------
    @classmethod
    def default(cls) -> UncertaintyModel:
        """The documented defaults (``docs/dispersion.md``, ``config/uncertainty.yaml``)."""
        return cls(source="defaults", safety_area=DEFAULT_SAFETY_AREA)

    @classmethod
    def none(cls) -> UncertaintyModel:
        """Every uncertainty off: every sample flies the nominal mission."""
        return cls(distributions=tuple((n, Distribution.fixed(_IDENTITY[n]))
                                       for n in _PARAM_NAMES),
                   wind=WindUncertainty(sigma_table=((0.0, 0.0),)), source="none")

    def with_distributions(self, **changes: Distribution) -> UncertaintyModel:
        """A copy with some inputs' distributions replaced; names with ``__`` for ``.``
        (``motor__thrust_scale=Distribution.normal(1, 0.02)``)."""
        d = dict(self.distributions)
        for k, v in changes.items():
            name = k.replace("__", ".")
            if name not in d:
                raise KeyError(f"no uncertain input {name!r} (known: {', '.join(d)})")
            d[name] = v
        return replace(self, distributions=tuple(d.items()))

    @classmethod
    def from_yaml(cls, path: str | Path) -> UncertaintyModel:
        return cls.from_section(load_yaml(path))

    @classmethod
    def from_section(cls, sec: Section) -> UncertaintyModel:
        dists = dict(_PARAM_DEFAULTS)
        keeps = True
        timing = "trigger"
        delay_method = "linear"
        wind = WindUncertainty()
        sec.str("description", "")
        for group, keys in _SECTIONS.items():
            s = sec.section(group, {})
            for key in keys:
                full = f"{group}.{key}"
                if key == "burn_time_keeps_impulse":
                    keeps = s.bool(key, True)
                elif key == "timing":
                    timing = s.str(key, "trigger", choices=("trigger", "timer"))
                elif key == "delay_method":
                    delay_method = s.str(key, "linear", choices=("linear", "exact"))
                elif group == "wind" and key != "forecast_error_scale":
                    continue
                elif full == "motor.misalignment_deg":
                    d = Distribution.from_config(s, key, _PARAM_DEFAULTS[
                        "motor.misalignment_y_deg"])
                    dists["motor.misalignment_y_deg"] = dists["motor.misalignment_z_deg"] = d
                else:
                    dists[full] = Distribution.from_config(s, key, _PARAM_DEFAULTS[full],
                                                           positive=_PARAM_SCALE[full])
            if group == "wind":
                wind = _wind_from_section(s)
            s.finish()
        area = SafetyArea.from_section(sec.section("safety_area")) \
            if sec.raw("safety_area", None) is not None else None
        sec.finish()
        return cls(distributions=tuple(dists.items()), wind=wind,
                   burn_time_keeps_impulse=keeps, separation_timing=timing,
                   separation_delay_method=delay_method,
                   safety_area=area, source=sec.source or "")

    # -- queries ------------------------------------------------------------------------
    def distribution(self, name: str) -> Distribution:
        return dict(self.distributions)[name]

    def to_json(self) -> dict:
        d = {n: dist.to_json() for n, dist in self.distributions}
        return {"source": self.source, "inputs": d, "wind": self.wind.to_json(),
                "burn_time_keeps_impulse": self.burn_time_keeps_impulse,
                "separation_timing": self.separation_timing,
                "separation_delay_method": self.separation_delay_method,
                "safety_area": None if self.safety_area is None
                else self.safety_area.to_json()}

    def __eq__(self, other) -> bool:   # the source file is provenance, not content
        if not isinstance(other, UncertaintyModel):
            return NotImplemented
        return all(getattr(self, f.name) == getattr(other, f.name)
                   for f in fields(self) if f.name != "source")

    __hash__ = None  # type: ignore[assignment]


def _wind_from_section(s: Section) -> WindUncertainty:
    dflt = WindUncertainty()
    table = dflt.sigma_table
    if "layer_sigma_mps" in s:
        raw = s.raw("layer_sigma_mps")
        if isinstance(raw, (int, float)) and not isinstance(raw, bool):
            table = ((0.0, s.float("layer_sigma_mps", min=0.0)),)
        else:
            t = s.section("layer_sigma_mps")
            alts = t.floats("altitude_m", min_len=1)
            sig = t.floats("sigma_mps", min_len=1, min=0.0)
            if len(alts) != len(sig):
                raise t.error("sigma_mps", f"needs {len(alts)} values, one per altitude_m "
                              "entry", sig)
            if any(b <= a for a, b in zip(alts, alts[1:])):
                raise t.error("altitude_m", "must increase strictly", alts)
            t.finish()
            table = tuple(zip(alts, sig))
    else:
        s.raw("layer_sigma_mps", None)
    length = s.float("correlation_length_m", dflt.correlation_length_m, gt=0.0)
    step = s.float("grid_step_m", None, min=10.0) if s.raw("grid_step_m", None) is not None \
        else None
    top = s.float("top_m", dflt.top_m, gt=0.0)
    return WindUncertainty(sigma_table=table, correlation_length_m=length,
                           grid_step_m=step, top_m=top)


# -- sampling ------------------------------------------------------------------------

def _ar1(z: np.ndarray, h: np.ndarray, length: float) -> np.ndarray:
    """Unit-variance exponential-correlation process at levels h from normals z
    (..., G): x0 = z0, x_k = rho_k x_{k-1} + sqrt(1 - rho_k^2) z_k, rho = e^{-dh/L}."""
    out = np.empty_like(z)
    out[..., 0] = z[..., 0]
    rho = np.exp(-np.diff(h) / length)
    c = np.sqrt(1.0 - rho * rho)
    for k in range(1, h.size):
        out[..., k] = rho[k - 1] * out[..., k - 1] + c[k - 1] * z[..., k]
    return out


def sample_inputs(model: UncertaintyModel, seed: int, n: int, grid_m: np.ndarray,
                  start: int = 0) -> tuple[dict[str, np.ndarray], np.ndarray, np.ndarray]:
    """Draws of samples start .. start+n-1 of ``seed``: ({input: (n,)}, wind east (n, G),
    wind north (n, G) perturbations in m/s). Sample i uses only SeedSequence(seed)'s
    i-th child."""
    children = np.random.SeedSequence(seed).spawn(start + n)[start:]
    g = grid_m.size
    u = np.empty((n, len(_PARAM_NAMES)))
    z = np.empty((n, 2 * g))
    for k, child in enumerate(children):
        rng = np.random.Generator(np.random.PCG64(child))
        u[k] = rng.random(len(_PARAM_NAMES)) + _TINY
        z[k] = rng.standard_normal(2 * g)
    values = {name: model.distribution(name).ppf(u[:, j])
              for j, name in enumerate(_PARAM_NAMES)}
    sig = model.wind.sigma_at(grid_m)
    if model.wind.is_zero:
        de = np.zeros((n, g))
        dn = np.zeros((n, g))
    else:
        de = sig * _ar1(z[:, :g], grid_m, model.wind.correlation_length_m)
        dn = sig * _ar1(z[:, g:], grid_m, model.wind.correlation_length_m)
    return values, de, dn


# -- one sample ------------------------------------------------------------------------

def _ro(a) -> np.ndarray:
    arr = np.ascontiguousarray(np.asarray(a, dtype=float))
    arr.setflags(write=False)
    return arr


def perturb_rocket(rocket: Rocket, values: dict[str, float],
                   burn_time_keeps_impulse: bool = True) -> Rocket:
    """The rocket with one sample's motor, mass, aerodynamic and recovery inputs applied
    (identity values give an identical rocket); raises ValueError on impossible ones."""
    for name in _PARAM_NAMES:
        if _PARAM_SCALE[name] and not values.get(name, 1.0) > 0.0:
            raise ValueError(f"{name} = {values[name]!r}: a scale factor must be > 0")
    changes: dict[str, Any] = {}
    mt = rocket.motor
    if mt is not None:
        sf = values.get("motor.thrust_scale", 1.0)
        st = values.get("motor.burn_time_scale", 1.0)
        dy = values.get("motor.misalignment_y_deg", 0.0)
        dz = values.get("motor.misalignment_z_deg", 0.0)
        mkw: dict[str, Any] = {}
        if sf != 1.0 or st != 1.0:
            thrust = mt.thrust_n * sf
            if burn_time_keeps_impulse and st != 1.0:
                thrust = thrust / st
            mkw.update(time_s=_ro(mt.time_s * st), thrust_n=_ro(thrust))
        if dy != 0.0 or dz != 0.0:
            phi = math.radians(mt.misalignment_azimuth_deg)
            ay = mt.misalignment_deg * math.cos(phi) + dy
            az = mt.misalignment_deg * math.sin(phi) + dz
            mkw.update(misalignment_deg=math.hypot(ay, az),
                       misalignment_azimuth_deg=math.degrees(math.atan2(az, ay)))
        if mkw:
            changes["motor"] = replace(mt, **mkw)
    sm = values.get("mass.liftoff_mass_scale", 1.0)
    if sm != 1.0:
        dm = (sm - 1.0) * rocket.mass.mass_liftoff_kg
        mass = replace(rocket.mass, mass_liftoff_kg=rocket.mass.mass_liftoff_kg + dm,
                       mass_burnout_kg=rocket.mass.mass_burnout_kg + dm)
        floor = rocket.recovery.system_mass_kg if rocket.recovery is not None else 0.0
        if not mass.mass_burnout_kg > floor:
            raise ValueError(f"mass.liftoff_mass_scale = {sm!r} leaves a burnout mass of "
                             f"{mass.mass_burnout_kg:g} kg (must exceed {floor:g} kg)")
        changes["mass"] = mass
    sa = values.get("aerodynamics.axial_force_scale", 1.0)
    sn = values.get("aerodynamics.normal_force_scale", 1.0)
    dcp = values.get("aerodynamics.cp_shift_calibers", 0.0)
    akw: dict[str, Any] = {}
    if sa != 1.0:
        akw["axial_scale"] = rocket.aero.axial_scale * sa
    if sn != 1.0:
        akw["normal_slope_per_rad"] = _ro(rocket.aero.normal_slope_per_rad * sn)
    if dcp != 0.0:
        akw["cp_from_nose_m"] = _ro(rocket.aero.cp_from_nose_m + dcp * rocket.diameter_m)
    if akw:
        changes["aero"] = replace(rocket.aero, **akw)
    rec = rocket.recovery
    if rec is not None:
        sd = values.get("parachute.drag_scale", 1.0)
        si = values.get("parachute.inflation_scale", 1.0)
        sv = values.get("separation.velocity_scale", 1.0)
        pkw: dict[str, Any] = {}
        if sd != 1.0:
            pkw["drag_coefficient"] = rec.parachute.drag_coefficient * sd
        if si != 1.0:
            pkw["fill_constant"] = rec.parachute.fill_constant * si
        rkw: dict[str, Any] = {}
        if pkw:
            rkw["parachute"] = replace(rec.parachute, **pkw)
        if sv != 1.0:
            rkw["separation"] = replace(rec.separation, relative_velocity_mps=(
                rec.separation.relative_velocity_mps * sv))
        if rkw:
            changes["recovery"] = replace(rec, **rkw)
    return replace(rocket, **changes) if changes else rocket


def _perturbed_wind(env: Environment, grid: np.ndarray, scale: float, de: np.ndarray,
                    dn: np.ndarray, index: int) -> WindProfile | None:
    """The sample's wind: the wind the nominal flies (the environment's, its above-top
    blend included) on the grid, scaled and perturbed. Everything else of the
    environment (site, Earth, measured atmosphere) is the nominal's."""
    if scale == 1.0 and not np.any(de) and not np.any(dn):
        return env.wind
    # the nominal's wind at the grid and at every point of its table within the grid
    # (so that, unperturbed, it is the nominal's wind exactly), plus the perturbation
    # drawn on the grid and interpolated between its levels
    knots, _ = env.wind_table()
    h = np.unique(np.concatenate([grid, knots[(knots > grid[0]) & (knots < grid[-1])]]))
    w = env.wind_enu(h)
    base = env.wind
    up = None if base is None or not np.any(np.isfinite(base.up_mps)) else w[:, 2]
    return WindProfile(altitude_m=h, east_mps=scale * w[:, 0] + np.interp(h, grid, de),
                       north_mps=scale * w[:, 1] + np.interp(h, grid, dn), up_mps=up,
                       stamp=math.nan if base is None else base.stamp,
                       source="synthetic" if base is None else base.source,
                       provenance=(f"{'calm' if base is None else base.provenance} "
                                   f"(dispersion sample {index})"),
                       station_id="" if base is None else base.station_id)


def _launcher(el: float, az: float, d_el: float, d_az: float) -> tuple[float, float]:
    e, a = el + d_el, az + d_az
    if e > 90.0:                 # tilted past the vertical: towards the other side
        e, a = 180.0 - e, a + 180.0
    return e, a % 360.0 if (d_el != 0.0 or d_az != 0.0) else a


@dataclass(frozen=True)
class _Base:
    """What every sample shares (sent once per worker)."""

    rocket: Rocket
    env: Environment
    elevation_deg: float
    azimuth_deg: float
    options: MissionOptions
    keeps_impulse: bool
    timing: str
    nominal_trigger_time_s: float | None
    grid_m: np.ndarray
    delay_method: str = "linear"
    trigger_rate: float | None = None      # d(trigger quantity)/dt at the nominal trigger


OUTPUTS = ("elevation_deg", "azimuth_deg", "separation_trigger_time_s",
           "separation_trigger_value",
           "separation_time_s", "separation_altitude_m", "separation_q_pa",
           "separation_q_min_pa", "apogee_altitude_m", "apogee_time_s",
           "opening_load_n",
           *(f"{b}_{k}" for b in BODIES
             for k in ("east_m", "north_m", "up_m", "lat_deg", "lon_deg", "time_s")),
           "sample_wall_time_s")


def _separation_for(base: _Base, rocket: Rocket, env: Environment, el: float, az: float,
                    values: dict[str, float], out: dict):
    """The sample's Separation: the plan's (its ejection velocity perturbed), delayed."""
    sep0 = rocket.recovery.separation          # perturb_rocket scaled its velocity
    if base.options.separation is not None:    # an override keeps its own trigger
        sv = values.get("separation.velocity_scale", 1.0)
        sep0 = base.options.separation
        if sv != 1.0:
            sep0 = replace(sep0, relative_velocity_mps=sep0.relative_velocity_mps * sv)
    delay = values.get("separation.delay_s", 0.0)
    if base.timing == "timer" and base.nominal_trigger_time_s is not None:
        out["separation_trigger_time_s"] = base.nominal_trigger_time_s
        return replace(sep0, trigger="time",
                       value=max(0.0, base.nominal_trigger_time_s + delay))
    if delay == 0.0:
        return sep0
    if sep0.trigger == "time":
        out["separation_trigger_time_s"] = sep0.value
        return replace(sep0, value=max(0.0, sep0.value + delay))
    if base.delay_method == "linear" and base.trigger_rate is not None:
        # the trigger quantity (q or altitude, on the way up) moves on at the nominal
        # flight's rate for the delay: the same separation to first order in the delay
        value = sep0.value + base.trigger_rate * delay
        if value > 0.0:
            out["separation_trigger_value"] = value
            return replace(sep0, value=value)
    # the sample's own trigger time: fly its ascent to the trigger first
    fo = base.options.flight
    fopts = FlightOptions(**{**fo.__dict__, "separation_trigger": sep0.trigger,
                             "separation_value": sep0.value, "stop": "impact"})
    asc = simulate(rocket, env, elevation_deg=el, azimuth_deg=az, options=fopts)
    ev = asc.event("separation") or (asc.event("apogee") if sep0.trigger == "apogee"
                                     else None)
    if ev is None:
        return sep0          # never triggered: simulate_mission reports the failure
    out["separation_trigger_time_s"] = ev.time_s
    return replace(sep0, trigger="time", value=max(0.0, ev.time_s + delay))


def _fly_sample(base: _Base, index: int, values: dict[str, float], de: np.ndarray,
                dn: np.ndarray) -> dict:
    """One sample: never raises; failures are recorded in the returned record."""
    t0 = time.perf_counter()
    out: dict[str, Any] = {k: math.nan for k in OUTPUTS}
    rec: dict[str, Any] = {"index": index, "status": "failed", "failure_kind": "",
                           "failure_reason": "", "out": out}
    try:
        rocket = perturb_rocket(base.rocket, values, base.keeps_impulse)
        env = base.env.with_wind(_perturbed_wind(
            base.env, base.grid_m, values.get("wind.forecast_error_scale", 1.0), de, dn,
            index))
        el, az = _launcher(base.elevation_deg, base.azimuth_deg,
                           values.get("launcher.elevation_error_deg", 0.0),
                           values.get("launcher.azimuth_error_deg", 0.0))
        out["elevation_deg"], out["azimuth_deg"] = el, az
        sep = _separation_for(base, rocket, env, el, az, values, out)
        opts = replace(base.options, separation=sep)
        m = simulate_mission(rocket, env, elevation_deg=el, azimuth_deg=az, options=opts)
        _fill_outputs(m, out)
        rec["descent_model"] = m.descent_model
        if m.failure_reason:
            rec["failure_kind"], rec["failure_reason"] = "condition", m.failure_reason
        elif any(not math.isfinite(out[f"{b}_east_m"]) for b in BODIES):
            missing = [b for b in BODIES if not math.isfinite(out[f"{b}_east_m"])]
            rec["failure_kind"] = "not_landed"
            rec["failure_reason"] = f"{' and '.join(missing)} did not reach the ground"
        else:
            rec["status"] = "ok"
    except Exception as exc:  # noqa: BLE001 - a sample's failure must not end the run
        rec["failure_kind"] = "error"
        rec["failure_reason"] = f"{type(exc).__name__}: {exc}"
    out["sample_wall_time_s"] = time.perf_counter() - t0
    return rec


def _fill_outputs(m, out: dict) -> None:
    s = m.summary()
    sep = s["separation"]
    for k, key in (("separation_time_s", "time_s"), ("separation_altitude_m", "altitude_m"),
                   ("separation_q_pa", "dynamic_pressure_pa"),
                   ("separation_q_min_pa", "q_min_pa")):
        v = sep.get(key)
        out[k] = math.nan if v is None else float(v)
    for k in ("apogee_altitude_m", "apogee_time_s"):
        out[k] = math.nan if s[k] is None else float(s[k])
    ol = s["inflation"].get("opening_load_n")
    out["opening_load_n"] = math.nan if ol is None else float(ol)
    for body, track in (("sonde", m.sonde), ("motor", m.motor)):
        land = s[f"{body}_landing"]
        if land["time_s"] is None:
            continue
        out[f"{body}_east_m"] = land["east_m"]
        out[f"{body}_north_m"] = land["north_m"]
        out[f"{body}_up_m"] = float(track.position_enu_m[-1, 2])
        out[f"{body}_lat_deg"] = land["lat_deg"]
        out[f"{body}_lon_deg"] = land["lon_deg"]
        out[f"{body}_time_s"] = land["time_s"]


def _run_items(base: _Base, items: list) -> list[dict]:
    return [_fly_sample(base, i, v, de, dn) for i, v, de, dn in items]


def _freeze(obj, seen=None) -> None:
    """Make every array inside the (unpickled) inputs read-only again.

    Unpickling gives writeable arrays; the compiled core is typed on read-only ones (as
    the loaders make them), and a writeable array would be a new signature that numba
    compiles afresh (about 20 s per worker) instead of loading it from its cache.
    """
    seen = set() if seen is None else seen
    if id(obj) in seen:
        return
    seen.add(id(obj))
    if isinstance(obj, np.ndarray):
        if obj.flags.writeable and obj.flags.owndata:
            obj.setflags(write=False)
        return
    if isinstance(obj, (list, tuple)):
        for x in obj:
            _freeze(x, seen)
        return
    if hasattr(obj, "__dataclass_fields__"):
        for f in fields(obj):
            _freeze(getattr(obj, f.name), seen)


_WORKER_BASE: _Base | None = None


def _init_worker(base: _Base) -> None:
    global _WORKER_BASE
    signal.signal(signal.SIGINT, signal.SIG_IGN)    # Ctrl-C is the parent's to handle
    _freeze(base)
    _WORKER_BASE = base


def _pool_chunk(items: list) -> list[dict]:
    assert _WORKER_BASE is not None, "worker not initialised"
    return _run_items(_WORKER_BASE, items)


def _dask_chunk(base: _Base, items: list) -> list[dict]:
    _freeze(base)
    return _run_items(base, items)


# -- statistics ----------------------------------------------------------------------

def ellipse_from_covariance(cov, sigma: float) -> dict:
    """The k-sigma ellipse of a 2x2 (east, north) covariance: semi-axes k sqrt(lambda),
    the major axis's angle from east towards north in (-90, 90] deg, and the probability
    a 2-D Gaussian puts inside it, 1 - exp(-k^2/2)."""
    c = np.asarray(cov, dtype=float)
    if c.shape != (2, 2) or not np.all(np.isfinite(c)):
        return {"sigma": float(sigma), "probability": _prob(sigma), "semi_major_m": None,
                "semi_minor_m": None, "angle_deg": None}
    c = 0.5 * (c + c.T)
    lam, vec = np.linalg.eigh(c)
    lam = np.clip(lam, 0.0, None)
    major = vec[:, 1]
    ang = math.degrees(math.atan2(major[1], major[0]))
    if ang <= -90.0:
        ang += 180.0
    elif ang > 90.0:
        ang -= 180.0
    return {"sigma": float(sigma), "probability": _prob(sigma),
            "semi_major_m": float(sigma * math.sqrt(lam[1])),
            "semi_minor_m": float(sigma * math.sqrt(lam[0])), "angle_deg": ang}


def _prob(k: float) -> float:
    return float(1.0 - math.exp(-0.5 * k * k))


def ellipse_points(mean, cov, sigma: float, n: int = 72) -> np.ndarray:
    """(n+1, 2) closed ring (east, north) of the k-sigma ellipse, counter-clockwise."""
    e = ellipse_from_covariance(cov, sigma)
    if e["semi_major_m"] is None:
        return np.zeros((0, 2))
    a, b = e["semi_major_m"], e["semi_minor_m"]
    th = math.radians(e["angle_deg"])
    u = np.array([math.cos(th), math.sin(th)])
    v = np.array([-u[1], u[0]])                  # +90 deg: counter-clockwise ring
    t = np.linspace(0.0, 2.0 * math.pi, n + 1)
    pts = np.asarray(mean, float)[None, :] + (a * np.cos(t))[:, None] * u \
        + (b * np.sin(t))[:, None] * v
    pts[-1] = pts[0]
    return pts


def points_in_polygon(x, y, vertices) -> np.ndarray:
    """Even-odd (ray casting) test of points (x, y) against a polygon of (x, y)
    vertices (closed implicitly); a boolean array of the points' shape."""
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    v = np.asarray(vertices, dtype=float)
    if v.ndim != 2 or v.shape[1] != 2 or v.shape[0] < 3:
        raise ValueError("the polygon needs at least 3 (x, y) vertices")
    inside = np.zeros(np.broadcast(x, y).shape, dtype=bool)
    xj, yj = v[-1]
    for xi, yi in v:
        crosses = (yi > y) != (yj > y)
        with np.errstate(divide="ignore", invalid="ignore"):
            xc = (xj - xi) * (y - yi) / (yj - yi) + xi
        inside ^= crosses & (x < xc)
        xj, yj = xi, yi
    return inside


def _wilson(k: int, n: int, z: float = 1.959963984540054) -> list[float] | None:
    if n == 0:
        return None
    p = k / n
    den = 1.0 + z * z / n
    c = (p + z * z / (2 * n)) / den
    h = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    return [max(0.0, c - h), min(1.0, c + h)]


def landing_statistics(east, north, polygon=None, *, lat_deg=None, lon_deg=None) -> dict:
    """Statistics of landing points (east, north) in m.

    ``polygon``: a :class:`SafetyArea`, or (M, 2) ENU (east, north) vertices; a geodetic
    SafetyArea needs ``lat_deg``/``lon_deg`` of the points. Returns the mean, the sample
    covariance (ddof 1), the 1/2/3-sigma ellipses, CEP50/CEP90 (radius about the mean that
    holds 50/90 % of the points), and the fraction of points outside the polygon with its
    95 % Wilson interval (None without a polygon).
    """
    e = np.asarray(east, dtype=float).ravel()
    n = np.asarray(north, dtype=float).ravel()
    if e.shape != n.shape:
        raise ValueError("east and north need the same length")
    cnt = int(e.size)
    out: dict[str, Any] = {"count": cnt}
    if cnt == 0:
        mean = [math.nan, math.nan]
        cov = np.full((2, 2), math.nan)
    else:
        mean = [float(np.mean(e)), float(np.mean(n))]
        cov = np.cov(np.vstack([e, n]), ddof=1) if cnt > 1 else np.full((2, 2), math.nan)
    out["mean_east_m"], out["mean_north_m"] = mean
    out["covariance_m2"] = cov.tolist()
    out["std_east_m"] = float(math.sqrt(cov[0, 0])) if np.isfinite(cov[0, 0]) else math.nan
    out["std_north_m"] = float(math.sqrt(cov[1, 1])) if np.isfinite(cov[1, 1]) else math.nan
    out["ellipses"] = [ellipse_from_covariance(cov, k) for k in SIGMAS]
    if cnt:
        r = np.hypot(e - mean[0], n - mean[1])
        out["cep50_m"] = float(np.quantile(r, 0.5))
        out["cep90_m"] = float(np.quantile(r, 0.9))
    else:
        out["cep50_m"] = out["cep90_m"] = math.nan
    out["probability_outside_safety_area"] = None
    out["outside_safety_area_count"] = None
    out["probability_outside_safety_area_ci95"] = None
    if polygon is not None:
        if isinstance(polygon, SafetyArea):
            inside = polygon.contains(east=e, north=n, lat_deg=lat_deg, lon_deg=lon_deg)
        else:
            inside = points_in_polygon(e, n, polygon)
        k = int(np.count_nonzero(~inside))
        out["outside_safety_area_count"] = k
        out["probability_outside_safety_area"] = (k / cnt) if cnt else math.nan
        out["probability_outside_safety_area_ci95"] = _wilson(k, cnt)
    return out


def _ground_geodetic(sf: np.ndarray, e, n, ground_m: float, up=None):
    """lat, lon (deg) of the ground point at ENU (e, n): the up coordinate is found (from
    ``up``, or the sphere's drop) so that the ellipsoidal height is ``ground_m``."""
    e = np.asarray(e, float)
    n = np.asarray(n, float)
    if up is None:
        u = -(e * e + n * n) / (2.0 * 6371e3) + (ground_m - float(sf[SITE_H_M]))
    else:
        u = np.broadcast_to(np.asarray(up, float), e.shape).copy()
    for _ in range(4):
        _, _, h = enu_to_geodetic(sf, e, n, u)
        u = u - (h - ground_m)
    lat, lon, _ = enu_to_geodetic(sf, e, n, u)
    return lat, lon


# -- result --------------------------------------------------------------------------

def _clean(v):
    """JSON-safe: NaN/inf to None, numpy to Python."""
    if isinstance(v, dict):
        return {k: _clean(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_clean(x) for x in v]
    if isinstance(v, np.ndarray):
        return _clean(v.tolist())
    if isinstance(v, (np.floating, float)):
        f = float(v)
        return f if math.isfinite(f) else None
    if isinstance(v, np.integer):
        return int(v)
    if isinstance(v, np.bool_):
        return bool(v)
    return v


@dataclass
class DispersionResult:
    """Every sample's inputs and outputs, failures, and the landing statistics.

    Arrays are indexed by sample (length ``samples``): ``inputs[name]`` (the drawn
    values, names of :data:`PARAMETERS`), ``outputs[name]`` (:data:`OUTPUTS`; NaN where
    not reached), ``status`` ("ok", "failed", "not_run" after a cancel),
    ``failure_kind``, ``failure_reason``; the wind perturbations (samples, G) on
    ``wind_grid_m``.
    """

    samples: int
    seed: int
    model: UncertaintyModel
    rocket: Rocket
    environment: Environment
    elevation_deg: float
    azimuth_deg: float
    wind_provenance: str
    inputs: dict[str, np.ndarray]
    outputs: dict[str, np.ndarray]
    status: np.ndarray
    failure_kind: np.ndarray
    failure_reason: np.ndarray
    wind_grid_m: np.ndarray
    wind_perturbation_east_mps: np.ndarray
    wind_perturbation_north_mps: np.ndarray
    nominal: dict
    options: MissionOptions
    descent_model: str
    wall_time_s: float
    workers: int
    scheduler: str | None
    chunk_size: int
    cancelled: bool = False
    _stats: dict | None = field(default=None, repr=False)

    @property
    def site(self) -> LaunchSite:
        return self.environment.site

    @property
    def wind(self) -> WindProfile | None:
        return self.environment.wind

    @property
    def ok(self) -> np.ndarray:
        return self.status == "ok"

    @property
    def completed(self) -> int:
        return int(np.count_nonzero(self.status != "not_run"))

    @property
    def failed(self) -> int:
        return int(np.count_nonzero(self.status == "failed"))

    @property
    def ground_altitude_m(self) -> float:
        g = self.options.flight.ground_altitude_m
        return self.site.altitude_m if g is None else float(g)

    def site_frame(self) -> np.ndarray:
        return site_frame(self.site.latitude_deg, self.site.longitude_deg,
                          self.site.altitude_m)

    def landing(self, body: str, only_ok: bool = True) -> dict[str, np.ndarray]:
        """east, north, up, lat, lon of a body's landing points (successful samples)."""
        sel = self.ok if only_ok else np.ones(self.samples, bool)
        return {k: self.outputs[f"{body}_{k}"][sel]
                for k in ("east_m", "north_m", "up_m", "lat_deg", "lon_deg", "time_s")}

    def statistics(self) -> dict:
        if self._stats is None:
            self._stats = self._compute_stats()
        return self._stats

    def _compute_stats(self) -> dict:
        sf = self.site_frame()
        stats: dict[str, Any] = {}
        for body in BODIES:
            p = self.landing(body)
            st = landing_statistics(p["east_m"], p["north_m"], self.model.safety_area,
                                    lat_deg=p["lat_deg"], lon_deg=p["lon_deg"])
            if st["count"]:
                lat, lon = _ground_geodetic(sf, st["mean_east_m"], st["mean_north_m"],
                                            self.ground_altitude_m,
                                            up=float(np.mean(p["up_m"])))
                st["mean_lat_deg"], st["mean_lon_deg"] = float(lat), float(lon)
            else:
                st["mean_lat_deg"] = st["mean_lon_deg"] = math.nan
            st["mean_time_s"] = float(np.mean(p["time_s"])) if st["count"] else math.nan
            nom = self.nominal.get(f"{body}_landing") or {}
            if nom.get("east_m") is not None and st["count"]:
                st["mean_minus_nominal_east_m"] = st["mean_east_m"] - nom["east_m"]
                st["mean_minus_nominal_north_m"] = st["mean_north_m"] - nom["north_m"]
            stats[body] = st
        ok = self.ok
        for key, name in (("separation_altitude", "separation_altitude_m"),
                          ("apogee_altitude", "apogee_altitude_m")):
            v = self.outputs[name][ok]
            v = v[np.isfinite(v)]
            stats[key] = {"count": int(v.size),
                          "mean_m": float(np.mean(v)) if v.size else math.nan,
                          "std_m": float(np.std(v, ddof=1)) if v.size > 1 else math.nan,
                          "min_m": float(np.min(v)) if v.size else math.nan,
                          "max_m": float(np.max(v)) if v.size else math.nan}
        return stats

    def failures(self) -> list[dict]:
        idx = np.flatnonzero(self.status == "failed")
        return [{"index": int(i), "kind": str(self.failure_kind[i]),
                 "reason": str(self.failure_reason[i])} for i in idx]

    def summary(self, include_samples: bool = False) -> dict:
        """The JSON summary (documented in ``docs/dispersion.md``); with
        ``include_samples`` each body also lists its successful samples' ``sample_index``,
        ``sample_east_m``, ``sample_north_m``, ``sample_lat_deg``, ``sample_lon_deg``."""
        st = self.statistics()
        if include_samples:
            st = {k: dict(v) for k, v in st.items()}
            idx = np.flatnonzero(self.ok)
            for body in BODIES:
                p = self.landing(body)
                st[body].update(sample_index=idx, sample_east_m=p["east_m"],
                                sample_north_m=p["north_m"], sample_lat_deg=p["lat_deg"],
                                sample_lon_deg=p["lon_deg"])
        kinds: dict[str, int] = {}
        for f in self.failures():
            kinds[f["kind"]] = kinds.get(f["kind"], 0) + 1
        ok = int(np.count_nonzero(self.ok))
        s = {
            "samples": self.samples,
            "completed_samples": self.completed,
            "successful_samples": ok,
            "failed_samples": self.failed,
            "cancelled": self.cancelled,
            "seed": self.seed,
            "wall_time_s": self.wall_time_s,
            "samples_per_s": self.completed / self.wall_time_s if self.wall_time_s else None,
            "workers": self.workers,
            "scheduler": self.scheduler,
            "chunk_size": self.chunk_size,
            "descent_model": self.descent_model,
            "flight_rtol": self.options.flight.rtol,
            "descent_rtol": self.options.descent_rtol,
            "close_approach_window_s": self.options.close_approach_window_s,
            "earth_model": self.environment.earth.name,
            "environment": self.environment.describe(),
            "site": {"name": self.site.name, "lat_deg": self.site.latitude_deg,
                     "lon_deg": self.site.longitude_deg,
                     "altitude_m": self.site.altitude_m},
            "elevation_deg": self.elevation_deg,
            "azimuth_deg": self.azimuth_deg,
            "wind": self.wind_provenance,
            "nominal": self.nominal,
            "sonde": st["sonde"],
            "motor": st["motor"],
            "separation_altitude": st["separation_altitude"],
            "apogee_altitude": st["apogee_altitude"],
            "failures_by_kind": kinds,
            "failures": self.failures(),
            "uncertainty": self.model.to_json(),
        }
        return _clean(s)

    def sample_values(self, index: int) -> dict[str, float]:
        """Sample ``index``'s drawn scalar inputs."""
        return {k: float(v[index]) for k, v in self.inputs.items()}

    def sample_wind(self, index: int) -> WindProfile | None:
        """The wind profile sample ``index`` flew (in ``environment``'s air)."""
        return _perturbed_wind(self.environment, self.wind_grid_m,
                               float(self.inputs["wind.forecast_error_scale"][index]),
                               self.wind_perturbation_east_mps[index],
                               self.wind_perturbation_north_mps[index], index)

    def sample_rocket(self, index: int) -> Rocket:
        """The rocket sample ``index`` flew (motor, mass, aerodynamics, recovery)."""
        return perturb_rocket(self.rocket, self.sample_values(index),
                              self.model.burn_time_keeps_impulse)


# -- running --------------------------------------------------------------------------

#: The ascent tolerances of the samples: a quarter fewer steps than the defaults; the
#: landing points move by tens of metres (docs/dispersion.md), 0.3 % of their 1 sigma.
SAMPLE_FLIGHT = FlightOptions(rtol=1e-5, atol_position_m=1e-2, atol_velocity_mps=1e-4,
                              atol_quaternion=1e-6, atol_rate_radps=1e-5, observables=False)


def default_options() -> MissionOptions:
    """The options of the dispersion samples: the looser ascent tolerances of
    :data:`SAMPLE_FLIGHT`, no rocket-sonde close-approach window (its distance is not
    needed), point-mass descent."""
    return MissionOptions(flight=SAMPLE_FLIGHT, close_approach_window_s=0.0,
                          descent_model="point_mass")


def _default_workers() -> int:
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:          # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


def _nominal_summary(m) -> dict:
    s = m.summary()
    return _clean({"sonde_landing": s["sonde_landing"], "motor_landing": s["motor_landing"],
                   "apogee_altitude_m": s["apogee_altitude_m"],
                   "separation_altitude_m": s["separation"]["altitude_m"],
                   "separation_time_s": s["separation"]["time_s"],
                   "separation_q_pa": s["separation"]["dynamic_pressure_pa"],
                   "q_min_pa": s["separation"]["q_min_pa"],
                   "failure_reason": s["failure_reason"], "status": s["status"]})


def run_dispersion(rocket: Rocket, env: Environment, *, elevation_deg: float = 85.0,
                   azimuth_deg: float = 0.0, model: UncertaintyModel | None = None,
                   samples: int = 1000, seed: int = 1, workers: int | None = None,
                   scheduler=None, progress: Callable[[int, int], None] | None = None,
                   cancel: threading.Event | None = None,
                   options: MissionOptions | None = None,
                   chunk_size: int | None = None) -> DispersionResult:
    """Fly ``samples`` perturbed missions in ``env`` and gather their landing points.

    Every sample flies the environment's site, Earth and atmosphere; its wind is the
    environment's (the above-top policy included) scaled and perturbed.

    ``workers``: local processes (default: all cores; 1 runs in this process);
    ``scheduler``: a Dask scheduler address or ``distributed.Client`` (then ``workers``
    is ignored); ``progress(done, total)`` after each chunk; ``cancel``: a
    ``threading.Event`` checked between chunks (a cancelled run returns the partial
    result, ``cancelled`` true). ``options`` default to :func:`default_options`.
    """
    t_start = time.perf_counter()
    if rocket.recovery is None:
        raise ValueError(f"rocket {rocket.name!r} has no recovery section: nothing to "
                         "disperse")
    if not (isinstance(samples, int) and samples >= 1):
        raise ValueError(f"samples = {samples!r}: must be a positive integer")
    if not (isinstance(seed, (int, np.integer)) and seed >= 0):
        raise ValueError(f"seed = {seed!r}: must be a non-negative integer")
    model = model or UncertaintyModel.default()
    options = options or default_options()
    if not isinstance(env, Environment):
        raise TypeError(f"env must be an Environment, got {type(env).__name__}")

    # the nominal mission (also validates the setting: its exception is the caller's)
    nominal_m = simulate_mission(rocket, env, elevation_deg=elevation_deg,
                                 azimuth_deg=azimuth_deg, options=options)
    nominal = _nominal_summary(nominal_m)
    t_trig = None
    if model.separation_timing == "timer":
        t_trig = nominal["separation_time_s"]
        if t_trig is None:
            raise ValueError("separation timing 'timer' needs the nominal flight to reach "
                             "its separation trigger; it did not: "
                             + nominal["failure_reason"])

    rate = None
    sep_plan = options.separation or rocket.recovery.separation
    delay_d = model.distribution("separation.delay_s")
    if (model.separation_delay_method == "linear" and model.separation_timing == "trigger"
            and sep_plan.trigger in ("dynamic_pressure", "altitude")
            and not (delay_d.is_constant and delay_d.nominal == 0.0)):
        rate = _trigger_rate(rocket, env, elevation_deg, azimuth_deg, options, sep_plan)
    grid = model.wind.grid(env)
    values, de, dn = sample_inputs(model, int(seed), samples, grid)
    base = _Base(rocket=rocket, env=env,
                 elevation_deg=float(elevation_deg), azimuth_deg=float(azimuth_deg),
                 options=options, keeps_impulse=model.burn_time_keeps_impulse,
                 timing=model.separation_timing, nominal_trigger_time_s=t_trig,
                 delay_method=model.separation_delay_method, trigger_rate=rate,
                 grid_m=grid)
    items = [(i, {k: float(values[k][i]) for k in _PARAM_NAMES}, de[i], dn[i])
             for i in range(samples)]

    records: dict[int, dict] = {}
    sched_name = None
    if scheduler is not None:
        n_workers, sched_name, size, cancelled = _run_dask(
            base, items, scheduler, chunk_size, progress, cancel, records)
    else:
        n_workers = int(workers) if workers is not None else _default_workers()
        if n_workers < 1:
            raise ValueError(f"workers = {workers!r}: must be >= 1")
        size = chunk_size or _chunk_size(samples, n_workers)
        chunks = [items[k:k + size] for k in range(0, samples, size)]
        n_workers = min(n_workers, len(chunks))
        if n_workers == 1:
            cancelled = _run_serial(base, chunks, progress, cancel, records, samples)
        else:
            cancelled = _run_pool(base, chunks, n_workers, progress, cancel, records,
                                  samples)

    status = np.full(samples, "not_run", dtype=object)
    kind = np.full(samples, "", dtype=object)
    reason = np.full(samples, "", dtype=object)
    outputs = {k: np.full(samples, math.nan) for k in OUTPUTS}
    descent = nominal_m.descent_model
    for i, r in records.items():
        status[i], kind[i], reason[i] = r["status"], r["failure_kind"], r["failure_reason"]
        for k, v in r["out"].items():
            outputs[k][i] = v
        descent = r.get("descent_model", descent)
    return DispersionResult(
        samples=samples, seed=int(seed), model=model, rocket=rocket, environment=env,
        elevation_deg=float(elevation_deg), azimuth_deg=float(azimuth_deg),
        wind_provenance="calm" if env.wind is None else env.wind.provenance, inputs={k: np.asarray(v) for k, v in values.items()},
        outputs=outputs, status=status.astype(str), failure_kind=kind.astype(str),
        failure_reason=reason.astype(str), wind_grid_m=grid,
        wind_perturbation_east_mps=de, wind_perturbation_north_mps=dn, nominal=nominal,
        options=options, descent_model=descent, wall_time_s=time.perf_counter() - t_start,
        workers=n_workers, scheduler=sched_name, chunk_size=size, cancelled=cancelled)


def _trigger_rate(rocket, env, el, az, options, sep) -> float | None:
    """d(value)/dt of a q or altitude trigger at the nominal separation: a central
    difference of the times at which two nominal ascents reach value (1 -+ 1 %)."""
    if sep.trigger not in ("dynamic_pressure", "altitude") or not sep.value > 0.0:
        return None
    times = []
    for f in (0.99, 1.01):
        fo = FlightOptions(**{**options.flight.__dict__, "separation_trigger": sep.trigger,
                              "separation_value": sep.value * f, "stop": "impact"})
        ev = simulate(rocket, env, elevation_deg=el, azimuth_deg=az,
                      options=fo).event("separation")
        if ev is None:
            return None
        times.append(ev.time_s)
    if times[1] == times[0]:
        return None
    return (0.02 * sep.value) / (times[1] - times[0])


def _chunk_size(samples: int, workers: int) -> int:
    """About 6 chunks per worker (load balance, progress, cancel latency), 1 .. 16."""
    return int(max(1, min(16, math.ceil(samples / (6 * workers)))))


def _report(progress, done: int, total: int) -> None:
    if progress is not None:
        progress(done, total)


def _run_serial(base, chunks, progress, cancel, records, total) -> bool:
    done = 0
    for chunk in chunks:
        if cancel is not None and cancel.is_set():
            return True
        for r in _run_items(base, chunk):
            records[r["index"]] = r
        done += len(chunk)
        _report(progress, done, total)
    return False


def _chunk_failed(chunk, exc) -> list[dict]:
    """Records for a chunk whose worker died or whose task failed as a whole."""
    reason = f"worker failed: {type(exc).__name__}: {exc}"
    return [{"index": i, "status": "failed", "failure_kind": "error",
             "failure_reason": reason, "out": {}} for i, *_ in chunk]


def _run_pool(base, chunks, n_workers, progress, cancel, records, total) -> bool:
    ctx = multiprocessing.get_context("spawn")
    done = 0
    cancelled = False
    pending = list(reversed(chunks))
    window = 2 * n_workers
    with ProcessPoolExecutor(max_workers=n_workers, mp_context=ctx,
                             initializer=_init_worker, initargs=(base,)) as pool:
        running: dict = {}
        while pending or running:
            if cancel is not None and cancel.is_set() and not cancelled:
                cancelled = True
                pending.clear()
                for f in list(running):
                    if f.cancel():          # not started yet: its samples stay not_run
                        del running[f]
            while pending and len(running) < window:
                chunk = pending.pop()
                running[pool.submit(_pool_chunk, chunk)] = chunk
            if not running:
                break
            finished, _ = wait(list(running), timeout=0.5, return_when=FIRST_COMPLETED)
            for f in finished:
                chunk = running.pop(f)
                if f.cancelled():
                    continue
                try:
                    res = f.result()
                except Exception as exc:    # noqa: BLE001 - a dead worker, recorded
                    res = _chunk_failed(chunk, exc)
                for r in res:
                    records[r["index"]] = r
                done += len(res)
                _report(progress, done, total)
    return cancelled


def _run_dask(base, items, scheduler, chunk_size, progress, cancel, records):
    try:
        from distributed import Client
    except ImportError as exc:    # pragma: no cover - optional dependency
        raise RuntimeError("a Dask scheduler was given but dask.distributed is not "
                           "installed (pip install 'dask[distributed]')") from exc
    own = not isinstance(scheduler, Client)
    client = Client(scheduler, set_as_default=False) if own else scheduler
    try:
        name = str(scheduler) if own else str(client.scheduler.address)
        nthreads = max(1, sum(client.nthreads().values()))
        size = chunk_size or _chunk_size(len(items), nthreads)
        chunks = [items[k:k + size] for k in range(0, len(items), size)]
        base_f = client.scatter(base, broadcast=True)
        pending = list(reversed(chunks))
        window = 2 * nthreads
        total, done, cancelled = len(items), 0, False
        running: dict = {}
        while pending or running:
            if cancel is not None and cancel.is_set() and not cancelled:
                cancelled = True
                pending.clear()
                if running:             # Dask cannot wait for "started" only: drop all
                    client.cancel(list(running))
                    running.clear()
                break
            while pending and len(running) < window:
                chunk = pending.pop()
                running[client.submit(_dask_chunk, base_f, chunk, pure=False)] = chunk
            finished = [f for f in running if f.done()]
            if not finished:         # (distributed.wait needs a default client)
                time.sleep(0.05)
                continue
            for f in finished:
                chunk = running.pop(f)
                try:
                    res = f.result()
                except Exception as exc:    # noqa: BLE001 - a lost task, recorded
                    res = _chunk_failed(chunk, exc)
                for r in res:
                    records[r["index"]] = r
                done += len(res)
                _report(progress, done, total)
        return nthreads, name, size, cancelled
    finally:
        if own:
            client.close()


# -- command line ----------------------------------------------------------------------
