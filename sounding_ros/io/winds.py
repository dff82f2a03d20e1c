"""Wind profiles: validated layers of wind over a launch site.

Conventions (the same as ``msg/WindLayer.msg``):

* altitudes are geometric heights above mean sea level, m;
* wind components are the velocity of the air, the direction it blows *towards*, in the
  site's local ENU frame: a westerly (a wind from the west) has ``east_mps > 0``;
* optional quantities (vertical wind, temperature, pressure, density) are NaN when
  unknown.

Interpolation rule: linear in altitude between layers; below the lowest layer the
lowest layer's wind holds down to the ground, above the top layer the top layer's wind
holds (a measured profile is extended at constant wind, never extrapolated linearly).
"""

from __future__ import annotations

import csv
import math
from datetime import datetime, timezone
from pathlib import Path


from sounding_ros.config import ConfigError, Section, load_yaml
from sounding_ros.paths import config_dir
from sounding_ros.env.site import LaunchSite
from sounding_ros.env.wind import SOURCES, WindError, WindProfile

__all__ = [
    "LaunchSite", "WindProfile", "WindError", "load_wind", "builtin_wind_names",
    "resolve_wind_path",
    "WINDS_DIR", "SOURCES", "MAX_HORIZONTAL_WIND_MPS", "MAX_VERTICAL_WIND_MPS",
]

#: Folder of the shipped profiles; ``load_wind("calm")`` finds ``calm*.yaml`` there.
WINDS_DIR = config_dir() / "winds"


# -- files ---------------------------------------------------------------------------

def builtin_wind_names() -> list[str]:
    return sorted(p.stem for p in WINDS_DIR.glob("*.yaml"))


def resolve_wind_path(name_or_path: str | Path) -> Path:
    p = Path(name_or_path).expanduser()
    if p.exists():
        return p
    if isinstance(name_or_path, str) and "/" not in name_or_path:
        matches = sorted(WINDS_DIR.glob(f"{name_or_path}*.yaml")) + \
            sorted(WINDS_DIR.glob(f"{name_or_path}*.csv"))
        if matches:
            return matches[0]
    raise WindError(f"{name_or_path}: no such file, nor a built-in wind "
                    f"(built-in: {', '.join(builtin_wind_names()) or 'none'})")


def _parse_stamp(sec: Section, key: str) -> float:
    value = sec.raw(key, None)
    if value is None:
        return math.nan
    if isinstance(value, datetime):
        dt = value
    elif isinstance(value, (int, float)) and not isinstance(value, bool):
        return float(value)
    elif isinstance(value, str):
        try:
            dt = datetime.fromisoformat(value.replace("Z", "+00:00"))
        except ValueError as exc:
            raise sec.error(key, "must be an ISO 8601 time or POSIX seconds", value) from exc
    else:
        raise sec.error(key, "must be an ISO 8601 time or POSIX seconds", value)
    if dt.tzinfo is None:
        dt = dt.replace(tzinfo=timezone.utc)
    return dt.timestamp()


_LAYER_KEYS = ("altitude_m", "east_mps", "north_mps", "up_mps", "temperature_k",
               "pressure_pa", "density_kgpm3", "speed_mps", "direction_from_deg")


def _layers_from_rows(rows: list[dict[str, float]], where: str) -> dict[str, list[float]]:
    """Columns from rows that give either east/north or speed/direction-from."""
    cols: dict[str, list[float]] = {k: [] for k in _LAYER_KEYS[:7]}
    for i, row in enumerate(rows):
        if "speed_mps" in row or "direction_from_deg" in row:
            if "east_mps" in row or "north_mps" in row:
                raise WindError(f"{where}: layer {i} gives both east/north and "
                                "speed/direction; give one pair")
            try:
                spd, dfrom = row["speed_mps"], row["direction_from_deg"]
            except KeyError as exc:
                raise WindError(f"{where}: layer {i} lacks {exc.args[0]}") from exc
            rad = math.radians(dfrom)
            row = dict(row, east_mps=-spd * math.sin(rad), north_mps=-spd * math.cos(rad))
        for k in cols:
            if k in ("altitude_m", "east_mps", "north_mps") and k not in row:
                raise WindError(f"{where}: layer {i} lacks {k}")
            cols[k].append(row.get(k, math.nan))
    return cols


def _load_yaml_profile(path: Path, site: LaunchSite | None) -> WindProfile:
    sec = load_yaml(path)
    site_sec = sec.section("site", None)
    file_site = LaunchSite.from_section(site_sec) if "site" in sec else None
    rows = []
    for lsec in sec.sections("layers"):
        row = {}
        for k in _LAYER_KEYS:
            if k in lsec:
                row[k] = lsec.float(k, allow_nan=True)
        lsec.finish()
        rows.append(row)
    cols = _layers_from_rows(rows, str(path))
    prof = dict(
        site=site or file_site or LaunchSite(),
        stamp=_parse_stamp(sec, "stamp"),
        source=sec.str("source", "file", choices=SOURCES),
        provenance=sec.str("provenance", str(path)),
        station_id=sec.str("station_id", ""),
    )
    sec.str("description", "")
    sec.finish()
    try:
        return WindProfile(**cols, **prof)
    except WindError as exc:
        raise WindError(f"{path}: {exc}") from None


def _load_csv_profile(path: Path, site: LaunchSite | None) -> WindProfile:
    with open(path, newline="") as fh:
        lines = [ln for ln in fh if ln.strip() and not ln.lstrip().startswith("#")]
    reader = csv.DictReader(lines)
    unknown = [k for k in (reader.fieldnames or []) if k.strip() not in _LAYER_KEYS]
    if unknown:
        raise WindError(f"{path}: unknown column {unknown[0]!r} (known: "
                        f"{', '.join(_LAYER_KEYS)})")
    rows = []
    for i, rec in enumerate(reader):
        row = {}
        for k, v in rec.items():
            v = (v or "").strip()
            if v == "":
                continue
            try:
                row[k.strip()] = float(v)
            except ValueError:
                raise WindError(f"{path}: data row {i + 1}, column {k}: {v!r} is not a "
                                "number") from None
        rows.append(row)
    cols = _layers_from_rows(rows, str(path))
    try:
        return WindProfile(**cols, site=site or LaunchSite(), source="file",
                           provenance=str(path))
    except WindError as exc:
        raise WindError(f"{path}: {exc}") from None


def load_wind(name_or_path: str | Path, site: LaunchSite | None = None) -> WindProfile:
    """Load a wind file or a built-in profile by name.

    Profile files are YAML or CSV (the columns of ``_LAYER_KEYS``); radiosonde soundings
    (University of Wyoming TEXT:LIST and CSV, SPC, IGRA2) are recognised by their content
    and cleaned by ``sounding_ros.io.radiosonde.read_sounding``; rosbag2 bags (a folder or an
    ``.mcap``/``.db3`` file) and ROS 1 ``.bag`` files give their last profile. ``site``
    overrides the file's site (the profile is then taken to be valid over the launcher).
    """
    from sounding_ros.io import radiosonde as soundings
    path = resolve_wind_path(name_or_path)
    try:
        if path.is_dir() or path.suffix.lower() in (".mcap", ".db3", ".bag"):
            profiles = soundings.read_wind_bag(path, topic=None)
            if not profiles:
                raise WindError(f"{path}: no wind profile messages in the bag")
            prof = profiles[-1][1]
            return prof if site is None else prof.with_site(site)
        if path.suffix.lower() in (".yaml", ".yml"):
            return _load_yaml_profile(path, site)
        head = path.read_text(errors="replace")[:4096]
        if path.suffix.lower() == ".csv":
            first = head.lstrip().splitlines()[0] if head.strip() else ""
            if all(c.strip() in _LAYER_KEYS for c in first.split(",") if c.strip()):
                return _load_csv_profile(path, site)
        if soundings.detect_format(path.read_text(errors="replace")) is not None:
            return soundings.read_sounding(path, site=site).profile
    except ConfigError as exc:
        raise WindError(str(exc)) from None
    except OSError as exc:
        raise WindError(f"{path}: cannot read ({exc.strerror})") from None
    raise WindError(f"{path}: not a wind profile (YAML/CSV), a known radiosonde format "
                    "(Wyoming, SPC, IGRA2) or a bag")
