"""Busy answers under a burst: how long a refused request waits for its answer.

Starts ``trajectory_simulator`` as a real process (by default computing one request at
a time and queueing two, as test/test_graph_faults.py's overload test) and ``--clients``
client processes, each its own rclpy context and node, which wait until all are
connected and then send their share of ``--requests`` at once (ascent-only requests
carrying profile_a, the overload test's request; ``--by-wind-id``: naming it by the id
a first request got, as the compensator does). Each client times every request from
its sending to its answer, taken by a thread of its own the moment it arrives (so that
the figure is the server's, not a flooded client's executor; ``--stock-client``: through
rclpy's executor and futures, as a plain client does), and reports; the parent prints,
for busy answers and for computed ones, the median / p95 / p99 / max latency, the
requests never answered within ``--timeout-s``, and the CPU time each process used.

    ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST .venv/bin/python bench/bench_busy.py \\
        --domain 75 [--requests 1500 --clients 3 --threads 1 --queue-depth 2]

``--simulator PATH`` runs another executable in its place (an older version, to compare
before and after). ``--bare`` runs, in the simulator's place, a bare rclpy server that
does nothing but take each request and answer it busy with one prebuilt response, from
its own wait set on one thread (bench_intake_floor.py's server): the latency any rclpy
server on Fast DDS gives such a burst on this machine, the floor under the simulator's.
DDS stays on loopback in the bench's own domain.

Measured on this 2-core VM, shared, 1,500 requests from 3 clients, lean clients (p95 of
busy answers; the spread is other users' load): the executor-served simulator (before,
issue 24) 1.0-2.6 s; with the request intake (sounding_ros.ros.run.ServiceIntake)
0.2-0.5 s, 0.17 s with requests naming the wind by id. What is left is the intake's
CPU time, ~200 us a request (rclpy building the request's 32 wind layers as Python
objects, answering, DDS), on one thread: 1,500 at once take ~0.3 s to go through.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np


def _client(args) -> int:
    import rclpy
    from sounding_ros_interfaces.srv import SimulateTrajectory

    from sounding_ros.env.site import LaunchSite
    from sounding_ros.io.winds import load_wind
    from sounding_ros.ros.convert import wind_to_msg
    from sounding_ros.ros.qos import SERVICE, SIMULATE_SERVICE
    rclpy.init(signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
    node = rclpy.create_node(f"bench_busy_client_{os.getpid()}")
    client = node.create_client(SimulateTrajectory, SIMULATE_SERVICE, qos_profile=SERVICE)
    executor = spinner = None
    if args.stock_client:
        from rclpy.executors import SingleThreadedExecutor
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        spinner = threading.Thread(target=executor.spin, daemon=True)
        spinner.start()
    if not client.wait_for_service(timeout_sec=120):
        print(json.dumps({"error": "service not discovered in 120 s"}), flush=True)
        return 1
    req = SimulateTrajectory.Request(
        wind=wind_to_msg(load_wind("profile_a"), LaunchSite()), elevation_deg=85.0,
        azimuth_deg=0.0, ascent_only=True)
    sent: dict[int, float] = {}
    answers: dict[int, tuple[float, object]] = {}
    all_in = threading.Event()

    def answered(key, resp) -> None:
        answers[key] = (time.perf_counter(), resp)
        if len(answers) == args.n:
            all_in.set()

    def take_loop() -> None:
        # the lean client: a thread that takes every answer the moment it arrives (its
        # own wait set on the client alone), so that the latency is the server's, not
        # the Python executor's of a client flooded with 500 answers
        from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
        with node.context.handle, client.handle:
            ws = _rclpy.WaitSet(0, 0, 0, 1, 0, 0, node.context.handle)
            while not all_in.is_set():
                ws.clear_entities()
                ws.add_client(client.handle)
                ws.wait(100_000_000)
                while True:
                    header, resp = client.handle.take_response(
                        SimulateTrajectory.Response)
                    if header is None:
                        break
                    answered(header.request_id.sequence_number, resp)
    if args.by_wind_id:
        # the wind crosses once (as the compensator sends it), then requests name it
        first = client.call_async(req)
        if executor is None:
            while not first.done():
                rclpy.spin_once(node, timeout_sec=0.1)
        else:
            while not first.done():
                time.sleep(0.01)
        req = SimulateTrajectory.Request(wind_id=first.result().wind_id, elevation_deg=85.0,
                                         azimuth_deg=0.0, ascent_only=True)
    if not args.stock_client:
        threading.Thread(target=take_loop, daemon=True).start()
    print("ready", flush=True)
    sys.stdin.readline()                     # "go": every client sends at once
    t0 = time.perf_counter()
    for i in range(args.n):
        if args.stock_client:
            sent[i] = time.perf_counter()
            client.call_async(req).add_done_callback(
                lambda f, i=i: answered(i, f.result()))
        else:
            t = time.perf_counter()
            with client.handle:
                sent[client.handle.send_request(req)] = t
    send_s = time.perf_counter() - t0
    all_in.wait(args.timeout_s)
    out = {"send_s": send_s, "requests": []}
    for key, t in sent.items():
        if key not in answers:
            out["requests"].append(None)
            continue
        ta, r = answers[key]
        out["requests"].append({"latency_s": ta - t, "busy": bool(r.busy),
                                "success": bool(r.success),
                                "busy_reason": r.busy and r.message.startswith("busy:"),
                                "server_s": r.wall_time_s})
    print(json.dumps(out), flush=True)
    if executor is not None:
        executor.shutdown(timeout_sec=2)
        spinner.join(5)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


def _bare_server() -> int:
    """Take every request and answer it busy at once, until SIGTERM (``--bare``)."""
    import signal

    import rclpy
    from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
    from sounding_ros_interfaces.srv import SimulateTrajectory

    from sounding_ros.ros.qos import SERVICE, SIMULATE_SERVICE
    rclpy.init(signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
    stop = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    node = rclpy.create_node("trajectory_simulator")
    srv = node.create_service(SimulateTrajectory, SIMULATE_SERVICE, lambda r, s: s,
                              qos_profile=SERVICE)
    # a wind_id, so that --by-wind-id's clients have one to name
    busy = SimulateTrajectory.Response(success=False, busy=True, wind_id="0" * 16,
                                       message="busy: bare server")
    with node.context.handle, srv.handle:
        ws = _rclpy.WaitSet(0, 0, 0, 0, 1, 0, node.context.handle)
        while not stop.is_set():
            ws.clear_entities()
            ws.add_service(srv.handle)
            ws.wait(100_000_000)
            while True:
                req, header = srv.handle.service_take_request(SimulateTrajectory.Request)
                if header is None:
                    break
                srv.handle.service_send_response(busy, header.request_id)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


def _cpu_s(pid: int) -> float:
    """User + system CPU time of a process so far, s (Linux /proc)."""
    with open(f"/proc/{pid}/stat") as fh:
        fields = fh.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def _stats(xs) -> str:
    if not xs:
        return "none"
    a = np.asarray(xs) * 1e3
    return (f"median {np.median(a):7.1f} ms  p95 {np.percentile(a, 95):7.1f} ms  "
            f"p99 {np.percentile(a, 99):7.1f} ms  max {a.max():7.1f} ms")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--requests", type=int, default=1500)
    ap.add_argument("--clients", type=int, default=3)
    ap.add_argument("--threads", type=int, default=1, help="the simulator's threads")
    ap.add_argument("--queue-depth", type=int, default=2, help="the simulator's queue_depth")
    ap.add_argument("--domain", type=int, default=int(os.environ.get("ROS_DOMAIN_ID", 75)))
    ap.add_argument("--timeout-s", type=float, default=240.0)
    ap.add_argument("--simulator", default="trajectory_simulator",
                    help="the simulator's executable (another version, to compare)")
    ap.add_argument("--stock-client", action="store_true",
                    help="clients take their answers through rclpy's executor and "
                    "futures (the latency then includes each client's own backlog)")
    ap.add_argument("--by-wind-id", action="store_true",
                    help="requests name the wind by the wind_id of a first one that "
                    "carried it (the compensator's way) instead of each carrying it")
    ap.add_argument("--bare", action="store_true",
                    help="a bare rclpy server that answers every request busy, in the "
                    "simulator's place: the floor")
    ap.add_argument("--client", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--bare-server", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--n", type=int, default=0, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.client:
        return _client(args)
    if args.bare_server:
        return _bare_server()

    from sounding_ros.app.processes import ProcessGraph, local_dds_env
    env = local_dds_env(args.domain)
    logs = Path(tempfile.mkdtemp(prefix="bench-busy-"))
    shares = [args.requests // args.clients + (i < args.requests % args.clients)
              for i in range(args.clients)]
    with ProcessGraph(logs, env) as graph:
        if args.bare:
            with open(logs / "bare_server.log", "w") as log:
                server = subprocess.Popen([sys.executable, __file__, "--bare-server"],
                                          stdout=log, stderr=subprocess.STDOUT, env=env)
        else:
            server = graph.start(args.simulator, name="trajectory_simulator",
                                 params={"threads": args.threads,
                                         "queue_depth": args.queue_depth}).popen
        clients = [subprocess.Popen(
            [sys.executable, __file__, "--client", "--n", str(n),
             "--timeout-s", str(args.timeout_s)]
            + (["--stock-client"] if args.stock_client else [])
            + (["--by-wind-id"] if args.by_wind_id else []), stdin=subprocess.PIPE,
            stdout=subprocess.PIPE, text=True, env=env) for n in shares]
        try:
            for c in clients:
                line = c.stdout.readline()
                if line.strip() != "ready":
                    raise SystemExit(f"a client did not connect: {line!r}")
            cpu0 = [_cpu_s(p.pid) for p in (server, *clients)]
            for c in clients:                  # then all at once
                c.stdin.write("go\n")
                c.stdin.flush()
            outs = [json.loads(c.stdout.readline()) for c in clients]
            cpu = [_cpu_s(p.pid) - t for p, t in zip((server, *clients), cpu0)]
        finally:
            for c in (*clients, *([server] if args.bare else [])):
                if c is server:
                    c.terminate()
                try:
                    c.wait(30)
                except subprocess.TimeoutExpired:
                    c.kill()
    reqs = [r for o in outs for r in o["requests"]]
    answered = [r for r in reqs if r is not None]
    busy = [r for r in answered if r["busy"]]
    served = [r for r in answered if not r["busy"]]
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores; "
          + ("a bare rclpy server answering busy; " if args.bare else
             f"simulator {args.simulator} threads={args.threads} "
             f"queue_depth={args.queue_depth}; ")
          + f"{'stock rclpy' if args.stock_client else 'lean'} clients, requests "
          f"{'naming the wind by wind_id' if args.by_wind_id else 'carrying the wind'}")
    print(f"{args.requests} requests from {args.clients} clients (sent in "
          + ", ".join(f"{o['send_s']:.2f}" for o in outs) + " s): "
          f"{len(answered)} answered, {len(reqs) - len(answered)} lost; "
          f"{len(served)} computed ({sum(r['success'] for r in served)} succeeded), "
          f"{len(busy)} busy ({sum(r['busy_reason'] for r in busy)} saying why)")
    print(f"busy answers:     {_stats([r['latency_s'] for r in busy])}")
    print(f"computed answers: {_stats([r['latency_s'] for r in served])}")
    print(f"server time of busy answers: {_stats([r['server_s'] for r in busy])}")
    print(f"CPU time during the burst: server {cpu[0]:.2f} s "
          f"({cpu[0] / args.requests * 1e6:.0f} us a request, the computed ones included), "
          f"clients " + ", ".join(f"{c:.2f}" for c in cpu[1:]) + " s")
    return 0 if len(answered) == len(reqs) else 1


if __name__ == "__main__":
    sys.exit(main())
