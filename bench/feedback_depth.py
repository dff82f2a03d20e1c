"""How a reliable writer's history depth decides what a lagging reader loses (the
measurement behind ``sounding_ros.ros.qos.FEEDBACK``).

Two processes on loopback, in their own domain: a writer publishes a burst of
``--messages`` strings of ``--bytes`` bytes, reliable, keep-last ``depth``; a reader
subscribes keep-all (as the recorder does) and takes ``--delay-ms`` per message (as a
recorder writing large messages on a busy host). For each depth, the count the reader
received. The writer keeps its history for 30 s after the burst, so nothing is lost to
an early exit.

    .venv/bin/python bench/feedback_depth.py                 # depths 10 and 1000
    .venv/bin/python bench/feedback_depth.py --depths 10 100 1000 --messages 3000
"""

from __future__ import annotations

import argparse
import platform
import subprocess
import sys
import time

from sounding_ros.app.processes import local_dds_env

_ROLE = r'''
import sys, time, rclpy
from rclpy.qos import QoSProfile, HistoryPolicy, ReliabilityPolicy, DurabilityPolicy
from std_msgs.msg import String
role, depth, count, size, delay = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), \
    int(sys.argv[4]), float(sys.argv[5])
rclpy.init()
node = rclpy.create_node("feedback_depth_" + role)
if role == "writer":
    pub = node.create_publisher(String, "burst", QoSProfile(
        depth=depth, history=HistoryPolicy.KEEP_LAST,
        reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE))
    while pub.get_subscription_count() == 0:
        time.sleep(0.05)
    time.sleep(0.5)
    for _ in range(count):
        pub.publish(String(data="x" * size))
    time.sleep(30.0)
else:
    got = [0]
    def on_message(_m):
        got[0] += 1
        time.sleep(delay)
    node.create_subscription(String, "burst", on_message, QoSProfile(
        depth=1000, history=HistoryPolicy.KEEP_ALL,
        reliability=ReliabilityPolicy.RELIABLE))
    quiet = time.monotonic()
    last = 0
    while time.monotonic() - quiet < 5.0 or got[0] == 0:
        rclpy.spin_once(node, timeout_sec=0.05)
        if got[0] != last:
            last, quiet = got[0], time.monotonic()
    print(got[0], flush=True)
'''


def received(depth: int, count: int, size: int, delay_s: float, domain: int) -> int:
    env = local_dds_env(domain)
    argv = [str(depth), str(count), str(size), str(delay_s)]
    reader = subprocess.Popen([sys.executable, "-c", _ROLE, "reader", *argv], env=env,
                              stdout=subprocess.PIPE, text=True)
    writer = subprocess.Popen([sys.executable, "-c", _ROLE, "writer", *argv], env=env,
                              stdout=subprocess.DEVNULL)
    try:
        out, _ = reader.communicate(timeout=600)
    finally:
        writer.kill()
        writer.wait()
    return int(out.strip())


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--depths", type=int, nargs="+", default=[10, 1000])
    ap.add_argument("--messages", type=int, default=3000)
    ap.add_argument("--bytes", type=int, default=2000)
    ap.add_argument("--delay-ms", type=float, default=5.0)
    ap.add_argument("--domain", type=int, default=87)
    a = ap.parse_args()
    print(f"{platform.node()} {platform.processor() or platform.machine()}, "
          f"{time.strftime('%Y-%m-%d %H:%M')}: burst of {a.messages} x {a.bytes} B, "
          f"reader {a.delay_ms:g} ms a message")
    for depth in a.depths:
        n = received(depth, a.messages, a.bytes, a.delay_ms / 1000.0, a.domain)
        print(f"  writer depth {depth:5d}: received {n} of {a.messages} "
              f"(lost {a.messages - n})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
