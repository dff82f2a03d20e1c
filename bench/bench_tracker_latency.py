"""The flight tracker's latency under sustained load (issue 28): one update, with its IIP
and landing predictions, <= 10 ms median and <= 30 ms p99, with two sources at 20 Hz
over a 400 s flight, no backlog (docs/tracking.md, sections 9 and 10).

    nice .venv/bin/python bench/bench_tracker_latency.py [--accelerate K] [--until S]
                                                          [--json PATH]

The truth: the paper rocket's 6-DoF mission (profile A, 84 deg elevation, 30 deg
azimuth); the receiver on the spent motor (the ascent's path to the separation, then
``mission.motor``'s fall), cubic Hermite between the simulator's steps. Two sources at
20 Hz, of the same epochs: GNSS fixes (``gnss``, 5 m per axis) and GNSS velocities
(``velocity``, 0.2 m/s per axis, in the receiver's local axes), seeded noise, from
0.5 s to ``--until`` (400 s): 16,000 measurements.

They go through the library the node runs, ``TrackerCore.update``, each at its stamp in
wall time (``--accelerate K``: K times faster, for a quick check only; the figures to
publish are of K = 1), the fix of an epoch first. Beside it runs the node's own worker
loop (``ros/tracker_loop.FallWorker``, with a sink in place of the node's publishers):
woken at each update, the fall with drag on the newest state (set in the core), one
draw of the fall model's spread, at most every 1.0 s of wall time each body's landing
forecast, then 0.5 s of wall time asleep; its kernel in a process of its own as in the
node (``--in-process``: on the loop's thread, the node's ``worker_process: false``).
The kernel flies the plan (the nominal mission) before the first measurement; the
tracked body after the separation is the plan's motor (``core.set_separated``), set
before the flight as the node does when its plan is flown.

Measured per update: its service time (``core.update``: filter, vacuum IIP, carry,
range status; wall and the thread's CPU time) and its latency, from the scheduled
arrival to the end of its update (the queueing behind the epoch's other measurement
and behind the worker's share of the GIL included). Backlog: the largest lag of an
update's start behind its arrival, and the epochs not done when the next epoch
arrives. The kernels are warmed first (not timed). The machine is shared: the load
average is printed at the start, every 30 s of wall time (its maximum), and the end.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import sys
import time

import numpy as np

import sounding_ros as sr
from sounding_ros.paths import config_dir
from sounding_ros.ros.tracker_core import TrackerCore, TrackerUpdate, compute_fall
from sounding_ros.ros.tracker_loop import FallWorker
from sounding_ros.sim.mission import simulate_mission
from sounding_ros.tracking.filter import Measurement
from sounding_ros.tracking.landing import PlannedSequence, forecast_landings
from sounding_ros.tracking.range_safety import load_range
from sounding_ros.tracking.worker_kernel import KernelProcess, LocalKernel
from sounding_ros.vehicle.rocket import load_rocket

ELEVATION_DEG, AZIMUTH_DEG = 84.0, 30.0
RATE_HZ = 20.0
SIGMA_P_M, SIGMA_V_MPS = 5.0, 0.2
FIRST_S = 0.5
DRAG_PERIOD_S, LANDING_PERIOD_S = 0.5, 1.0     # the node's defaults (tracker_params)
SPREAD_PERIOD_S = 5.0                          # fall_spread_period_s's default
TRACKED_BODY = "motor"
#: the issue's bounds on one update's latency
MEDIAN_BOUND_S, P99_BOUND_S = 10e-3, 30e-3
#: a lag of an update's start behind its arrival beyond this is a backlog (a queue that
#: grows: at 2 x 20 Hz a backlog grows by seconds over the flight; a drained queue's lag
#: is an update or two)
BACKLOG_BOUND_S = 1.0


def _local_axes(lat_deg, lon_deg):
    la, lo = math.radians(lat_deg), math.radians(lon_deg)
    sl, cl, so, co = math.sin(la), math.cos(la), math.sin(lo), math.cos(lo)
    return np.array([[-so, -sl * co, cl * co], [co, -sl * so, cl * so], [0.0, cl, sl]])


def measurements(env, mission, until_s: float, seed: int = 11) -> list[Measurement]:
    """GNSS fixes and velocities of the receiver on the spent motor at 20 Hz, the fix of
    each epoch first (as test/test_landing_forecast.py's ``_motor_measurements``, the
    position and the velocity as two sources)."""
    from scipy.interpolate import CubicHermiteSpline
    rng = np.random.default_rng(seed)
    asc, motor = mission.ascent, mission.motor
    t_sep = mission.separation.time_s
    paths = []
    for ts, ps, vs in ((asc.time_s, asc.state[:, 0:3], asc.velocity_enu_mps),
                       (motor.time_s, motor.position_enu_m, motor.velocity_enu_mps)):
        keep = np.concatenate([[True], np.diff(ts) > 0.0])
        paths.append(CubicHermiteSpline(ts[keep], ps[keep], vs[keep]))
    end = min(until_s, float(motor.time_s[-1]) - 5.0)
    times = FIRST_S + np.arange(int(round((end - FIRST_S) * RATE_HZ))) / RATE_HZ
    pos, vel = np.empty((len(times), 3)), np.empty((len(times), 3))
    for k, path in enumerate(paths):
        sel = (times < t_sep) if k == 0 else (times >= t_sep)
        pos[sel], vel[sel] = path(times[sel]), path(times[sel], 1)
    lat, lon, h = env.enu_to_latlon(pos[:, 0], pos[:, 1], pos[:, 2])
    site = _local_axes(env.site.latitude_deg, env.site.longitude_deg)
    cov_p, cov_v = SIGMA_P_M ** 2 * np.eye(3), SIGMA_V_MPS ** 2 * np.eye(3)
    out = []
    for i, t in enumerate(times):
        v = _local_axes(lat[i], lon[i]).T @ (site @ vel[i]) + rng.normal(0.0, SIGMA_V_MPS, 3)
        d = rng.normal(0.0, SIGMA_P_M, 3)
        la = float(lat[i]) + math.degrees(d[1] / 6.371e6)
        lo = float(lon[i]) + math.degrees(d[0] / (6.371e6 * math.cos(math.radians(lat[i]))))
        out.append(Measurement(float(t), "gnss", (la, lo, float(h[i]) + d[2]), cov_p))
        out.append(Measurement(float(t), "velocity", None, None,
                               tuple(float(x) for x in v), cov_v))
    return out


class Sink:
    """The node's worker sink (ros/tracker_worker.py ``TrackerWorker``) without ROS:
    the setting, the forecasts and the failures kept."""

    def __init__(self) -> None:
        self.errors: list[str] = []
        self.last = None
        self.plans = 0

    def setting(self) -> tuple[float, float]:
        return (ELEVATION_DEG, AZIMUTH_DEG)

    def error(self, kind: str, text: str) -> None:
        self.errors.append(f"{kind}: {text}")

    def plan(self, info) -> None:
        self.plans += 1
        if not info.ok:
            self.errors.append(f"plan: {info.reason}")

    def spread(self, step, fall) -> None:
        pass

    def forecast(self, forecast) -> None:
        self.last = forecast


def _warm(rocket, env, rng, plan, ms: list[Measurement]) -> None:
    """The kernels' compilation and caches, on a throwaway core (not timed)."""
    core = TrackerCore(rocket, env, rng, launcher_deg=(ELEVATION_DEG, AZIMUTH_DEG))
    core.set_separated(plan.separated_body(rocket, TRACKED_BODY))
    for m in ms[:200]:
        out = core.update(m, now_s=m.time_s)
    st = out.state if isinstance(out, TrackerUpdate) else core.latest_state()
    core.set_fall(compute_fall(rocket, env, st))
    forecast_landings(rocket, env, st, plan, tracked_body=TRACKED_BODY)
    for m in ms[200:240]:
        core.update(m, now_s=m.time_s)


def _ms(x: float) -> str:
    return f"{x * 1e3:.2f}"


def _summary(xs) -> dict[str, float]:
    a = np.asarray(xs, dtype=float)
    if a.size == 0:
        return {"n": 0}
    return {"n": int(a.size), "median": float(np.median(a)),
            "p95": float(np.percentile(a, 95)), "p99": float(np.percentile(a, 99)),
            "max": float(a.max())}


def _line(name: str, s: dict[str, float]) -> str:
    if not s.get("n"):
        return f"{name:<44} (none)"
    return (f"{name:<44} n {s['n']:>6}  median {_ms(s['median']):>7}  p95 "
            f"{_ms(s['p95']):>7}  p99 {_ms(s['p99']):>7}  max {_ms(s['max']):>8} ms")


def run(accelerate: float, until_s: float, with_worker: bool = True,
        in_process: bool = False) -> dict:
    rocket = load_rocket("paper")
    env = sr.load_environment("profile_a", sr.LaunchSite.default())
    rng = load_range(config_dir() / "range.yaml")
    t0 = time.perf_counter()
    mission = simulate_mission(rocket, env, elevation_deg=ELEVATION_DEG,
                               azimuth_deg=AZIMUTH_DEG)
    plan = PlannedSequence.of(mission)
    body = plan.separated_body(rocket, TRACKED_BODY)
    ms = measurements(env, mission, until_s)
    print(f"mission flown and {len(ms)} measurements built in "
          f"{time.perf_counter() - t0:.1f} s; separation {mission.separation.time_s:.2f} s,"
          f" the motor lands at {mission.motor.time_s[-1]:.1f} s; tracked after it: "
          f"{body!r}", flush=True)
    _warm(rocket, env, rng, plan, ms)

    core = TrackerCore(rocket, env, rng, launcher_deg=(ELEVATION_DEG, AZIMUTH_DEG))
    core.set_separated(body)
    sink = Sink()
    kernel = (LocalKernel if in_process else KernelProcess)(rocket, TRACKED_BODY)
    worker = FallWorker(core, kernel, sink, DRAG_PERIOD_S, LANDING_PERIOD_S,
                        SPREAD_PERIOD_S, record=True)
    if with_worker:
        worker.start()
        while sink.plans == 0 and not sink.errors:     # the kernel up, the plan flown
            time.sleep(0.05)
    n = len(ms)
    sched = np.empty(n)
    start, end, cpu = np.empty(n), np.empty(n), np.empty(n)
    outcomes: dict[str, int] = {}
    methods: dict[str, int] = {}
    loads = [os.getloadavg()]
    load_at = time.monotonic()
    c_main = time.thread_time()
    p_main = time.process_time()
    base = time.perf_counter() + 0.2
    t_first = ms[0].time_s
    for i, m in enumerate(ms):
        s = base + (m.time_s - t_first) / accelerate
        now = time.perf_counter()
        if now < s:
            time.sleep(s - now)
        a = time.perf_counter()
        c = time.thread_time()
        out = core.update(m, now_s=t_first + (time.perf_counter() - base) * accelerate)
        cpu[i] = time.thread_time() - c
        end[i] = time.perf_counter()
        sched[i], start[i] = s, a
        worker.wake()
        res = out.result if isinstance(out, TrackerUpdate) else out
        outcomes[res.outcome.value] = outcomes.get(res.outcome.value, 0) + 1
        if isinstance(out, TrackerUpdate):
            methods[out.iip.method] = methods.get(out.iip.method, 0) + 1
        if time.monotonic() - load_at >= 30.0:
            loads.append(os.getloadavg())
            load_at = time.monotonic()
    c_main = time.thread_time() - c_main
    p_main = time.process_time() - p_main
    wall = time.perf_counter() - base
    worker.stop()
    loads.append(os.getloadavg())

    service, latency, lag = end - start, end - sched, start - sched
    # an epoch's two measurements (same stamp) done before the next epoch arrives
    epoch_end = end[1::2]
    next_arrival = sched[2::2]
    late_epochs = int(np.sum(epoch_end[:-1] > next_arrival))
    # the most measurements due and not yet done, seen at an update's start
    depth = int(max(np.searchsorted(sched, start[i], side="right") - i
                    for i in range(n)))
    # the lag over the flight, by 100 s windows: a backlog would grow from one to the next
    tt = np.array([m.time_s for m in ms])
    windows = []
    for lo in np.arange(0.0, tt[-1], 100.0):
        sel = (tt >= lo) & (tt < lo + 100.0)
        if sel.any():
            windows.append({"from_s": float(lo), "to_s": float(min(lo + 100.0, tt[-1])),
                            "latency_median": float(np.median(latency[sel])),
                            "latency_p99": float(np.percentile(latency[sel], 99)),
                            "lag_max": float(lag[sel].max())})
    last = sink.last
    timings = worker.timings or {}
    motor_true = mission.motor.position_enu_m[-1]
    fc = None
    if last is not None and last.body(TRACKED_BODY) is not None:
        b = last.body(TRACKED_BODY)
        fc = {"time_s": last.time_s, "status": b.status.value,
              "miss_m": math.hypot(b.east_m - motor_true[0], b.north_m - motor_true[1])}
    return {
        "accelerate": accelerate, "worker": with_worker, "flight_s": [ms[0].time_s, ms[-1].time_s],
        "updates": n, "wall_s": wall,
        "latency": _summary(latency), "service": _summary(service),
        "latency_gnss": _summary(latency[0::2]), "latency_velocity": _summary(latency[1::2]),
        "service_cpu": _summary(cpu), "lag": _summary(lag),
        "late_epochs": late_epochs, "max_queue_depth": depth, "windows": windows,
        "fall": _summary(timings.get("fall", [])),
        "forecast": _summary(timings.get("forecast", [])),
        "spread": _summary(timings.get("spread", [])),
        "worker_errors": sink.errors[:10], "n_worker_errors": len(sink.errors),
        "worker_process": with_worker and not in_process,
        "outcomes": outcomes, "iip_methods": methods, "last_forecast": fc,
        "cpu_s": {"updates_thread": c_main, "process": p_main},
        "load_start": loads[0], "load_end": loads[-1],
        "load_max_1min": max(x[0] for x in loads),
        "python": platform.python_version(), "numpy": np.__version__,
        "cores": os.cpu_count(),
    }


def report(r: dict) -> None:
    print(f"\n{r['updates']} updates, flight {r['flight_s'][0]:.2f}-{r['flight_s'][1]:.2f} s,"
          f" {r['wall_s']:.1f} s wall (x{r['accelerate']:g})"
          + ("" if r["worker"] else ", NO worker thread (a diagnosis)")
          + (", the worker's kernel IN THIS PROCESS (worker_process: false)"
             if r["worker"] and not r["worker_process"] else "")
          + f"; Python {r['python']}, "
          f"numpy {r['numpy']}, {r['cores']} cores")
    print(_line("update latency (arrival -> update done)", r["latency"]))
    print(_line("  of the fixes (first of their epoch)", r["latency_gnss"]))
    print(_line("  of the velocities (after the epoch's fix)", r["latency_velocity"]))
    print(_line("update service time (core.update, wall)", r["service"]))
    print(_line("update service time (its thread's CPU)", r["service_cpu"]))
    print(_line("lag of an update's start behind arrival", r["lag"]))
    print(_line("worker: fall (compute_fall + set_fall)", r["fall"]))
    print(_line("worker: one draw of the fall model's spread", r["spread"]))
    print(_line("worker: landing forecast", r["forecast"]))
    print(f"forecasts: {r['forecast'].get('n', 0)}; falls: {r['fall'].get('n', 0)}; "
          f"worker errors: {r['n_worker_errors']} {r['worker_errors']}")
    print(f"backlog: max lag {_ms(r['lag'].get('max', math.nan))} ms; epochs not done "
          f"when the next arrived: {r['late_epochs']} of {r['updates'] // 2}; most "
          f"measurements due at once: {r['max_queue_depth']}")
    for w in r["windows"]:
        print(f"  flight {w['from_s']:5.0f}-{w['to_s']:5.0f} s: latency median "
              f"{_ms(w['latency_median'])} ms, p99 {_ms(w['latency_p99'])} ms; max lag "
              f"{_ms(w['lag_max'])} ms")
    print(f"outcomes: {r['outcomes']}; IIP methods: {r['iip_methods']}")
    if r["last_forecast"]:
        f = r["last_forecast"]
        print(f"last forecast at {f['time_s']:.1f} s: {TRACKED_BODY} {f['status']}, "
              f"{f['miss_m']:.1f} m from its true landing")
    print(f"CPU of this process: {r['cpu_s']['process']:.1f} s, of it the updates' "
          f"thread {r['cpu_s']['updates_thread']:.1f} s (the worker's kernel "
          + ("in a process of its own)" if r["worker_process"] else "in this one)"))
    ls, le = r["load_start"], r["load_end"]
    print(f"load average: start {ls[0]:.2f} {ls[1]:.2f} {ls[2]:.2f}, end {le[0]:.2f} "
          f"{le[1]:.2f} {le[2]:.2f}, max 1-min {r['load_max_1min']:.2f}")
    lat = r["latency"]
    # no backlog: the queue drains, never growing (the largest lag under a second; a
    # backlog of 2 x 20 Hz work would grow by seconds over the flight)
    checks = (("median <= 10 ms", lat["median"] <= MEDIAN_BOUND_S),
              ("p99 <= 30 ms", lat["p99"] <= P99_BOUND_S),
              ("no backlog (max lag < 1 s)", r["lag"]["max"] < BACKLOG_BOUND_S))
    print("requirement: " + "; ".join(f"{k} {'holds' if v else 'FAILS'}" for k, v in checks)
          + ("" if r["accelerate"] == 1 else " (accelerated: not the published figure)"))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--accelerate", type=float, default=1.0,
                    help="feed K times faster than real time (a quick check only)")
    ap.add_argument("--until", type=float, default=400.0,
                    help="the last measurement's time since lift-off, s (400)")
    ap.add_argument("--no-worker", action="store_true",
                    help="without the worker thread (the falls and forecasts): a diagnosis "
                    "of what the worker costs the updates; the IIP stays the vacuum IIP")
    ap.add_argument("--in-process", action="store_true",
                    help="the worker's kernel in this process, on its thread (the node's "
                    "worker_process: false): the A/B of the kernel's own process")
    ap.add_argument("--switch-interval", type=float, default=None, metavar="S",
                    help="sys.setswitchinterval(S) first (a diagnosis: Python's default "
                    "is 0.005 s, the longest an update waits for the GIL per hand-over)")
    ap.add_argument("--json", help="write the figures to this file too")
    a = ap.parse_args(argv)
    if a.accelerate <= 0:
        ap.error("--accelerate must be positive")
    if a.switch_interval is not None:
        sys.setswitchinterval(a.switch_interval)
    r = run(a.accelerate, a.until, not a.no_worker, a.in_process)
    r["switch_interval_s"] = sys.getswitchinterval()
    print(f"GIL switch interval {r['switch_interval_s']:g} s")
    report(r)
    if a.json:
        with open(a.json, "w") as fh:
            json.dump(r, fh, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
