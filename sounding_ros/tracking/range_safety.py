"""Range safety: the range's impact limit lines, and where an IIP stands against them
(docs/tracking.md, section 8).

The range file (``config/range.yaml``) belongs to the range: its **safety area** (the
impact limit lines: the IIP must stay inside) and, optionally, **destruct lines** (inner
polygons: an IIP crossing one is where a range would act, so that the debris still falls
inside the limit lines), each a polygon of ``[lat_deg, lon_deg]`` vertices (WGS-84), or
of ``[east_m, north_m]`` in the launcher's ENU plane with ``frame: enu``; and the alarm's
lead time. A polygon must be simple (a self-intersecting one is refused, with shapely's
reason) and have an area; errors name the file, the field and the value.

The status of an IIP (:func:`range_status`), for each polygon and over all of them:

* **inside or outside**: a geodetic polygon's edges are straight in (lon, lat), as
  GeoJSON draws them and as ``planning.dispersion.SafetyArea`` tests them; a point on an
  edge counts as inside;
* **the distance to the nearest limit line** (m): in the local ENU tangent plane at the
  IIP (not geodesic): the polygon's edges, densified to ``DENSIFY_DEG`` in (lon, lat),
  are taken there by the exact geodetic -> ENU conversion and the planar distance taken
  with shapely. The plane's error against the geodesic distance is third order in d/R
  (the orthographic projection shortens a distance d by ~d^3 / (6 R^2): 4 mm at 10 km,
  4 m at 100 km), and the densified chord's is under 3 cm (a parallel's curvature in the
  plane is tan(lat)/R: the sagitta of a 0.01 deg chord is 1e-5 m at the equator, 0.02 m at
  40 deg); an ENU polygon is measured in the launcher's plane, with the IIP's site-ENU
  east/north;
* **the time to crossing** (s): the IIP moved on in a straight line at its present
  ground velocity (east/north, m/s, local axes at the IIP), the time until it first
  meets a limit line: the first crossing of the ray with the polygon's boundary from
  inside, divided by the speed; ``inf`` when the ray meets none (it stands still).
  Outside a polygon the time is 0: it has crossed (coming back in is not a crossing).
  The ray, not the closing speed on the nearest line: an IIP running along a near edge
  towards a farther one is on its way out, which the nearest line's rate would not say.

The alarm (:attr:`RangeSafety.alarm`): the IIP outside any polygon, or crossing one within
the range file's ``alarm_lead_time_s``. It is an alarm to a person, not an action.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum
from pathlib import Path

import numpy as np
import shapely

from sounding_ros.config import ConfigError, Section, load_yaml
from sounding_ros.env.earth import SITE_H_M, geodetic_to_enu, site_frame
from sounding_ros.env.environment import Environment
from sounding_ros.planning.geometry import ground_geodetic, polygon_problem, section_vertices

__all__ = ["LimitArea", "RangeFile", "load_range", "LimitStatus", "RangeSafety",
           "SafetyStatus", "range_status", "DENSIFY_DEG", "KINDS",
           "DEFAULT_ALARM_LEAD_TIME_S"]

#: a geodetic edge is followed in steps of at most this in (lon, lat) (deg): 1.1 km, whose
#: chord is within 3 cm of the edge in the local plane (module docstring)
DENSIFY_DEG = 0.01
#: the alarm's lead time when the range file gives none (s; assumed: a range safety
#: officer's decision and a command's latency, a few seconds, with a factor of two)
DEFAULT_ALARM_LEAD_TIME_S = 10.0
KINDS = ("safety_area", "destruct_line")
FRAMES = ("geodetic", "enu")


@dataclass(frozen=True)
class LimitArea:
    """One polygon of the range file: its name, kind (``safety_area`` or
    ``destruct_line``), frame (``geodetic``: ``(lat_deg, lon_deg)`` vertices;
    ``enu``: ``(east_m, north_m)`` in the launcher's plane) and vertices (closed
    implicitly)."""

    name: str
    kind: str
    frame: str
    vertices: tuple[tuple[float, float], ...]

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"{self.name}: kind = {self.kind!r}: one of {KINDS}")
        if self.frame not in FRAMES:
            raise ValueError(f"{self.name}: frame = {self.frame!r}: one of {FRAMES}")
        v = [tuple(float(x) for x in p) for p in self.vertices]
        if len(v) > 3 and v[0] == v[-1]:
            v = v[:-1]
        problem = polygon_problem(self.xy(v))
        if problem:
            raise ValueError(f"{self.name}: {problem}")
        object.__setattr__(self, "vertices", tuple((a, b) for a, b in v))

    def xy(self, vertices=None) -> list[tuple[float, float]]:
        """The vertices in the plane they are tested in: (lon, lat) or (east, north)."""
        v = self.vertices if vertices is None else vertices
        return [(b, a) if self.frame == "geodetic" else (a, b) for a, b in v]

    def lonlat(self, env: Environment) -> list[tuple[float, float]]:
        """The vertices as (lon_deg, lat_deg) (an ENU polygon's on the ground)."""
        if self.frame == "geodetic":
            return self.xy()
        e = np.array([p[0] for p in self.vertices])
        n = np.array([p[1] for p in self.vertices])
        lat, lon = ground_geodetic(env.site_frame(), e, n, env.site.altitude_m)
        return list(zip(lon.tolist(), lat.tolist()))


@dataclass(frozen=True)
class RangeFile:
    """A range's limit lines: the safety area, the destruct lines, the alarm's lead."""

    source: str
    name: str
    safety_area: LimitArea
    destruct_lines: tuple[LimitArea, ...] = ()
    alarm_lead_time_s: float = DEFAULT_ALARM_LEAD_TIME_S

    @property
    def areas(self) -> tuple[LimitArea, ...]:
        return (self.safety_area, *self.destruct_lines)


def _area(sec: Section, kind: str, default_name: str) -> LimitArea:
    name = sec.str("name", default_name)
    frame = sec.str("frame", "geodetic", choices=FRAMES)
    verts = section_vertices(sec, frame)
    sec.finish()
    try:
        return LimitArea(name, kind, frame, verts)
    except ValueError as exc:
        raise sec.error("vertices", str(exc), [list(v) for v in verts]) from None


def load_range(path: str | Path) -> RangeFile:
    """Read a range file (``config/range.yaml``'s form); ConfigError names the file,
    the field and the value."""
    sec = load_yaml(path)
    name = sec.str("name", Path(path).stem)
    area = _area(sec.section("safety_area"), "safety_area", "safety area")
    lines = []
    raw = sec.raw("destruct_lines", [])
    if not isinstance(raw, list):
        raise sec.error("destruct_lines", "must be a list of polygons", raw)
    for i, sub in enumerate(sec.sections("destruct_lines", [])):
        lines.append(_area(sub, "destruct_line", f"destruct line {i + 1}"))
    lead = sec.float("alarm_lead_time_s", DEFAULT_ALARM_LEAD_TIME_S, min=0.0)
    sec.finish()
    names = [a.name for a in (area, *lines)]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise ConfigError(f"polygon names must differ: {dup} used twice", source=str(path),
                          field="destruct_lines", value=dup[0])
    return RangeFile(str(path), name, area, tuple(lines), lead)


# -- the status of an IIP -------------------------------------------------------------------

class SafetyStatus(str, Enum):
    """Where the IIP stands."""

    INSIDE = "inside"            # inside every polygon
    OUTSIDE = "outside"          # outside one or more
    NO_IIP = "no_iip"            # no IIP to judge (said in reason)

    def __str__(self) -> str:
        return self.value


@dataclass(frozen=True)
class LimitStatus:
    """The IIP against one polygon."""

    name: str
    kind: str
    inside: bool
    distance_m: float              # to the polygon's boundary, >= 0 either side
    time_to_crossing_s: float      # inf: its straight path meets no limit; 0: outside


@dataclass(frozen=True)
class RangeSafety:
    """The IIP against the range: overall and per polygon; ``alarm`` with its reason."""

    status: SafetyStatus
    reason: str
    limits: tuple[LimitStatus, ...] = ()
    alarm_lead_time_s: float = DEFAULT_ALARM_LEAD_TIME_S

    @property
    def inside(self) -> bool:
        return self.status is SafetyStatus.INSIDE

    @property
    def nearest(self) -> LimitStatus | None:
        return min(self.limits, key=lambda s: s.distance_m) if self.limits else None

    @property
    def distance_m(self) -> float:
        n = self.nearest
        return math.nan if n is None else n.distance_m

    @property
    def time_to_crossing_s(self) -> float:
        """The first crossing of any limit line (0 when outside one; NaN: no IIP)."""
        if not self.limits:
            return math.nan
        return min(s.time_to_crossing_s for s in self.limits)

    @property
    def alarm(self) -> bool:
        return self.status is not SafetyStatus.INSIDE or \
            self.time_to_crossing_s <= self.alarm_lead_time_s

    def alarm_reason(self) -> str:
        if self.status is SafetyStatus.NO_IIP:
            return f"no IIP to judge: {self.reason}"
        out = [s.name for s in self.limits if not s.inside]
        if out:
            return "the IIP is outside " + ", ".join(out)
        t = self.time_to_crossing_s
        if t <= self.alarm_lead_time_s:
            first = min(self.limits, key=lambda s: s.time_to_crossing_s)
            return (f"the IIP will cross {first.name} in {t:.1f} s at its present ground "
                    f"velocity (alarm lead {self.alarm_lead_time_s:g} s)")
        return ""


class RangeGeometry:
    """A range file's polygons prepared for :func:`range_status` (shapely polygons in
    their test plane; the geodetic ones' densified rings)."""

    def __init__(self, rng: RangeFile, env: Environment) -> None:
        self.range, self.env = rng, env
        self._tests = []
        for a in rng.areas:
            poly = shapely.Polygon(a.xy())
            shapely.prepare(poly)
            ring = None
            if a.frame == "geodetic":
                dense = shapely.segmentize(poly.exterior, DENSIFY_DEG)
                ring = np.asarray(dense.coords)       # (lon, lat), closed
            self._tests.append((a, poly, ring))

    def status(self, lat_deg: float, lon_deg: float, east_m: float, north_m: float,
               ground_velocity_en_mps: tuple[float, float]) -> RangeSafety:
        return range_status(self, lat_deg, lon_deg, east_m, north_m, ground_velocity_en_mps)


def _ray_time(poly_xy: shapely.Polygon, x: float, y: float, ve: float, vn: float) -> float:
    """The time (s) for the point (x, y) moving at (ve, vn) to reach the boundary of the
    polygon it is inside (its plane's coordinates, m)."""
    speed = math.hypot(ve, vn)
    if speed <= 0.0 or not math.isfinite(speed):
        return math.inf
    minx, miny, maxx, maxy = poly_xy.bounds
    reach = 2.0 * math.hypot(maxx - minx, maxy - miny) + math.hypot(x - minx, y - miny)
    ray = shapely.LineString([(x, y), (x + ve / speed * reach, y + vn / speed * reach)])
    hit = shapely.intersection(ray, poly_xy.exterior)
    if hit.is_empty:
        return math.inf
    pts = shapely.get_coordinates(hit)
    d = np.hypot(pts[:, 0] - x, pts[:, 1] - y)
    return float(d.min()) / speed


def range_status(geometry: RangeGeometry | tuple[RangeFile, Environment], lat_deg: float,
                 lon_deg: float, east_m: float, north_m: float,
                 ground_velocity_en_mps: tuple[float, float]) -> RangeSafety:
    """The IIP at ``lat_deg, lon_deg`` (site-ENU ``east_m, north_m``: an ENU polygon's
    coordinates), moving at ``ground_velocity_en_mps`` (east, north in the local axes at
    the IIP), against every polygon of the range (module docstring: the methods)."""
    geo = geometry if isinstance(geometry, RangeGeometry) else RangeGeometry(*geometry)
    lead = geo.range.alarm_lead_time_s
    ve, vn = (float(c) for c in ground_velocity_en_mps)
    vals = (lat_deg, lon_deg, east_m, north_m)
    if not all(math.isfinite(v) for v in vals):
        return RangeSafety(SafetyStatus.NO_IIP, f"the IIP is not a finite point {vals}",
                           (), lead)
    if not (math.isfinite(ve) and math.isfinite(vn)):
        ve = vn = 0.0
    out = []
    local = None
    for a, poly, ring in geo._tests:
        if ring is not None:
            inside = bool(shapely.intersects_xy(poly, lon_deg, lat_deg))
            if local is None:
                local = site_frame(lat_deg, lon_deg, float(geo.env.site.altitude_m))
            e, n, _ = geodetic_to_enu(local, ring[:, 1], ring[:, 0], float(local[SITE_H_M]))
            plane = shapely.Polygon(np.column_stack([e, n]))
            x, y = 0.0, 0.0
        else:
            inside = bool(shapely.intersects_xy(poly, east_m, north_m))
            plane, x, y = poly, east_m, north_m
        dist = float(shapely.distance(plane.exterior, shapely.Point(x, y)))
        t = _ray_time(plane, x, y, ve, vn) if inside else 0.0
        out.append(LimitStatus(a.name, a.kind, inside, dist, t))
    outside = [s.name for s in out if not s.inside]
    status = SafetyStatus.OUTSIDE if outside else SafetyStatus.INSIDE
    reason = ("outside " + ", ".join(outside)) if outside else ""
    return RangeSafety(status, reason, tuple(out), lead)
