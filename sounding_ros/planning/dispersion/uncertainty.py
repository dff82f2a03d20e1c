"""The uncertainty model of the dispersion: input distributions, the wind perturbation
model, the safety area, read from YAML."""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any

import numpy as np
from scipy.special import ndtr, ndtri

from sounding_ros.config import ConfigError, Section, load_yaml
from sounding_ros.env.earth import site_frame
from sounding_ros.env.environment import Environment
from sounding_ros.env.site import LaunchSite
from sounding_ros.paths import config_dir
from sounding_ros.planning.dispersion.failures import (
    DEFAULT_FAILURE_MODES,
    FailureMode,
    check_modes,
    modes_from_config,
)
from sounding_ros.planning.geometry import (
    ground_geodetic,
    points_in_polygon,
    polygon_problem,
    section_vertices,
)

#: The shipped model; ``UncertaintyModel.default()`` equals ``from_yaml`` of this file.
UNCERTAINTY_YAML = config_dir() / "uncertainty.yaml"


DISTRIBUTIONS = ("normal", "uniform", "truncated_normal", "fixed")


TINY_UNIFORM = 2.0 ** -54          # keeps the uniform variates strictly inside (0, 1)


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


PARAM_NAMES = tuple(p[0] for p in PARAMETERS)


#: The inputs drawn again, independently, for each lower stage of a multi-stage vehicle
#: (``<stage>.<input>``), from the same distributions as the upper stage's: its motor,
#: its inert mass and the aerodynamics of the configuration it carries (its axial-force
#: factor also scales its fall once spent). An assumption: a stage's own errors are not
#: given apart from the vehicle's. Drawn after the wind, so adding stages changes no
#: other input's variates.
STAGE_PARAMETERS = ("motor.thrust_scale", "motor.burn_time_scale",
                    "motor.misalignment_y_deg", "motor.misalignment_z_deg",
                    "mass.liftoff_mass_scale", "aerodynamics.axial_force_scale",
                    "aerodynamics.normal_force_scale", "aerodynamics.cp_shift_calibers")


def stage_parameter_names(stages) -> tuple[str, ...]:
    """The drawn inputs of ``stages`` (their names, bottom first), in draw order."""
    return tuple(f"{st}.{p}" for st in stages for p in STAGE_PARAMETERS)


_PARAM_DEFAULTS = {p[0]: p[1] for p in PARAMETERS}


PARAM_SCALE = {p[0]: p[2] for p in PARAMETERS}


# the YAML key of each parameter: the misalignment's two components share one
_YAML_KEY = {n: n for n in PARAM_NAMES}
_YAML_KEY["motor.misalignment_y_deg"] = "motor.misalignment_deg"
_YAML_KEY["motor.misalignment_z_deg"] = "motor.misalignment_deg"


_IDENTITY = {n: (1.0 if PARAM_SCALE[n] or n == "wind.forecast_error_scale" else 0.0)
             for n in PARAM_NAMES}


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
    (as GeoJSON draws them); an ENU polygon in the launcher's ENU plane. A point on an
    edge counts as inside. The polygon must be simple (no self-intersection) and have an
    area. No antimeridian or pole crossing.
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
        problem = polygon_problem(v)
        if problem:
            raise ValueError(f"{self.name}: {problem}")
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
        lat, lon = ground_geodetic(sf, e, n, site.altitude_m)
        return list(zip(lon.tolist(), lat.tolist()))

    def to_json(self) -> dict:
        return {"name": self.name, "frame": self.frame,
                "vertices": [list(p) for p in self.vertices]}

    @classmethod
    def from_section(cls, sec: Section) -> SafetyArea:
        frame = sec.str("frame", "geodetic", choices=("geodetic", "enu"))
        name = sec.str("name", "safety area")
        verts = section_vertices(sec, frame)
        sec.finish()
        try:
            return cls(verts, frame, name)
        except ValueError as exc:
            raise sec.error("vertices", str(exc), [list(v) for v in verts]) from None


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
    # the failure modes drawn per sample (``failures``: at most one fires; none: ())
    failure_modes: tuple[FailureMode, ...] = ()

    def __post_init__(self) -> None:
        object.__setattr__(self, "failure_modes", tuple(self.failure_modes))
        check_modes(self.failure_modes)
        names = [n for n, _ in self.distributions]
        if sorted(names) != sorted(PARAM_NAMES):
            missing = set(PARAM_NAMES) - set(names)
            extra = set(names) - set(PARAM_NAMES)
            raise ValueError(f"distributions: missing {sorted(missing)}, unknown "
                             f"{sorted(extra)}")
        if self.separation_timing not in ("trigger", "timer"):
            raise ValueError(f"separation_timing = {self.separation_timing!r}: must be "
                             "trigger or timer")
        if self.separation_delay_method not in ("linear", "exact"):
            raise ValueError(f"separation_delay_method = {self.separation_delay_method!r}:"
                             " must be linear or exact")
        order = {n: i for i, n in enumerate(PARAM_NAMES)}
        object.__setattr__(self, "distributions",
                           tuple(sorted(self.distributions, key=lambda x: order[x[0]])))

    # -- construction -----------------------------------------------------------------
    @classmethod
    def default(cls) -> UncertaintyModel:
        """The documented defaults (``docs/dispersion.md``, ``config/uncertainty.yaml``)."""
        return cls(source="defaults", safety_area=DEFAULT_SAFETY_AREA,
                   failure_modes=DEFAULT_FAILURE_MODES)

    @classmethod
    def none(cls) -> UncertaintyModel:
        """Every uncertainty off: every sample flies the nominal mission."""
        return cls(distributions=tuple((n, Distribution.fixed(_IDENTITY[n]))
                                       for n in PARAM_NAMES),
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
                                                           positive=PARAM_SCALE[full])
            if group == "wind":
                wind = _wind_from_section(s)
            s.finish()
        area = SafetyArea.from_section(sec.section("safety_area")) \
            if sec.raw("safety_area", None) is not None else None
        modes = modes_from_config(sec, "failure_modes")
        sec.finish()
        return cls(distributions=tuple(dists.items()), wind=wind,
                   burn_time_keeps_impulse=keeps, separation_timing=timing,
                   separation_delay_method=delay_method,
                   safety_area=area, source=sec.source or "", failure_modes=modes)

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
                else self.safety_area.to_json(),
                "failure_modes": [m.to_json() for m in self.failure_modes]}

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
