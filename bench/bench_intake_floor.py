"""The floor under a busy answer: what rclpy itself costs per request, nothing else.

bench_busy.py measures the trajectory simulator under a burst. This script measures
the part no simulator code can remove: one process holds a bare ``SimulateTrajectory``
server (no node logic, no computing thread, no introspection), another process sends
``--requests`` requests at once, and the server takes each one and answers it with a
prebuilt busy response, timing both calls in its own thread's CPU time
(``time.thread_time``) and in wall time. It does this for requests that carry the
32-layer profile_a wind (as bench_busy's default) and for requests that name the wind
by id (the compensator's way).

The product of the per-request CPU time and the burst size is a lower bound on how
long the last request of a burst waits for its answer when one thread answers them:
no request can be answered before the ones ahead of it in the queue were taken and
answered. bench/RESULTS.md compares it with bench_busy's p95.

    ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST .venv/bin/python bench/bench_intake_floor.py \\
        --domain 77 [--requests 1500]

``--conversion`` measures where the take's time goes, with no DDS at all: rclpy's
conversion of one request from its wire form to Python (``deserialize_message``, the
same generated C code a take runs) for a request that carries the wind as 32
``WindLayer`` messages, for one that names it by id, and for the same 32 x 7 numbers
as seven ``float64[]`` fields (the response's history arrays, as a stand-in of that
size).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time


def _request(kind: str):
    from sounding_ros_interfaces.srv import SimulateTrajectory

    from sounding_ros.env.site import LaunchSite
    from sounding_ros.io.winds import load_wind
    from sounding_ros.ros.convert import wind_to_msg
    if kind == "wind":
        return SimulateTrajectory.Request(
            wind=wind_to_msg(load_wind("profile_a"), LaunchSite()), elevation_deg=85.0,
            ascent_only=True)
    return SimulateTrajectory.Request(wind_id="0" * 16, elevation_deg=85.0, ascent_only=True)


def _client(n: int, kind: str) -> int:
    import rclpy
    from sounding_ros_interfaces.srv import SimulateTrajectory

    from sounding_ros.ros.qos import SERVICE, SIMULATE_SERVICE
    rclpy.init(signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
    node = rclpy.create_node(f"floor_client_{os.getpid()}")
    client = node.create_client(SimulateTrajectory, SIMULATE_SERVICE, qos_profile=SERVICE)
    if not client.wait_for_service(timeout_sec=60):
        print("no service", flush=True)
        return 1
    req = _request(kind)
    print("ready", flush=True)
    sys.stdin.readline()
    with client.handle:
        for _ in range(n):
            client.handle.send_request(req)
    got = 0
    from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
    deadline = time.monotonic() + 120
    with node.context.handle, client.handle:
        ws = _rclpy.WaitSet(0, 0, 0, 1, 0, 0, node.context.handle)
        while got < n and time.monotonic() < deadline:
            ws.clear_entities()
            ws.add_client(client.handle)
            ws.wait(100_000_000)
            while client.handle.take_response(SimulateTrajectory.Response)[0] is not None:
                got += 1
    print(json.dumps({"answered": got}), flush=True)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


def _serve(n: int, kind: str) -> dict:
    import rclpy
    from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
    from sounding_ros_interfaces.srv import SimulateTrajectory

    from sounding_ros.ros.qos import SERVICE, SIMULATE_SERVICE
    node = rclpy.create_node(f"floor_server_{kind}")
    srv = node.create_service(SimulateTrajectory, SIMULATE_SERVICE, lambda r, s: s,
                              qos_profile=SERVICE)
    busy = SimulateTrajectory.Response(success=False, busy=True, message="busy: bench")
    client = subprocess.Popen([sys.executable, __file__, "--client", "--n", str(n),
                               "--kind", kind], stdin=subprocess.PIPE,
                              stdout=subprocess.PIPE, text=True)
    try:
        if client.stdout.readline().strip() != "ready":
            raise SystemExit("the client did not connect")
        take_cpu = send_cpu = take_wall = send_wall = 0.0
        done = 0
        client.stdin.write("go\n")
        client.stdin.flush()
        t_first = None
        with node.context.handle, srv.handle:
            ws = _rclpy.WaitSet(0, 0, 0, 0, 1, 0, node.context.handle)
            while done < n:
                ws.clear_entities()
                ws.add_service(srv.handle)
                ws.wait(1_000_000_000)
                while True:
                    c0, w0 = time.thread_time(), time.perf_counter()
                    req, header = srv.handle.service_take_request(SimulateTrajectory.Request)
                    if header is None:
                        break
                    c1, w1 = time.thread_time(), time.perf_counter()
                    t_first = w0 if t_first is None else t_first
                    srv.handle.service_send_response(busy, header.request_id)
                    c2, w2 = time.thread_time(), time.perf_counter()
                    take_cpu += c1 - c0
                    take_wall += w1 - w0
                    send_cpu += c2 - c1
                    send_wall += w2 - w1
                    done += 1
        drain_s = time.perf_counter() - t_first
        answered = json.loads(client.stdout.readline())["answered"]
    finally:
        client.wait(60)
    node.destroy_node()
    return {"kind": kind, "requests": n, "answered": answered,
            "take_cpu_us": take_cpu / n * 1e6, "send_cpu_us": send_cpu / n * 1e6,
            "take_wall_us": take_wall / n * 1e6, "send_wall_us": send_wall / n * 1e6,
            "drain_s": drain_s}


def _conversion(repeats: int = 3000) -> None:
    from rclpy.serialization import deserialize_message, serialize_message
    from sounding_ros_interfaces.srv import SimulateTrajectory
    wind = _request("wind")
    n = len(wind.wind.layers)
    arrays = SimulateTrajectory.Response(**{f: [1.0] * n for f in (
        "time_s", "east_m", "north_m", "up_m", "speed_mps", "dynamic_pressure_pa")})
    empty = SimulateTrajectory.Response()
    cases = (("request carrying the wind", wind, SimulateTrajectory.Request),
             ("request naming wind_id", _request("wind_id"), SimulateTrajectory.Request),
             ("empty response", empty, SimulateTrajectory.Response),
             (f"response with 6 float64[{n}]", arrays, SimulateTrajectory.Response))
    for label, msg, kind in cases:
        raw = serialize_message(msg)
        best = float("inf")
        for _ in range(5):
            t0 = time.perf_counter()
            for _ in range(repeats):
                deserialize_message(raw, kind)
            best = min(best, (time.perf_counter() - t0) / repeats)
        print(f"{label}: {len(raw)} bytes, to Python in {best * 1e6:.1f} us (best of 5)")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--requests", type=int, default=1500)
    ap.add_argument("--domain", type=int, default=int(os.environ.get("ROS_DOMAIN_ID", 77)))
    ap.add_argument("--conversion", action="store_true",
                    help="the wire-to-Python conversion alone, no DDS")
    ap.add_argument("--client", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--n", type=int, default=0, help=argparse.SUPPRESS)
    ap.add_argument("--kind", default="wind", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.client:
        return _client(args.n, args.kind)
    if args.conversion:
        _conversion()
        return 0
    from sounding_ros.app.processes import local_dds_env
    os.environ.update(local_dds_env(args.domain))
    import rclpy
    rclpy.init()
    try:
        for kind in ("wind", "wind_id"):
            r = _serve(args.requests, kind)
            cpu = r["take_cpu_us"] + r["send_cpu_us"]
            print(f"requests {'carrying the wind' if kind == 'wind' else 'naming wind_id'}: "
                  f"take {r['take_cpu_us']:.0f} us CPU ({r['take_wall_us']:.0f} us wall), "
                  f"answer {r['send_cpu_us']:.0f} us CPU ({r['send_wall_us']:.0f} us wall); "
                  f"{r['answered']}/{r['requests']} answered; the burst drained in "
                  f"{r['drain_s'] * 1e3:.0f} ms; floor for the last of {r['requests']}: "
                  f"{cpu * r['requests'] / 1e3:.0f} ms of this thread's CPU")
    finally:
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
