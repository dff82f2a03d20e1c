"""GNSS fixes from a CSV file: what a tracker reads on launch day.

Columns (a header row names them; ``#`` lines are comments):

* required: ``time_s`` (since lift-off; before it, negative: on the pad),
  ``latitude_deg``, ``longitude_deg`` (WGS-84) and ``altitude_m`` (above mean sea level,
  taken as the ellipsoidal height as everywhere in the project: the geoid undulation,
  tens of metres, is neglected, docs/architecture.md);
* optional: ``east_mps``, ``north_mps``, ``up_mps`` (the velocity in the local axes at
  the receiver, all three or none) and ``sigma_position_m``, ``sigma_velocity_mps``
  (the receiver's 1-sigma per axis).

What a damaged row does (each named by file, line and field):

* a required field that is not a number, an infinite number, a value out of range, a
  row of the wrong length, a time not after the row before: :class:`InputDataError`
  (the file cannot be trusted beyond it);
* ``nan`` (or an empty cell) in a required field: the row is dropped, the drop said
  (a receiver without a fix writes NaN: a gap, not damage);
* ``nan`` or an empty cell in an optional field: that value is dropped (a velocity with
  one component missing loses all three), the drop said; the fix is kept.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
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

__all__ = ["GnssFix", "FixDrop", "FixFile", "read_fixes", "REQUIRED", "OPTIONAL"]

REQUIRED = ("time_s", "latitude_deg", "longitude_deg", "altitude_m")
VELOCITY = ("east_mps", "north_mps", "up_mps")
SIGMAS = ("sigma_position_m", "sigma_velocity_mps")
OPTIONAL = VELOCITY + SIGMAS
#: the heights a fix may have (m): below the Dead Sea shore (-430 m) with room, up to
#: 5,000 km (a sounding rocket's apogee stays under 1,500 km); beyond either it is a
#: unit slip (feet, km) or a receiver's garbage
ALTITUDE_RANGE_M = (-1000.0, 5.0e6)
#: speeds a fix may have, m/s: under the Earth's escape speed (11.2 km/s)
MAX_SPEED_MPS = 11_200.0


@dataclass(frozen=True)
class GnssFix:
    """One fix; ``velocity_enu_mps`` None when the row gave none; the sigmas NaN when
    not given. ``line`` is the fix's line in its file (1: the header)."""

    time_s: float
    latitude_deg: float
    longitude_deg: float
    altitude_m: float
    velocity_enu_mps: tuple[float, float, float] | None = None
    sigma_position_m: float = math.nan
    sigma_velocity_mps: float = math.nan
    line: int = 0


@dataclass(frozen=True)
class FixFile:
    """The fixes of one file, in time order, and what was dropped reading it."""

    source: str
    fixes: tuple[GnssFix, ...]
    dropped: tuple[FixDrop, ...] = ()

    def notes(self) -> tuple[str, ...]:
        return tuple(f"{self.source}: {d}" for d in self.dropped)


def _check_range(path: Path, line: int, field: str, v: float, lo: float, hi: float,
                 why: str) -> None:
    if not lo <= v <= hi:
        raise cell_error(path, line, field, repr(v), f"must be within [{lo:g}, {hi:g}] {why}")


def _header(path: Path, rows: list[tuple[int, list[str]]]) -> list[str]:
    names = checked_header(path, rows, REQUIRED, OPTIONAL)
    vel = [n for n in VELOCITY if n in names]
    if vel and len(vel) != 3:
        raise InputDataError(f"{path}: line {rows[0][0]}: velocity columns {vel}: all "
                             f"three of {list(VELOCITY)} or none")
    return names


def _row(path: Path, line: int, names: list[str], cells: list[str],
         drops: list[FixDrop]) -> GnssFix | None:
    if len(cells) != len(names):
        raise cell_error(path, line, "row", ",".join(cells),
                     f"{len(cells)} fields for the header's {len(names)}")
    v = {n: number(path, line, n, c) for n, c in zip(names, cells)}
    gaps = [n for n in REQUIRED if math.isnan(v[n])]
    if gaps:
        drops.append(FixDrop(line, ", ".join(gaps), "row", "no value (NaN or empty): a "
                             "receiver without a fix"))
        return None
    _check_range(path, line, "latitude_deg", v["latitude_deg"], -90.0, 90.0, "deg")
    _check_range(path, line, "longitude_deg", v["longitude_deg"], -180.0, 360.0, "deg")
    _check_range(path, line, "altitude_m", v["altitude_m"], *ALTITUDE_RANGE_M,
                 "m (feet or km?)")
    velocity = None
    if "east_mps" in v:
        comps = tuple(v[n] for n in VELOCITY)
        if any(math.isnan(c) for c in comps):
            drops.append(FixDrop(line, "east_mps, north_mps, up_mps", "value",
                                 "a velocity component is NaN or empty: the velocity of "
                                 "this fix is not used"))
        else:
            speed = math.sqrt(sum(c * c for c in comps))
            if speed > MAX_SPEED_MPS:
                raise cell_error(path, line, "east_mps, north_mps, up_mps", repr(comps),
                             f"a speed of {speed:,.0f} m/s is beyond the escape speed "
                             f"({MAX_SPEED_MPS:,.0f} m/s): km/h or a garbled row?")
            velocity = (comps[0], comps[1], comps[2])
    sig = sigmas(path, line, v, SIGMAS, drops, "the default uncertainty")
    lon = v["longitude_deg"]
    return GnssFix(v["time_s"], v["latitude_deg"], lon - 360.0 if lon > 180.0 else lon,
                   v["altitude_m"], velocity, sig["sigma_position_m"],
                   sig["sigma_velocity_mps"], line)


def read_fixes(path: str | Path) -> FixFile:
    """The fixes of a CSV file (the columns and the rules: this module's notes)."""
    p, rows = csv_rows(path, "fixes file")
    names = _header(p, rows)
    drops: list[FixDrop] = []
    fixes: list[GnssFix] = []
    for line, cells in rows[1:]:
        fix = _row(p, line, names, cells, drops)
        if fix is None:
            continue
        if fixes and not fix.time_s > fixes[-1].time_s:
            raise cell_error(p, line, "time_s", repr(fix.time_s),
                         f"not after the fix before (line {fixes[-1].line}: "
                         f"{fixes[-1].time_s!r} s): the fixes must be in time order")
        fixes.append(fix)
    if not fixes:
        raise InputDataError(f"{p}: no usable fix ({len(rows) - 1} data rows, "
                             f"{len(drops)} dropped)")
    return FixFile(str(p), tuple(fixes), tuple(drops))
