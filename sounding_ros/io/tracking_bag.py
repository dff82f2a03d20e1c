"""The flight tracker's part of a recording, read without ROS: the measurements it
filtered, what it said of each and what it published, for a replay
(``sounding_ros.app.track_replay``).

A recording of ``sounding mission --rehearse`` (mission_recorder: MCAP, rosbag2 layout)
holds, on the graph's topics (``<ns>/`` before each when the graph had a namespace):

* ``tracking/gnss_fix`` (sensor_msgs/NavSatFix) and ``tracking/gnss_velocity``
  (geometry_msgs/TwistWithCovarianceStamped): the measurements as the simulator sent
  them, each stamped with its measurement time;
* ``tracking/impact_prediction`` (sounding_ros_interfaces/ImpactPrediction): one per
  measurement the tracker used, with its time since lift-off, the lift-off epoch, the
  source, the outcome, the filter's state and covariance and the age of the fall with
  drag it carried;
* ``flight_tracker/status`` (sounding_ros_interfaces/Status): one per measurement the
  tracker took, used or refused ("at T s: SOURCE: ...; taken: gnss N, velocity M;
  faults: ..."), in the order it took them: the record of that order;
* ``tracking/radar/<station>`` (sounding_ros_interfaces/RadarTrack), one topic per
  station, when the tracker had radar stations;
* ``wind/profile`` and ``/rosout`` (the tracker's "process model in the wind profile"
  line: when it took the profile).

The messages are decoded by rosbags with each channel's own ``ros2msg`` definition (the
recorder embeds it), from the complete chunks of the file (``io.recording``: a recording
cut by ``kill -9`` is read up to its last complete chunk, and that is said).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from sounding_ros.errors import RecordingError
from sounding_ros.io.recording import iter_messages, read_recording, recording_files

__all__ = ["RecordedMessage", "TrackingRecording", "read_tracking_recording",
           "TRACKING_TOPICS"]

#: what the replay reads: key -> (topic relative to the graph's namespace, type)
TRACKING_TOPICS = {
    "fixes": ("tracking/gnss_fix", "sensor_msgs/msg/NavSatFix"),
    "velocities": ("tracking/gnss_velocity", "geometry_msgs/msg/TwistWithCovarianceStamped"),
    "predictions": ("tracking/impact_prediction",
                    "sounding_ros_interfaces/msg/ImpactPrediction"),
    "safety": ("tracking/range_safety", "sounding_ros_interfaces/msg/RangeSafetyStatus"),
    "statuses": ("flight_tracker/status", "sounding_ros_interfaces/msg/Status"),
    "winds": ("wind/profile", "sounding_ros_interfaces/msg/WindProfile"),
    "solutions": ("mission/launch_solution", "sounding_ros_interfaces/msg/LaunchSolution"),
}
#: the radar stations' topics: this prefix and the station's token, this type
RADAR_PREFIX, RADAR_TYPE = "tracking/radar/", "sounding_ros_interfaces/msg/RadarTrack"
#: the topics without which there is nothing to replay
_REQUIRED = ("fixes", "velocities")
_ROSOUT = ("/rosout", "rcl_interfaces/msg/Log")


@dataclass(frozen=True)
class RecordedMessage:
    """One decoded message: its topic, the recorder's reception time (``log_time_ns``),
    its publisher's send time (``publish_time_ns``, the DDS source timestamp), its
    index in its topic (log-time order) and the message (a rosbags object: the fields
    of the ROS message)."""

    topic: str
    log_time_ns: int
    publish_time_ns: int
    index: int
    msg: Any


@dataclass(frozen=True)
class TrackingRecording:
    """The tracker's topics of a recording, each in log-time order (empty: not
    recorded; ``topics`` says which were found, ``notes`` what was dropped or lost)."""

    source: str
    namespace: str
    fixes: tuple[RecordedMessage, ...] = ()
    velocities: tuple[RecordedMessage, ...] = ()
    predictions: tuple[RecordedMessage, ...] = ()
    safety: tuple[RecordedMessage, ...] = ()
    statuses: tuple[RecordedMessage, ...] = ()
    winds: tuple[RecordedMessage, ...] = ()
    #: every station's RadarTrack messages, in log-time order
    radars: tuple[RecordedMessage, ...] = ()
    solutions: tuple[RecordedMessage, ...] = ()
    #: the tracker's own /rosout lines (its node name ends in ``flight_tracker``)
    tracker_log: tuple[RecordedMessage, ...] = ()
    topics: dict[str, str] = field(default_factory=dict)
    notes: tuple[str, ...] = ()


def _resolve(have: dict[str, str], rel: str, type_name: str, namespace: str | None,
             path: Path) -> str | None:
    """The recorded topic of ``rel`` in ``namespace`` (None: any one, if only one)."""
    if namespace is not None:
        name = "/" + "/".join(p for p in (namespace.strip("/"), rel) if p)
        found = [name] if name in have else []
    else:
        found = sorted(t for t in have if t == "/" + rel or t.endswith("/" + rel))
    if len(found) > 1:
        raise RecordingError(f"{path}: {len(found)} topics {rel} ({', '.join(found)}): "
                             "give the graph's namespace")
    if not found:
        return None
    if have[found[0]] != type_name:
        raise RecordingError(f"{path}: topic {found[0]} has type {have[found[0]]!r}, "
                             f"not {type_name!r}")
    return found[0]


def _decoder(rec, channel_id: int, stores: dict):
    """The rosbags typestore of a channel's embedded ``ros2msg`` definition."""
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore
    ch = rec.channels[channel_id]
    key = (str(rec.path), ch.schema_id)
    if key not in stores:
        sc = rec.schemas.get(ch.schema_id)
        if sc is None or sc.encoding != "ros2msg" or not sc.data:
            raise RecordingError(f"{rec.path}: channel {ch.topic} has no ros2msg "
                                 "definition to decode it with")
        st = get_typestore(Stores.EMPTY)
        st.register(get_types_from_msg(bytes(sc.data).decode(), sc.name))
        stores[key] = st
    return stores[key]


def read_tracking_recording(path: str | Path, *, namespace: str | None = None
                            ) -> TrackingRecording:
    """The tracker's topics of a recording (a rosbag2 folder or an ``.mcap`` file).

    Parameters
    ----------
    path
        The recording: a bag folder (``metadata.yaml`` and its MCAP files, or only
        MCAP files of an unfinished recording) or an ``.mcap`` file.
    namespace
        The graph's namespace (``pad_a``; "" for none); None: whichever the recording
        has, if it has one only.

    Returns
    -------
    TrackingRecording
        Each topic's messages in log-time order; ``notes`` says what the recording
        lacks (a chunk cut off, messages DDS reported lost before the recorder got
        them, a topic not recorded).

    Raises
    ------
    RecordingError
        The file cannot be read, a topic has another type than the tracker's, two
        namespaces hold the topics, a message cannot be decoded (naming the file,
        the topic and the message's index), or no fixes and velocities are recorded.
    """
    path = Path(path)
    recs = [read_recording(f) for f in recording_files(path)]
    notes = [n for r in recs for n in r.notes]
    have = {ch.topic: r.topic_type(cid) for r in recs for cid, ch in r.channels.items()}
    wanted = {k: _resolve(have, rel, ty, namespace, path)
              for k, (rel, ty) in TRACKING_TOPICS.items()}
    for k in _REQUIRED:
        if wanted[k] is None:
            raise RecordingError(f"{path}: no topic {TRACKING_TOPICS[k][0]} "
                                 f"({TRACKING_TOPICS[k][1]}) recorded: nothing to replay "
                                 f"(topics: {', '.join(sorted(have)) or 'none'})")
    for k, t in wanted.items():
        if t is None:
            notes.append(f"{path}: topic {TRACKING_TOPICS[k][0]} not recorded")
    by_topic = {t: k for k, t in wanted.items() if t is not None}
    by_topic[_ROSOUT[0]] = "tracker_log"
    # the stations' topics in the fixes' namespace
    fixes_topic = wanted["fixes"]
    assert fixes_topic is not None              # required, above
    prefix = fixes_topic[:-len(TRACKING_TOPICS["fixes"][0])] + RADAR_PREFIX
    for t in sorted(have):
        if t.startswith(prefix) and "/" not in t[len(prefix):]:
            if have[t] != RADAR_TYPE:
                raise RecordingError(f"{path}: topic {t} has type {have[t]!r}, not "
                                     f"{RADAR_TYPE!r}")
            by_topic[t] = "radars"
    out: dict[str, list[RecordedMessage]] = {k: [] for k in (*TRACKING_TOPICS,
                                                             "tracker_log", "radars")}
    stores: dict = {}
    for rec in recs:
        for topic, ty, m in iter_messages(rec):
            key = by_topic.get(topic)
            if key is None or (key == "tracker_log" and ty != _ROSOUT[1]):
                continue
            i = len(out[key])
            try:
                msg = _decoder(rec, m.channel_id, stores).deserialize_cdr(m.data, ty)
            except RecordingError:
                raise
            except Exception as exc:  # noqa: BLE001 - rosbags' decoding errors
                raise RecordingError(f"{rec.path}: message {i} on {topic} (log time "
                                     f"{m.log_time_ns} ns) cannot be decoded: {exc}") \
                    from None
            if key == "tracker_log" and not str(msg.name).endswith("flight_tracker"):
                continue
            out[key].append(RecordedMessage(topic, m.log_time_ns, m.publish_time_ns, i, msg))
    ns = "" if wanted["fixes"] is None else wanted["fixes"][:-len(
        TRACKING_TOPICS["fixes"][0])].strip("/")
    return TrackingRecording(
        source=str(path), namespace=ns, **{k: tuple(v) for k, v in out.items()},
        topics={k: t for k, t in wanted.items() if t is not None}, notes=tuple(notes))
