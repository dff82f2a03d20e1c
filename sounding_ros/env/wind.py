"""Wind profiles: validated layers of wind (see ``WindProfile`` for the conventions)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
import numpy as np
from sounding_ros.env.site import LaunchSite


#: Names of ``WindProfile.source``, in the order of the message's SOURCE_* constants.
SOURCES = ("unknown", "file", "radiosonde", "bag", "forecast", "synthetic")


#: Faster horizontal winds are rejected as implausible. The strongest measured jets
#: (tropospheric ~110 m/s, mesospheric ~150 m/s) stay below it.
MAX_HORIZONTAL_WIND_MPS = 200.0


MAX_VERTICAL_WIND_MPS = 50.0


class WindError(ValueError):
    """A wind profile is unusable; the message names the layer and the reason."""


def _column(values, n: int) -> np.ndarray:
    if values is None:
        return np.full(n, np.nan)
    arr = np.asarray(values, dtype=float).reshape(-1)
    return arr


@dataclass(frozen=True, eq=False)
class WindProfile:
    """Layers of wind over a site, validated on construction.

    Arrays are read-only float64 of equal length, ordered by strictly increasing
    ``altitude_m``. ``stamp`` is the time the profile is valid for, POSIX seconds (NaN
    when unknown).
    """

    altitude_m: np.ndarray
    east_mps: np.ndarray
    north_mps: np.ndarray
    up_mps: np.ndarray | None = None
    temperature_k: np.ndarray | None = None
    pressure_pa: np.ndarray | None = None
    density_kgpm3: np.ndarray | None = None
    site: LaunchSite = field(default_factory=LaunchSite)
    stamp: float = math.nan
    source: str = "unknown"
    provenance: str = ""
    station_id: str = ""

    def __post_init__(self) -> None:
        alt = _column(self.altitude_m, 0)
        n = alt.size
        cols = {"altitude_m": alt}
        for name in ("east_mps", "north_mps", "up_mps", "temperature_k", "pressure_pa",
                     "density_kgpm3"):
            col = _column(getattr(self, name), n)
            if col.size != n:
                raise WindError(f"{name} has {col.size} values for {n} layers")
            cols[name] = col
        if self.source not in SOURCES:
            raise WindError(f"source {self.source!r} is not one of {', '.join(SOURCES)}")
        if n == 0:
            raise WindError("the profile has no layers")
        for i in range(n):
            a, e, no = (float(alt[i]), float(cols["east_mps"][i]),
                        float(cols["north_mps"][i]))
            where = f"layer {i} (altitude {a:g} m)"
            if not math.isfinite(a):
                raise WindError(f"layer {i}: altitude is {a!r}; it must be a finite number")
            if not (math.isfinite(e) and math.isfinite(no)):
                raise WindError(f"{where}: wind east/north = {e!r}/{no!r}; "
                                "both must be finite numbers")
            if math.hypot(e, no) > MAX_HORIZONTAL_WIND_MPS:
                raise WindError(f"{where}: horizontal wind {math.hypot(e, no):.1f} m/s is "
                                f"implausible (limit {MAX_HORIZONTAL_WIND_MPS:.0f} m/s)")
            up = float(cols["up_mps"][i])
            if math.isinf(up) or (math.isfinite(up) and abs(up) > MAX_VERTICAL_WIND_MPS):
                raise WindError(f"{where}: vertical wind {up!r} m/s is implausible "
                                f"(limit {MAX_VERTICAL_WIND_MPS:.0f} m/s)")
            for name, lo in (("temperature_k", 100.0), ("pressure_pa", 0.0),
                             ("density_kgpm3", 0.0)):
                v = float(cols[name][i])
                if math.isinf(v) or (math.isfinite(v) and v <= lo):
                    raise WindError(f"{where}: {name} = {v!r} must be > {lo} or NaN")
            if i and not a > alt[i - 1]:
                word = "repeats" if a == alt[i - 1] else "is below"
                raise WindError(f"{where} {word} layer {i - 1} (altitude "
                                f"{float(alt[i - 1]):g} m): altitudes must increase "
                                "strictly")
        for name, col in cols.items():
            col = np.array(col, dtype=float)
            col.setflags(write=False)
            object.__setattr__(self, name, col)

    # -- queries ---------------------------------------------------------------------
    @property
    def n_layers(self) -> int:
        return int(self.altitude_m.size)

    def wind_enu(self, altitude_m):
        """Air velocity (east, north, up) in m/s at the given altitude(s).

        Linear between layers, constant beyond the ends; unknown vertical wind is 0.
        """
        h = np.asarray(altitude_m, dtype=float)
        e = np.interp(h, self.altitude_m, self.east_mps)
        n = np.interp(h, self.altitude_m, self.north_mps)
        up = np.nan_to_num(self.up_mps, nan=0.0)
        u = np.interp(h, self.altitude_m, up)
        return np.stack([e, n, u], axis=-1)

    def is_calm(self) -> bool:
        return bool(np.all(self.east_mps == 0.0) and np.all(self.north_mps == 0.0)
                    and np.all(np.nan_to_num(self.up_mps) == 0.0))

    def with_site(self, site: LaunchSite) -> WindProfile:
        return WindProfile(self.altitude_m, self.east_mps, self.north_mps, self.up_mps,
                           self.temperature_k, self.pressure_pa, self.density_kgpm3,
                           site, self.stamp, self.source, self.provenance,
                           self.station_id)

    # -- constructors ----------------------------------------------------------------
    @classmethod
    def calm(cls, site: LaunchSite | None = None, top_m: float = 120_000.0) -> WindProfile:
        site = site or LaunchSite()
        return cls(altitude_m=[site.altitude_m, max(top_m, site.altitude_m + 1.0)],
                   east_mps=[0.0, 0.0], north_mps=[0.0, 0.0], site=site,
                   source="synthetic", provenance="calm air")

    @classmethod
    def constant(cls, east_mps: float, north_mps: float, *, site: LaunchSite | None = None,
                 top_m: float = 120_000.0) -> WindProfile:
        site = site or LaunchSite()
        return cls(altitude_m=[site.altitude_m, max(top_m, site.altitude_m + 1.0)],
                   east_mps=[east_mps] * 2, north_mps=[north_mps] * 2, site=site,
                   source="synthetic", provenance=f"constant {east_mps}/{north_mps} m/s")
