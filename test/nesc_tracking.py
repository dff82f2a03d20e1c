"""NESC check-case 9 (the cannonball shot eastward along the Equator, NASA/TM-2015-218675;
test/data/nesc/case09_cannonball_eastward) as tracking input: a reference simulator's
trajectory becomes GNSS fixes with seeded noise, its own crossing of the impact surface
is the true impact. Used by test/test_tracking_nesc.py and
bench/bench_tracking_nesc.py.

The references end at 30 s, 3.1 km up and falling at 55 m/s, so the impact surface is
taken at ``SURFACE_M`` = 3,100 m above the ellipsoid, which each crosses in its last
tenth of a second (between the rows of 29.9 s and 30 s: the crossing linearly
interpolated, a chord error under 1 mm at 55 m/s and 9.8 m/s^2 over 0.1 s). The IIP is
then where the ball would cross that surface: the same physics as the ground's, with
the reference's own answer inside its data.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from sounding_ros.env.environment import Environment
from sounding_ros.env.site import LaunchSite

CASE = Path(__file__).resolve().parent / "data" / "nesc" / "case09_cannonball_eastward"
SIMS = tuple(f"sim_{i:02d}" for i in range(1, 7))
#: the impact surface, m above the WGS-84 ellipsoid (see above)
SURFACE_M = 3100.0
#: the issue's GNSS noise for the peer trajectories: 5 m and 0.1 m/s per axis
SIGMA_P_M, SIGMA_V_MPS = 5.0, 0.1
#: the vehicle: the NESC cannonball (config/nesc/sphere_drag.yaml)
VEHICLE = Path(__file__).resolve().parent.parent / "config" / "nesc" / "sphere_drag.yaml"


def environment() -> Environment:
    """The case's: WGS-84, rotating, J2; US 1976; no wind; the shot from (0, 0, 0)."""
    return Environment(site=LaunchSite(0.0, 0.0, 0.0), earth="wgs84")


@dataclass(frozen=True)
class Reference:
    """One simulator's trajectory (rows of 0.1 s) and its crossing of the surface."""

    sim: str
    time_s: np.ndarray
    latitude_deg: np.ndarray
    longitude_deg: np.ndarray
    altitude_m: np.ndarray
    velocity_enu_mps: np.ndarray          # the local east/north/up at the ball
    impact_latitude_deg: float
    impact_longitude_deg: float
    impact_time_s: float


def reference(sim: str) -> Reference:
    path = CASE / f"{sim}.csv"
    with path.open(newline="") as fh:
        rows = list(csv.DictReader(fh))
    if not rows:
        raise AssertionError(f"{path}: no rows")

    def col(name: str) -> np.ndarray:
        try:
            return np.array([float(r[name]) for r in rows])
        except (KeyError, ValueError) as exc:
            raise AssertionError(f"{path}: column {name!r}: {exc}") from exc
    t, lat, lon, h = (col("time_s"), col("latitude_deg"), col("longitude_deg"),
                      col("altitudeMsl_m"))
    v = np.column_stack([col("feVelocity_m_s_E"), col("feVelocity_m_s_N"),
                         -col("feVelocity_m_s_D")])
    apogee = int(np.argmax(h))
    down = np.nonzero((h[apogee:-1] >= SURFACE_M) & (h[apogee + 1:] < SURFACE_M))[0]
    if down.size != 1:
        raise AssertionError(f"{path}: crosses {SURFACE_M:g} m descending "
                             f"{down.size} times (once expected)")
    i = apogee + int(down[0])
    w = (h[i] - SURFACE_M) / (h[i] - h[i + 1])
    return Reference(sim, t, lat, lon, h, v, float(lat[i] + w * (lat[i + 1] - lat[i])),
                     float(lon[i] + w * (lon[i + 1] - lon[i])),
                     float(t[i] + w * (t[i + 1] - t[i])))


def write_fixes(ref: Reference, path: Path, seed: int) -> Path:
    """The trajectory as a fixes file (docs/tracking.md, section 6), its rows before
    the crossing, with seeded noise: 5 m per local axis of the position (turned into
    latitude, longitude and height on the ellipsoid), 0.1 m/s per axis of the velocity;
    the sigmas given."""
    rng = np.random.default_rng(seed)
    a, e2 = 6378137.0, 6.69437999014e-3
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["time_s", "latitude_deg", "longitude_deg", "altitude_m", "east_mps",
                    "north_mps", "up_mps", "sigma_position_m", "sigma_velocity_mps"])
        for k in np.nonzero(ref.time_s < ref.impact_time_s)[0]:
            lat = math.radians(ref.latitude_deg[k])
            s = math.sin(lat)
            n_r = a / math.sqrt(1.0 - e2 * s * s)            # prime vertical radius
            m_r = n_r * (1.0 - e2) / (1.0 - e2 * s * s)      # meridian radius
            h = ref.altitude_m[k]
            de, dn, du = rng.normal(0.0, SIGMA_P_M, 3)
            dv = rng.normal(0.0, SIGMA_V_MPS, 3)
            w.writerow([f"{ref.time_s[k]:.3f}",
                        repr(float(ref.latitude_deg[k] + math.degrees(dn / (m_r + h)))),
                        repr(float(ref.longitude_deg[k] + math.degrees(
                            de / ((n_r + h) * math.cos(lat))))),
                        repr(float(h + du)),
                        *(repr(float(x)) for x in ref.velocity_enu_mps[k] + dv),
                        SIGMA_P_M, SIGMA_V_MPS])
    return path


def miss_en_m(lat_deg: float, lon_deg: float, ref: Reference) -> np.ndarray:
    """East/north of the true impact from a predicted one (m, the local axes at the
    prediction: the ellipse's own), by the WGS-84 geodesic (pyproj: independent of the
    project's frames). On the ellipsoid: at 3,100 m up the arc is 0.05 % longer, 3 cm of
    a 60 m miss, left out."""
    from pyproj import Geod
    az, _, d = Geod(ellps="WGS84").inv(lon_deg, lat_deg, ref.impact_longitude_deg,
                                       ref.impact_latitude_deg)
    return np.array([d * math.sin(math.radians(az)), d * math.cos(math.radians(az))])


def true_range_m(ref: Reference) -> float:
    """The true impact's range from the launcher along the ellipsoid (pyproj)."""
    from pyproj import Geod
    return float(Geod(ellps="WGS84").inv(0.0, 0.0, ref.impact_longitude_deg,
                                         ref.impact_latitude_deg)[2])


def ellipse_cov(major: float, minor: float, az_deg: float) -> np.ndarray:
    """The 2x2 east/north covariance of an ellipse's 1-sigma axes (major at az)."""
    a = math.radians(az_deg)
    u = np.array([math.sin(a), math.cos(a)])
    v = np.array([u[1], -u[0]])
    return major ** 2 * np.outer(u, u) + minor ** 2 * np.outer(v, v)
