"""Plane geometry of landing points: polygons, and points on the ground as latitude and longitude."""

from __future__ import annotations

import numpy as np
from sounding_ros.env.earth import SITE_H_M, enu_to_geodetic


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
