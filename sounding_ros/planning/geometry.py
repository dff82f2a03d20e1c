"""Plane geometry of landing points: polygons, and points on the ground as latitude
and longitude.

Polygon tests use shapely (GEOS), the well-kept planar geometry library, rather than a
ray cast of our own: it is vectorised, handles every degenerate case GEOS does, and
gives the distances to limit lines that range safety needs as well.
"""

from __future__ import annotations

import numpy as np
import shapely

from sounding_ros.env.earth import SITE_H_M, enu_to_geodetic


def section_vertices(sec, frame: str) -> tuple[tuple[float, float], ...]:
    """A config section's ``vertices``: at least 3 pairs of finite numbers, in range as
    [lat_deg, lon_deg] in the geodetic frame; each error names the vertex and its value
    (``sec``: a ``config.Section``). The safety area of the uncertainty model and the
    range file's limit lines read theirs with it."""
    import math
    raw = sec.raw("vertices")
    if not isinstance(raw, (list, tuple)) or len(raw) < 3:
        raise sec.error("vertices", "must be a list of at least 3 [a, b] pairs "
                        "([lat_deg, lon_deg], or [east_m, north_m] with frame: enu)", raw)
    verts = []
    for i, p in enumerate(raw):
        key = f"vertices[{i}]"
        if (not isinstance(p, (list, tuple)) or len(p) != 2 or any(
                isinstance(x, bool) or not isinstance(x, (int, float))
                or not math.isfinite(x) for x in p)):
            raise sec.error(key, "must be a pair of finite numbers", p)
        a, b = float(p[0]), float(p[1])
        if frame == "geodetic" and not (-90.0 <= a <= 90.0 and -180.0 <= b <= 180.0):
            raise sec.error(key, "must be [lat_deg in [-90, 90], lon_deg in [-180, 180]]", p)
        verts.append((a, b))
    return tuple(verts)


def polygon_problem(vertices) -> str | None:
    """Why ``vertices`` (x, y pairs, closed implicitly) do not make a simple polygon with
    an area, or None when they do."""
    v = np.asarray(vertices, dtype=float)
    if v.ndim != 2 or v.shape[1] != 2 or v.shape[0] < 3:
        return "the polygon needs at least 3 (x, y) vertices"
    if not np.all(np.isfinite(v)):
        return "the polygon's vertices must be finite numbers"
    polygon = shapely.Polygon(v)
    if not polygon.is_valid:
        return f"the polygon is not simple ({shapely.is_valid_reason(polygon)})"
    if polygon.area <= 0.0:
        return "the polygon has no area"
    return None


def points_in_polygon(x, y, vertices) -> np.ndarray:
    """Whether each point (x, y) lies inside the polygon of (x, y) ``vertices`` (closed
    implicitly; a point on the boundary counts as inside); a boolean array of the
    points' shape. The polygon must be simple: a self-intersecting one is refused."""
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    problem = polygon_problem(vertices)
    if problem:
        raise ValueError(problem)
    polygon = shapely.Polygon(np.asarray(vertices, dtype=float))
    shapely.prepare(polygon)
    return np.asarray(shapely.intersects_xy(polygon, *np.broadcast_arrays(x, y)),
                      dtype=bool)


def ground_geodetic(sf: np.ndarray, e, n, ground_m: float, up=None):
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
