"""``sounding echo``: print the messages of a topic as JSON lines.

There is no ``ros2 topic echo`` among the wheels; this is the part of it a range
operator (and the multi-host tests) need: subscribe to a topic of a known type with the
graph's QoS (latched topics are received even when published long before), print each
message as one JSON object per line (``--count`` to stop after N), optionally into a
file that is flushed line by line.
"""

from __future__ import annotations

import argparse
import json
import math
import sys

__all__ = ["message_to_dict", "main"]


def _count(text: str) -> int:
    """--count: a whole number >= 0."""
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
    if n < 0:
        raise argparse.ArgumentTypeError(f"{n} must be >= 0 (0: never stop)")
    return n


def message_to_dict(msg, max_array: int | None = None) -> dict:
    """A rosidl message as plain JSON-able data (NaN as null). ``max_array``: a sequence
    longer than this is shown as "<sequence of N>" (``--no-arr``: 0, every non-empty one,
    as ``ros2 topic echo --no-arr``); None: every element."""
    out = {}
    for name in msg.get_fields_and_field_types():
        out[name] = _value(getattr(msg, name), max_array)
    return out


def _value(v, max_array: int | None = None):
    if hasattr(v, "get_fields_and_field_types"):
        return message_to_dict(v, max_array)
    if isinstance(v, (list, tuple)) or type(v).__name__ in ("ndarray", "array"):
        if max_array is not None and len(v) > max_array:
            return f"<sequence of {len(v)}>"
        return [_value(x, max_array) for x in v]
    if isinstance(v, float):
        return None if math.isnan(v) else v
    if isinstance(v, bytes):
        return list(v)
    return v


def main(argv: list[str] | None = None) -> int:
    import rclpy
    from rclpy.executors import ExternalShutdownException
    from rclpy.qos import (DurabilityPolicy, HistoryPolicy, QoSProfile,
                           ReliabilityPolicy)

    p = argparse.ArgumentParser(prog="sounding echo", description=__doc__.split("\n")[0])
    p.add_argument("topic")
    p.add_argument("type", help="message type, e.g. sounding_ros_interfaces/msg/Status")
    p.add_argument("--count", type=_count, default=0,
                   help="stop after N messages (0: never)")
    p.add_argument("--volatile", action="store_true",
                   help="do not ask for latched (transient-local) samples")
    p.add_argument("--output", help="write the JSON lines here instead of stdout")
    p.add_argument("--no-arr", action="store_true",
                   help="show each non-empty sequence as its length (a launch solution's "
                   "flight records are a megabyte)")
    args, ros_args = p.parse_known_args(argv)
    from sounding_ros.ros.schemas import SchemaError, message_class
    try:
        msg_type = message_class(args.type)
    except SchemaError as exc:
        print(f"sounding echo: {exc}", file=sys.stderr)
        return 2
    rclpy.init(args=["sounding_echo", *ros_args])
    out = open(args.output, "a", buffering=1) if args.output else sys.stdout
    node = rclpy.create_node("sounding_echo")
    seen = 0
    try:
        qos = QoSProfile(depth=100, history=HistoryPolicy.KEEP_LAST,
                         reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.VOLATILE if args.volatile
                         else DurabilityPolicy.TRANSIENT_LOCAL)

        def on_msg(msg) -> None:
            nonlocal seen
            out.write(json.dumps(message_to_dict(msg, 0 if args.no_arr else None)) + "\n")
            out.flush()
            seen += 1
            if args.count and seen >= args.count:
                raise SystemExit(0)
        node.create_subscription(msg_type, args.topic, on_msg, qos)
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException, SystemExit):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
        if out is not sys.stdout:
            out.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
