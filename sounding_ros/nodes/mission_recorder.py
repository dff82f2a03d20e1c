"""mission_recorder: records every topic of the graph to an MCAP rosbag2 bag.

Everything the graph publishes is recorded from raw (serialized CDR) subscriptions: the
mission topics, every node's status, the service-introspection events of
``/trajectory/simulate`` (requests and responses), ``/rosout`` and
``/parameter_events``. Topics that appear later are picked up (the graph is scanned every
``discovery_period_s``). Each channel carries its ``ros2msg`` schema (the full
definition with its dependencies, from the ament index) and the publishers' offered QoS,
so the file opens in Foxglove and decodes with ``mcap_ros2`` and ``rosbags``.

Layout, as rosbag2's MCAP storage: a folder ``<output>/`` holding ``<name>_0.mcap`` and,
written when the recording is closed, ``metadata.yaml``. The MCAP is written in small
chunks and flushed as each chunk completes, so after ``kill -9`` everything but the last
(open) chunk can still be read; SIGINT and SIGTERM close the file cleanly (summary,
footer, metadata).
"""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path

import yaml
from rclpy.node import Node
from rclpy.qos import (DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy)
from sounding_ros_interfaces.msg import Status

from sounding_ros.ros.params import Param, declare_parameters
from sounding_ros.ros.run import run_node
from sounding_ros.ros.schemas import SchemaError, ros2msg_schema
from sounding_ros.ros.status import StatusReporter

PARAMS = [
    Param("output", "mission_bag", "Bag folder to create (must not exist yet).",
          read_only=True),
    Param("discovery_period_s", 0.5, "How often to look for new topics, s.", (0.05, 60.0)),
    Param("chunk_size_bytes", 16384, "MCAP chunk size; a kill -9 loses at most the last "
          "chunk.", (1024, 64 * 1024 * 1024), read_only=True),
    Param("exclude", [""], "Topics not to record (exact names).", dynamic_typing=True),
]


def message_class(type_name: str):
    """The Python class of ``pkg/msg/Name`` or ``pkg/srv/Name_Event`` (and parts)."""
    import importlib
    pkg, kind, name = type_name.split("/")
    return getattr(importlib.import_module(f"{pkg}.{kind}"), name)


def _qos_yaml(infos) -> str:
    """The publishers' offered QoS in rosbag2's ``offered_qos_profiles`` YAML form."""
    out = []
    for info in infos:
        q = info.qos_profile
        out.append({
            "history": int(q.history), "depth": int(q.depth),
            "reliability": int(q.reliability), "durability": int(q.durability),
            "deadline": {"sec": 2147483647, "nsec": 4294967295},
            "lifespan": {"sec": 2147483647, "nsec": 4294967295},
            "liveliness": int(q.liveliness),
            "liveliness_lease_duration": {
                "sec": int(q.liveliness_lease_duration.nanoseconds // 1_000_000_000),
                "nsec": int(q.liveliness_lease_duration.nanoseconds % 1_000_000_000)},
            "avoid_ros_namespace_conventions": False,
        })
    return yaml.safe_dump(out)


def _subscription_qos(infos) -> QoSProfile:
    """A QoS that matches every publisher: transient-local only if they all are."""
    reliable = all(i.qos_profile.reliability == ReliabilityPolicy.RELIABLE for i in infos)
    latched = infos and all(i.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL
                            for i in infos)
    return QoSProfile(depth=100, history=HistoryPolicy.KEEP_LAST,
                      reliability=ReliabilityPolicy.RELIABLE if reliable
                      else ReliabilityPolicy.BEST_EFFORT,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL if latched
                      else DurabilityPolicy.VOLATILE)


class _FlushingFile:
    """A binary file that reaches the disk whenever the MCAP writer completes a record."""

    def __init__(self, path: Path) -> None:
        self._f = open(path, "wb", buffering=0)

    def write(self, data) -> int:
        return self._f.write(data)

    def tell(self) -> int:
        return self._f.tell()

    def flush(self) -> None:
        self._f.flush()

    def close(self) -> None:
        self._f.close()


class MissionRecorder(Node):

    def __init__(self) -> None:
        super().__init__("mission_recorder")
        from mcap.writer import CompressionType, Writer
        self.p = declare_parameters(self, PARAMS)
        self.status = StatusReporter(self)
        self.bag_dir = Path(self.p["output"]).expanduser().resolve()
        if self.bag_dir.exists():
            raise FileExistsError(f"output {self.bag_dir} exists already: a recording "
                                  "never overwrites another")
        self.bag_dir.mkdir(parents=True)
        self.file_name = f"{self.bag_dir.name}_0.mcap"
        self._file = _FlushingFile(self.bag_dir / self.file_name)
        self.writer = Writer(self._file, chunk_size=self.p["chunk_size_bytes"],
                             compression=CompressionType.NONE)
        self.writer.start(profile="ros2", library="sounding_ros mission_recorder")
        self._channels: dict[str, dict] = {}
        self._schemas: dict[str, int] = {}
        self._excluded = {t for t in self.p["exclude"] if t}
        self._t_first = None
        self._t_last = None
        self._closed = False
        self.create_timer(self.p["discovery_period_s"], self.discover)
        self.discover()
        self.status.set("recording", f"recording to {self.bag_dir}")
        self.get_logger().info(f"recording to {self.bag_dir / self.file_name}")

    # -- discovery -------------------------------------------------------------------------
    def discover(self) -> None:
        if self._closed:
            return
        for topic, types in self.get_topic_names_and_types():
            if topic in self._channels or topic in self._excluded or not types:
                continue
            infos = self.get_publishers_info_by_topic(topic)
            if not infos:
                continue
            self._subscribe(topic, types[0], infos)

    def _subscribe(self, topic: str, type_name: str, infos) -> None:
        try:
            msg_type = message_class(type_name)
            schema_text = ros2msg_schema(type_name)
        except (SchemaError, AttributeError, ModuleNotFoundError, ValueError) as exc:
            # record what can be recorded; say once what cannot
            self._channels[topic] = {"id": None, "type": type_name, "count": 0}
            self.status.set("recording", f"cannot record {topic} ({type_name}): {exc}",
                            Status.WARN)
            self.get_logger().warning(f"not recording {topic} ({type_name}): {exc}")
            return
        if type_name not in self._schemas:
            self._schemas[type_name] = self.writer.register_schema(
                name=type_name, encoding="ros2msg", data=schema_text.encode())
        qos_text = _qos_yaml(infos)
        cid = self.writer.register_channel(
            topic=topic, message_encoding="cdr", schema_id=self._schemas[type_name],
            metadata={"offered_qos_profiles": qos_text})
        entry = {"id": cid, "type": type_name, "count": 0, "qos": qos_text}
        self._channels[topic] = entry

        def on_message(data: bytes, entry=entry) -> None:
            self._write(entry, data)
        self.create_subscription(msg_type, topic, on_message, _subscription_qos(infos),
                                 raw=True)
        self.get_logger().info(f"recording {topic} ({type_name})")

    def _write(self, entry: dict, data: bytes) -> None:
        if self._closed:
            return
        now = time.time_ns()
        self._t_first = self._t_first or now
        self._t_last = now
        self.writer.add_message(channel_id=entry["id"], log_time=now, publish_time=now,
                                data=bytes(data), sequence=entry["count"])
        entry["count"] += 1

    # -- closing -------------------------------------------------------------------------
    def destroy_node(self) -> None:
        self.close()
        super().destroy_node()

    def close(self) -> None:
        """Finish the MCAP (summary, footer) and write rosbag2's metadata.yaml."""
        if self._closed:
            return
        self._closed = True
        self.writer.finish()
        self._file.close()
        t0 = self._t_first or time.time_ns()
        t1 = self._t_last or t0
        topics = []
        for topic, e in sorted(self._channels.items()):
            if e["id"] is None:
                continue
            topics.append({"topic_metadata": {
                "name": topic, "type": e["type"], "serialization_format": "cdr",
                "offered_qos_profiles": e["qos"], "type_description_hash": ""},
                "message_count": e["count"]})
        total = sum(t["message_count"] for t in topics)
        meta = {"rosbag2_bagfile_information": {
            "version": 8, "storage_identifier": "mcap",
            "duration": {"nanoseconds": t1 - t0},
            "starting_time": {"nanoseconds_since_epoch": t0},
            "message_count": total, "topics_with_message_count": topics,
            "compression_format": "", "compression_mode": "",
            "relative_file_paths": [self.file_name],
            "files": [{"path": self.file_name,
                       "starting_time": {"nanoseconds_since_epoch": t0},
                       "duration": {"nanoseconds": t1 - t0}, "message_count": total}],
            "custom_data": {}, "ros_distro": "jazzy"}}
        tmp = self.bag_dir / "metadata.yaml.tmp"
        tmp.write_text(yaml.safe_dump(meta, sort_keys=False))
        os.replace(tmp, self.bag_dir / "metadata.yaml")
        print(f"[mission_recorder] closed {self.bag_dir}: {total} messages on "
              f"{len(topics)} topics", file=sys.stderr, flush=True)


def main(args: list[str] | None = None) -> int:
    return run_node(MissionRecorder, "mission_recorder", args=args)


if __name__ == "__main__":
    sys.exit(main())
