"""The flight tracker's radar input: ``sounding_ros_interfaces/RadarTrack`` messages as
filter measurements, and the stations the tracker knows (docs/tracking.md, "Radar").

* **The stations** come from the node parameter ``radar_stations``: station YAML files
  (``config/radar/*.yaml``, :meth:`RadarStation.load`), a string array, or one string
  of comma-separated paths (the tracking_simulator's parameter of the same name takes
  that form, so one launch value serves both). :func:`load_stations` reads them, two
  files of one name refused; the filter is given them (``OnlineFilter.set_stations``).
* **The topics**: a station publishes on ``tracking/radar/<token>`` (the
  tracking_simulator's ``RADAR_TOPIC_PREFIX`` and ``topic_token``): one subscription per
  known station (:func:`radar_topics`), QoS as the other measurements.
* **A message** becomes a :class:`Measurement` of source ``radar/<station>``
  (:func:`measurement_from_radar_track`) carrying the station as the message names it
  (name and antenna position) and the message's sigmas as its own (NaN or non-positive:
  the station file's). The filter refuses a station it does not know
  (``Outcome.UNKNOWN_STATION``, the known ones named) and one whose position is more
  than ``STATION_TOLERANCE_M`` from its file's (``Outcome.STATION_MISMATCH``); a message
  that cannot name a station (empty name, a position out of range) is refused here,
  the reason returned.

**What the node must report** (as it does for the GNSS inputs): the stations loaded and
their files in the status values (``radar stations``: :func:`stations_text`); each
message received (``status.received("radar track")``) and its source heard from (so a
station silent for ``silence_timeout_s`` is said); a message refused here as the fault
``bad_radar`` with the reason; every filter refusal through ``_take``, the outcome its
fault kind (``unknown_station``, ``station_mismatch``, ``outlier``, ``late``...), so
each is counted on /diagnostics and said on ``~/status``.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from typing import Any

from sounding_ros.config import ConfigError
from sounding_ros.ros.tracking_sim_msgs import RADAR_TOPIC_PREFIX, topic_token
from sounding_ros.tracking.filter import Measurement
from sounding_ros.tracking.radar import RadarMeasurement, RadarStation
from sounding_ros.tracking.radar_update import RADAR_SOURCE_PREFIX

__all__ = ["station_paths", "load_stations", "radar_topics", "stations_text",
           "measurement_from_radar_track", "radar_source", "RADAR_STATIONS_HELP"]

#: the parameter's description (flight_tracker's ``radar_stations``)
RADAR_STATIONS_HELP = ("Radar station YAML files whose RadarTrack topics "
                       "(tracking/radar/<station>) are filtered: a string array, or one "
                       "string of comma-separated paths (empty: no radar).")


def radar_source(station_name: str) -> str:
    """The filter's source name of a station's measurements: ``radar/<name>``."""
    return RADAR_SOURCE_PREFIX + station_name


def station_paths(value: Any, parameter: str = "radar_stations") -> list[str]:
    """The station files a ``radar_stations`` value names.

    Parameters
    ----------
    value : str or sequence of str
        One string of comma-separated paths, or a list of paths ("" and empty entries
        skipped).
    parameter : str
        The parameter's name, for the error.

    Returns
    -------
    list of str

    Raises
    ------
    ConfigError
        Neither a string nor a list of strings.
    """
    if isinstance(value, str):
        items = value.split(",")
    elif isinstance(value, (list, tuple)) and all(isinstance(v, str) for v in value):
        items = list(value)
    else:
        raise ConfigError("a string array, or a string of comma-separated paths",
                          field=parameter, value=value)
    return [v.strip() for v in items if v.strip()]


def load_stations(paths: Iterable[str], parameter: str = "radar_stations"
                  ) -> dict[str, RadarStation]:
    """The stations of the files, by name.

    Parameters
    ----------
    paths : iterable of str
        Station YAML files.
    parameter : str
        The parameter that named them, for the errors.

    Returns
    -------
    dict of str to RadarStation

    Raises
    ------
    ConfigError
        A damaged station file (its file, field and value named); two files of one
        station name; two names on one topic.
    """
    out: dict[str, RadarStation] = {}
    for path in paths:
        st = RadarStation.load(path)
        if st.name in out:
            raise ConfigError(f"station {st.name!r} is in {out[st.name].source} and in "
                              f"{st.source}: one file per station", field=parameter,
                              value=path)
        out[st.name] = st
    radar_topics(out, parameter)            # two names on one topic: refused now
    return out


def radar_topics(stations: Mapping[str, RadarStation],
                 parameter: str = "radar_stations") -> dict[str, str]:
    """The RadarTrack topic of each station (relative: in the node's namespace).

    Parameters
    ----------
    stations : mapping of str to RadarStation
        The known stations.
    parameter : str
        The parameter that named them, for the error.

    Returns
    -------
    dict of str to str
        Topic -> station name.

    Raises
    ------
    ConfigError
        Two stations whose names give one topic ("radar sw" and "radar_sw").
    """
    topics: dict[str, str] = {}
    for name in stations:
        topic = RADAR_TOPIC_PREFIX + topic_token(name)
        if topic in topics:
            raise ConfigError(f"stations {topics[topic]!r} and {name!r} would both be "
                              f"heard on {topic}: rename one", field=parameter,
                              value=sorted(stations))
        topics[topic] = name
    return topics


def stations_text(stations: Mapping[str, RadarStation]) -> str:
    """The status value: each station, its position and file (or ``none``)."""
    return "; ".join(f"{n} ({s.latitude_deg:.6f}, {s.longitude_deg:.6f}, "
                     f"{s.altitude_m:.1f} m; {s.source or 'no file'})"
                     for n, s in sorted(stations.items())) or "none"


def _sigma(v: float) -> float:
    return float(v) if math.isfinite(v) and v > 0.0 else math.nan


def measurement_from_radar_track(msg: Any, time_s: float = 0.0
                                 ) -> tuple[Measurement | None, str]:
    """A RadarTrack message as a filter measurement at ``time_s`` since lift-off.

    Parameters
    ----------
    msg : sounding_ros_interfaces.msg.RadarTrack
        The message (fields: msg/RadarTrack.msg).
    time_s : float
        Its time since lift-off (the node sets it from ``header.stamp`` and the
        epoch).

    Returns
    -------
    tuple of (Measurement or None, str)
        The measurement (source ``radar/<station_name>``, the station as the message
        names it; the message's sigmas where finite and positive, else NaN: the
        station file's), and "" -- or None and why it names no usable station. Its
        values are checked by the filter (``Measurement.problem``: NaN, out of
        range, a non-positive range).
    """
    name = str(msg.station_name)
    try:
        station = RadarStation(name, float(msg.station_latitude_deg),
                               float(msg.station_longitude_deg),
                               float(msg.station_altitude_m),
                               source="RadarTrack message")
    except ValueError as exc:
        return None, f"{radar_source(name or '?')}: RadarTrack: {exc}"
    m = RadarMeasurement(float(time_s), float(msg.azimuth_deg), float(msg.elevation_deg),
                         float(msg.range_m), float(msg.range_rate_mps),
                         _sigma(msg.sigma_azimuth_deg), _sigma(msg.sigma_elevation_deg),
                         _sigma(msg.sigma_range_m), _sigma(msg.sigma_range_rate_mps))
    return Measurement.of_radar(m, station), ""
