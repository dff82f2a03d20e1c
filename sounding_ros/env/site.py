"""The launch site: the launcher's WGS-84 position, origin of the local ENU frame."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from sounding_ros.config import Section, load_yaml
from sounding_ros.paths import config_dir


@dataclass(frozen=True)
class LaunchSite:
    """The launcher: origin of the ENU frame. WGS-84 geodetic coordinates."""

    latitude_deg: float = 0.0
    longitude_deg: float = 0.0
    altitude_m: float = 1000.0
    name: str = ""

    def __post_init__(self) -> None:
        for name, lo, hi in (("latitude_deg", -90.0, 90.0),
                             ("longitude_deg", -180.0, 180.0),
                             ("altitude_m", -500.0, 9000.0)):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and lo <= v <= hi):
                raise ValueError(f"launch site {name} = {v!r}: must be within [{lo}, {hi}]")

    @classmethod
    def default(cls) -> LaunchSite:
        """The site of ``config/site.yaml`` (the paper's 1000 m launcher)."""
        return cls.from_section(load_yaml(config_dir() / "site.yaml"))

    @classmethod
    def load(cls, path: str | Path) -> LaunchSite:
        return cls.from_section(load_yaml(path))

    @classmethod
    def from_section(cls, sec: Section) -> LaunchSite:
        site = cls(latitude_deg=sec.float("latitude_deg", 0.0, min=-90.0, max=90.0),
                   longitude_deg=sec.float("longitude_deg", 0.0, min=-180.0, max=180.0),
                   altitude_m=sec.float("altitude_m", 1000.0, min=-500.0, max=9000.0),
                   name=sec.str("name", ""))
        sec.finish()
        return site
