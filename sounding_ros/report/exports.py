"""Exports of a dispersion run: GeoJSON, KML 2.2 and a CSV of the samples.

Standard library only (``json``, ``xml.etree``, ``csv``). Coordinates are WGS-84
longitude/latitude in degrees (GeoJSON order: lon, lat; KML: ``lon,lat,alt``). The
ellipses are drawn on the ground: each vertex of the k-sigma ellipse in the launcher's
ENU plane is mapped to the point of the ground (the ellipsoidal height of the launcher,
or ``FlightOptions.ground_altitude_m``) with those east/north coordinates.

Content (GeoJSON features / KML placemarks, each with ``kind`` and ``body`` properties):

* ``sample``: one point per successful sample and body (``index`` = sample number);
* ``mean``: the mean landing point of each body; ``nominal``: the unperturbed mission's;
* ``ellipse``: the 1/2/3-sigma ellipses of each body as polygons (``sigma``,
  ``probability``, semi-axes, angle);
* ``safety_area``: the range-safety polygon, when the model has one.

The CSV has one row per sample: its index, status, failure kind and reason, every drawn
input (the names of ``dispersion.PARAMETERS``), the wind perturbation's RMS per
component, and every output (``dispersion.OUTPUTS``); empty cells where not reached.
"""

from __future__ import annotations

import csv
import json
import math
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from sounding_ros.files import atomic_output, write_text_atomic
from sounding_ros.planning.dispersion import (BODIES, OUTPUTS, SIGMAS, DispersionResult,
                                              ellipse_points)
from sounding_ros.planning.geometry import _ground_geodetic

__all__ = ["to_geojson", "write_geojson", "to_kml", "write_kml", "write_csv",
           "write_exports", "KML_NS"]

KML_NS = "http://www.opengis.net/kml/2.2"
_COLOURS = {"sonde": "ff2f8fff", "motor": "ff3030e0"}     # KML aabbggrr
_ELLIPSE_ALPHA = {1.0: "c0", 2.0: "90", 3.0: "60"}


def _ring_lonlat(res: DispersionResult, pts: np.ndarray) -> list[list[float]]:
    lat, lon = _ground_geodetic(res.site_frame(), pts[:, 0], pts[:, 1],
                                res.ground_altitude_m)
    ring = [[float(a), float(b)] for a, b in zip(lon, lat)]
    if ring and ring[0] != ring[-1]:
        ring.append(list(ring[0]))
    return ring


def _signed_area(ring) -> float:
    return 0.5 * sum(x0 * y1 - x1 * y0 for (x0, y0), (x1, y1) in zip(ring, ring[1:]))


def _ellipses(res: DispersionResult, body: str):
    """(sigma, ellipse dict, lon/lat ring) of a body's ellipses."""
    st = res.statistics()[body]
    if st["count"] < 2:
        return []
    mean = [st["mean_east_m"], st["mean_north_m"]]
    out = []
    for k, e in zip(SIGMAS, st["ellipses"]):
        pts = ellipse_points(mean, st["covariance_m2"], k)
        if len(pts):
            out.append((k, e, _ring_lonlat(res, pts)))
    return out


def _safety_ring(res: DispersionResult) -> list[list[float]] | None:
    area = res.model.safety_area
    if area is None:
        return None
    ring = [[float(lon), float(lat)] for lon, lat in area.lonlat(res.site)]
    ring.append(list(ring[0]))
    if _signed_area(ring) < 0.0:        # RFC 7946: exterior rings counter-clockwise
        ring.reverse()
    return ring


def _num(v):
    if v is None:
        return None
    f = float(v)
    return f if math.isfinite(f) else None


# -- GeoJSON --------------------------------------------------------------------------

def to_geojson(res: DispersionResult) -> dict:
    """A GeoJSON FeatureCollection (RFC 7946) of the run."""
    feats = []
    ok = np.flatnonzero(res.ok)
    for body in BODIES:
        lat = res.outputs[f"{body}_lat_deg"]
        lon = res.outputs[f"{body}_lon_deg"]
        for i in ok:
            feats.append({"type": "Feature",
                          "geometry": {"type": "Point",
                                       "coordinates": [float(lon[i]), float(lat[i])]},
                          "properties": {"kind": "sample", "body": body, "index": int(i),
                                         "east_m": float(res.outputs[f"{body}_east_m"][i]),
                                         "north_m": float(
                                             res.outputs[f"{body}_north_m"][i])}})
    stats = res.statistics()
    for body in BODIES:
        st = stats[body]
        if st["count"]:
            feats.append({"type": "Feature",
                          "geometry": {"type": "Point", "coordinates": [
                              st["mean_lon_deg"], st["mean_lat_deg"]]},
                          "properties": {"kind": "mean", "body": body,
                                         "east_m": st["mean_east_m"],
                                         "north_m": st["mean_north_m"],
                                         "samples": st["count"],
                                         "cep50_m": _num(st["cep50_m"]),
                                         "cep90_m": _num(st["cep90_m"])}})
        nom = res.nominal.get(f"{body}_landing") or {}
        if nom.get("lat_deg") is not None:
            feats.append({"type": "Feature",
                          "geometry": {"type": "Point",
                                       "coordinates": [nom["lon_deg"], nom["lat_deg"]]},
                          "properties": {"kind": "nominal", "body": body,
                                         "east_m": nom["east_m"], "north_m": nom["north_m"]}})
        for k, e, ring in _ellipses(res, body):
            feats.append({"type": "Feature",
                          "geometry": {"type": "Polygon", "coordinates": [ring]},
                          "properties": {"kind": "ellipse", "body": body, "sigma": k,
                                         "probability": e["probability"],
                                         "semi_major_m": e["semi_major_m"],
                                         "semi_minor_m": e["semi_minor_m"],
                                         "azimuth_deg": e["azimuth_deg"]}})
    ring = _safety_ring(res)
    if ring is not None:
        area = res.model.safety_area
        feats.append({"type": "Feature",
                      "geometry": {"type": "Polygon", "coordinates": [ring]},
                      "properties": {"kind": "safety_area", "name": area.name,
                                     "frame": area.frame,
                                     "probability_outside": {
                                         b: _num(stats[b]["probability_outside_safety_area"])
                                         for b in BODIES}}})
    return {"type": "FeatureCollection",
            "properties": {"seed": res.seed, "samples": res.samples,
                           "successful_samples": int(ok.size),
                           "failed_samples": res.failed, "cancelled": res.cancelled,
                           "descent_model": res.descent_model,
                           "site": {"lat_deg": res.site.latitude_deg,
                                    "lon_deg": res.site.longitude_deg,
                                    "altitude_m": res.site.altitude_m}},
            "features": feats}


def write_geojson(res: DispersionResult, path: str | Path) -> Path:
    path = Path(path)
    write_text_atomic(path, json.dumps(to_geojson(res)) + "\n")
    return path


# -- KML --------------------------------------------------------------------------------

def _sub(parent, tag: str, text: str | None = None, **attrib) -> ET.Element:
    el = ET.SubElement(parent, f"{{{KML_NS}}}{tag}", attrib)
    if text is not None:
        el.text = text
    return el


def _coords(ring) -> str:
    return " ".join(f"{lon:.9f},{lat:.9f},0" for lon, lat in ring)


def _style(doc, sid: str, icon_colour: str | None = None, line: str | None = None,
           poly: str | None = None, scale: float = 0.6) -> None:
    st = _sub(doc, "Style", id=sid)
    if icon_colour:
        ic = _sub(st, "IconStyle")
        _sub(ic, "color", icon_colour)
        _sub(ic, "scale", f"{scale:g}")
        icon = _sub(ic, "Icon")
        _sub(icon, "href", "http://maps.google.com/mapfiles/kml/shapes/shaded_dot.png")
        ls = _sub(st, "LabelStyle")
        _sub(ls, "scale", "0")
    if line:
        ls = _sub(st, "LineStyle")
        _sub(ls, "color", line)
        _sub(ls, "width", "2")
    if poly is not None:
        ps = _sub(st, "PolyStyle")
        _sub(ps, "color", poly)
        _sub(ps, "fill", "0" if poly == "00000000" else "1")


def _data(pm, values: dict) -> None:
    ext = _sub(pm, "ExtendedData")
    for k, v in values.items():
        d = _sub(ext, "Data", name=str(k))
        _sub(d, "value", "" if v is None else str(v))


def _point(folder, name: str, style: str, lon: float, lat: float, data: dict) -> None:
    pm = _sub(folder, "Placemark")
    _sub(pm, "name", name)
    _sub(pm, "styleUrl", f"#{style}")
    _data(pm, data)
    pt = _sub(pm, "Point")
    _sub(pt, "coordinates", f"{lon:.9f},{lat:.9f},0")


def _polygon(folder, name: str, style: str, ring, data: dict) -> None:
    pm = _sub(folder, "Placemark")
    _sub(pm, "name", name)
    _sub(pm, "styleUrl", f"#{style}")
    _data(pm, data)
    poly = _sub(pm, "Polygon")
    _sub(poly, "tessellate", "1")
    ob = _sub(poly, "outerBoundaryIs")
    lr = _sub(ob, "LinearRing")
    _sub(lr, "coordinates", _coords(ring))


def to_kml(res: DispersionResult) -> ET.ElementTree:
    """A KML 2.2 document of the run (the same content as :func:`to_geojson`)."""
    ET.register_namespace("", KML_NS)
    root = ET.Element(f"{{{KML_NS}}}kml")
    doc = _sub(root, "Document")
    _sub(doc, "name", f"landing dispersion, seed {res.seed}, {int(res.ok.sum())} samples")
    _sub(doc, "description",
         f"{res.samples} samples ({res.failed} failed{', cancelled' if res.cancelled else ''})"
         f", descent model {res.descent_model}, site {res.site.latitude_deg:.5f}, "
         f"{res.site.longitude_deg:.5f}, wind {res.wind_provenance}")
    for body in BODIES:
        c = _COLOURS[body]
        _style(doc, f"{body}_sample", icon_colour=c, scale=0.5)
        _style(doc, f"{body}_mean", icon_colour=c, scale=1.2)
        _style(doc, f"{body}_nominal", icon_colour="ffffffff", scale=1.0)
        for k in SIGMAS:
            _style(doc, f"{body}_ellipse_{k:g}", line=_ELLIPSE_ALPHA[k] + c[2:],
                   poly="00000000")
    _style(doc, "safety_area", line="ff00ff00", poly="2000ff00")
    stats = res.statistics()
    ok = np.flatnonzero(res.ok)
    for body in BODIES:
        folder = _sub(doc, "Folder")
        _sub(folder, "name", f"{body}: landing points")
        lat = res.outputs[f"{body}_lat_deg"]
        lon = res.outputs[f"{body}_lon_deg"]
        for i in ok:
            _point(folder, f"{body} {i}", f"{body}_sample", float(lon[i]), float(lat[i]),
                   {"kind": "sample", "body": body, "index": int(i)})
        st = stats[body]
        f2 = _sub(doc, "Folder")
        _sub(f2, "name", f"{body}: mean, nominal and ellipses")
        if st["count"]:
            _point(f2, f"{body} mean", f"{body}_mean", st["mean_lon_deg"], st["mean_lat_deg"],
                   {"kind": "mean", "body": body, "samples": st["count"],
                    "cep50_m": _num(st["cep50_m"]), "cep90_m": _num(st["cep90_m"])})
        nom = res.nominal.get(f"{body}_landing") or {}
        if nom.get("lat_deg") is not None:
            _point(f2, f"{body} nominal", f"{body}_nominal", nom["lon_deg"], nom["lat_deg"],
                   {"kind": "nominal", "body": body})
        for k, e, ring in _ellipses(res, body):
            _polygon(f2, f"{body} {k:g}-sigma ellipse ({100 * e['probability']:.1f} %)",
                     f"{body}_ellipse_{k:g}", ring,
                     {"kind": "ellipse", "body": body, "sigma": k,
                      "probability": e["probability"], "semi_major_m": e["semi_major_m"],
                      "semi_minor_m": e["semi_minor_m"], "azimuth_deg": e["azimuth_deg"]})
    ring = _safety_ring(res)
    if ring is not None:
        f3 = _sub(doc, "Folder")
        _sub(f3, "name", "range safety")
        _polygon(f3, res.model.safety_area.name, "safety_area", ring,
                 {"kind": "safety_area", **{f"probability_outside_{b}": _num(
                     stats[b]["probability_outside_safety_area"]) for b in BODIES}})
    tree = ET.ElementTree(root)
    ET.indent(tree, space=" ")
    return tree


def write_kml(res: DispersionResult, path: str | Path) -> Path:
    path = Path(path)
    with atomic_output(path, "wb") as fh:
        to_kml(res).write(fh, encoding="UTF-8", xml_declaration=True)
    return path


# -- CSV ----------------------------------------------------------------------------------

def _cell(v) -> str:
    if isinstance(v, (float, np.floating)):
        return repr(float(v)) if math.isfinite(v) else ""
    return str(v)


def write_csv(res: DispersionResult, path: str | Path) -> Path:
    """One row per sample: status, failure, drawn inputs, wind RMS, outputs."""
    path = Path(path)
    inputs = list(res.inputs)
    de = res.wind_perturbation_east_mps
    dn = res.wind_perturbation_north_mps
    rms_e = np.sqrt(np.mean(de * de, axis=1)) if de.size else np.zeros(res.samples)
    rms_n = np.sqrt(np.mean(dn * dn, axis=1)) if dn.size else np.zeros(res.samples)
    with atomic_output(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["index", "status", "failure_kind", "failure_reason", *inputs,
                    "wind.perturbation_rms_east_mps", "wind.perturbation_rms_north_mps",
                    *OUTPUTS])
        for i in range(res.samples):
            w.writerow([i, res.status[i], res.failure_kind[i], res.failure_reason[i],
                        *(_cell(res.inputs[k][i]) for k in inputs),
                        _cell(rms_e[i]), _cell(rms_n[i]),
                        *(_cell(res.outputs[k][i]) for k in OUTPUTS)])
    return path


def write_exports(res: DispersionResult, *, geojson=None, kml=None, csv_path=None) -> list:
    """Write whichever of the three is given; the paths written."""
    out = []
    if geojson:
        out.append(write_geojson(res, geojson))
    if kml:
        out.append(write_kml(res, kml))
    if csv_path:
        out.append(write_csv(res, csv_path))
    return out
