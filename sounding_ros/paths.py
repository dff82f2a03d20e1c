"""Where the package's shipped files live: ``config/`` and the interface definitions.

In a source checkout (the README's set-up installs the package in editable mode) those
are the repository's ``config/`` and ``msg/``; in a colcon install they are
``share/sounding_ros/config`` and ``share/sounding_ros/msg``, found through the ament
index.
"""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path

__all__ = ["config_dir", "msg_dir"]

_REPO = Path(__file__).resolve().parent.parent


def _shared(name: str, marker: str) -> Path:
    source = _REPO / name
    if (source / marker).exists():
        return source
    try:
        from ament_index_python.packages import get_package_share_directory
        return Path(get_package_share_directory("sounding_ros")) / name
    except Exception:  # noqa: BLE001 - no ament index: report the source path
        return source


@lru_cache(maxsize=1)
def config_dir() -> Path:
    """The shipped configuration: rockets, winds, site, uncertainty, params."""
    return _shared("config", "site.yaml")


@lru_cache(maxsize=1)
def msg_dir() -> Path:
    """The ``.msg`` definitions of the interfaces (rosbags needs them to read bags)."""
    return _shared("msg", "WindProfile.msg")
