"""Radar measurements from a CSV file: one station's track of the vehicle (issue 28).

Columns (a header row names them; ``#`` lines are comments):

* required: ``time_s`` (since lift-off; before it, negative), ``azimuth_deg``
  (clockwise from north, [-360, 360], kept in [0, 360)), ``elevation_deg`` ([-90, 90])
  and ``range_m`` (the slant range, (0, ``MAX_RANGE_M``]);
* optional: ``range_rate_mps`` (d(range)/dt, positive receding) and the 1-sigmas
  ``sigma_azimuth_deg``, ``sigma_elevation_deg``, ``sigma_range_m``,
  ``sigma_range_rate_mps`` (where not given, the station's are used: the station file
  of ``sounding track --radar STATION.yaml``, :class:`~sounding_ros.tracking.radar.
  RadarStation`).

What a damaged row does, as for the GNSS fixes (``tracking/fixes.py``; each named by
file, line and field):

* a required field that is not a number, an infinite number, a value out of range, a
  row of the wrong length, a time not after the row before, a sigma not positive:
  :class:`InputDataError` (the file cannot be trusted beyond it);
* ``nan`` (or an empty cell) in a required field: the row is dropped, the drop said (a
  station that lost track writes NaN: a gap, not damage);
* ``nan`` or an empty cell in an optional field: that value is dropped (a range rate
  without a value is not used; a sigma falls back to the station's), the drop said.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path

from sounding_ros.errors import InputDataError
from sounding_ros.tracking.csv_cells import (
    FixDrop,
    cell_error,
    checked_header,
    csv_rows,
    number,
    sigmas,
)
from sounding_ros.tracking.radar import (
    MAX_RANGE_M,
    MAX_RANGE_RATE_MPS,
    RadarMeasurement,
    RadarStation,
)

__all__ = ["RadarFile", "read_radar", "REQUIRED", "OPTIONAL"]

REQUIRED = ("time_s", "azimuth_deg", "elevation_deg", "range_m")
SIGMAS = ("sigma_azimuth_deg", "sigma_elevation_deg", "sigma_range_m",
          "sigma_range_rate_mps")
OPTIONAL = ("range_rate_mps",) + SIGMAS


@dataclass(frozen=True)
class RadarFile:
    """The measurements of one file, in time order, the station that made them (None
    when none was given), and what was dropped reading it."""

    source: str
    measurements: tuple[RadarMeasurement, ...]
    station: RadarStation | None = None
    dropped: tuple[FixDrop, ...] = ()

    def notes(self) -> tuple[str, ...]:
        return tuple(f"{self.source}: {d}" for d in self.dropped)


#: each required field's range and what a value beyond it suggests
_RANGES = {"azimuth_deg": (-360.0, 360.0, "deg (radians or mils?)"),
           "elevation_deg": (-90.0, 90.0, "deg"),
           "range_m": (0.0, MAX_RANGE_M, "m (feet or km?)")}


def _row(path: Path, line: int, names: list[str], cells: list[str],
         drops: list[FixDrop]) -> RadarMeasurement | None:
    if len(cells) != len(names):
        raise cell_error(path, line, "row", ",".join(cells),
                     f"{len(cells)} fields for the header's {len(names)}")
    v = {n: number(path, line, n, c) for n, c in zip(names, cells)}
    gaps = [n for n in REQUIRED if math.isnan(v[n])]
    if gaps:
        drops.append(FixDrop(line, ", ".join(gaps), "row", "no value (NaN or empty): the "
                             "station had no track"))
        return None
    for name, (lo, hi, why) in _RANGES.items():
        if not lo <= v[name] <= hi:
            raise cell_error(path, line, name, repr(v[name]),
                         f"must be within [{lo:g}, {hi:g}] {why}")
    if not v["range_m"] > 0.0:
        raise cell_error(path, line, "range_m", repr(v["range_m"]), "a range must be positive")
    rate = v.get("range_rate_mps", math.nan)
    if "range_rate_mps" in v and math.isnan(rate):
        drops.append(FixDrop(line, "range_rate_mps", "value", "NaN or empty: no range "
                             "rate for this measurement"))
    elif abs(rate) > MAX_RANGE_RATE_MPS:
        raise cell_error(path, line, "range_rate_mps", repr(rate),
                     f"beyond the escape speed ({MAX_RANGE_RATE_MPS:,.0f} m/s): km/h or "
                     "a garbled row?")
    sig = sigmas(path, line, v, SIGMAS, drops, "the station's uncertainty")
    return RadarMeasurement(v["time_s"], v["azimuth_deg"] % 360.0, v["elevation_deg"],
                            v["range_m"], rate, sig["sigma_azimuth_deg"],
                            sig["sigma_elevation_deg"], sig["sigma_range_m"],
                            sig["sigma_range_rate_mps"], line)


def read_radar(path: str | Path, station: RadarStation | None = None) -> RadarFile:
    """The measurements of a radar CSV file (the columns and the rules: this module's
    notes); ``station``: the station that made them (its sigmas stand in for missing
    ones)."""
    p, rows = csv_rows(path, "radar file")
    names = checked_header(p, rows, REQUIRED, OPTIONAL)
    drops: list[FixDrop] = []
    out: list[RadarMeasurement] = []
    for line, cells in rows[1:]:
        m = _row(p, line, names, cells, drops)
        if m is None:
            continue
        if out and not m.time_s > out[-1].time_s:
            raise cell_error(p, line, "time_s", repr(m.time_s),
                         f"not after the measurement before (line {out[-1].line}: "
                         f"{out[-1].time_s!r} s): the rows must be in time order")
        out.append(m)
    if not out:
        raise InputDataError(f"{p}: no usable radar measurement ({len(rows) - 1} data "
                             f"rows, {len(drops)} dropped)")
    if station is not None and not station.has_range_rate:
        # a range rate with no sigma of its own, from a station that states none
        lacking = {m.line for m in out if m.has_range_rate
                   and math.isnan(m.sigma_range_rate_mps)}
        if lacking:
            drops.append(FixDrop(min(lacking), "range_rate_mps", "value", (
                f"{len(lacking)} range rate(s) without a sigma, and the station "
                f"{station.name!r} states no sigma_range_rate_mps: not used")))
            out = [replace(m, range_rate_mps=math.nan) if m.line in lacking else m
                   for m in out]
    return RadarFile(str(p), tuple(out), station, tuple(drops))
