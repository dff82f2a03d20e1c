"""The flight tracker's worker kernel in a process of its own (issue 28, the latency's
tail; tracking/worker_kernel.py, ros/tracker_loop.py): what it computes there is what it
computes here, bit for bit; an error in it comes back as the call's, naming its type; a
child that dies is said with its exit code and started again, and the loop goes on
with new falls; a child whose parent dies ends with it."""

from __future__ import annotations

import math
import os
import signal
import subprocess
import sys
import textwrap
import time

import numpy as np
import pytest

import sounding_ros as sr
from sounding_ros.ros.tracker_core import TrackerCore, TrackerUpdate
from sounding_ros.ros.tracker_loop import FallWorker
from sounding_ros.sim.mission import simulate_mission
from sounding_ros.tracking.filter import Measurement
from sounding_ros.tracking.iip import TrackState
from sounding_ros.tracking.range_safety import load_range
from sounding_ros.tracking.worker_kernel import (
    KernelDied,
    KernelError,
    KernelProcess,
    LocalKernel,
)
from sounding_ros.vehicle.rocket import load_rocket

ELEVATION_DEG, AZIMUTH_DEG = 84.0, 30.0


@pytest.fixture(scope="module")
def flight():
    rocket = load_rocket("paper")
    env = sr.load_environment("profile_a", sr.LaunchSite.default())
    mission = simulate_mission(rocket, env, elevation_deg=ELEVATION_DEG,
                               azimuth_deg=AZIMUTH_DEG)
    return rocket, env, mission


def _state(mission, i: int) -> TrackState:
    a = mission.ascent
    return TrackState(float(a.time_s[i]), tuple(map(float, a.state[i, 0:3])),
                      tuple(map(float, a.velocity_enu_mps[i])))


def _work(kernel, env, states, motor_state):
    """Everything the loop asks of a kernel, in the loop's order; the forecasts' held
    bodies are the caller's (they outlive a kernel process)."""
    kernel.call("configure", env, (ELEVATION_DEG, AZIMUTH_DEG))
    info = kernel.call("plan_info")
    out = [info.ok, info.separated]
    for st in states:
        fall = kernel.call("fall", st, None)
        step = kernel.call("spread_draw", fall, None)
        out += [fall.drag, fall.vacuum_j2, fall.vacuum_bare, fall.jacobian.tolist(),
                step.done, step.error]
    whole = kernel.call("forecast", states[-1])
    fall = kernel.call("fall", motor_state, "motor")        # the motor's own descent
    out += [whole, fall.drag, kernel.call("forecast", motor_state, whole)]
    return out


def _strip(x):
    """A value without its wall times (compute_s: the one field that may differ)."""
    from dataclasses import fields, is_dataclass, replace
    if is_dataclass(x) and not isinstance(x, type):
        return replace(x, **{f.name: _strip(getattr(x, f.name)) for f in fields(x)
                             if f.name != "compute_s" and f.init},
                       **({"compute_s": 0.0} if any(f.name == "compute_s"
                                                    for f in fields(x)) else {}))
    if isinstance(x, (list, tuple)):
        return type(x)(_strip(v) for v in x)
    return x


def test_the_kernel_in_its_process_computes_what_it_computes_here(flight):
    rocket, env, mission = flight
    states = [_state(mission, i) for i in (40, 200, 400)]
    i_motor = int(mission.motor.time_s.size // 3)
    motor_state = TrackState(float(mission.motor.time_s[i_motor]),
                             tuple(map(float, mission.motor.position_enu_m[i_motor])),
                             tuple(map(float, mission.motor.velocity_enu_mps[i_motor])))
    here = LocalKernel(rocket, "motor")
    there = KernelProcess(rocket, "motor")
    try:
        a = _work(here, env, states, motor_state)
        b = _work(there, env, states, motor_state)
    finally:
        there.close()
    assert a[0] and a[1] is not None and a[1].name == "motor"
    assert a[-2].ok and a[-1] is not None and a[-1].body("motor").ok
    held = a[-1].body("sonde")          # the whole vehicle's forecast, held
    assert held.status.value == "held" and held.east_m == a[-3].body("sonde").east_m
    # the same numbers, to the last bit (repr: a float's is exact, and NaN is NaN)
    assert repr(_strip(a)) == repr(_strip(b))


def test_an_error_in_the_kernel_comes_back_named_and_the_kernel_goes_on(flight):
    rocket, env, mission = flight
    k = KernelProcess(rocket, "motor")
    try:
        with pytest.raises(KernelError, match=r"^RuntimeError: the kernel has no "
                           r"environment yet \(configure first\)"):
            k.call("fall", _state(mission, 100), None)
        k.call("configure", env, (ELEVATION_DEG, AZIMUTH_DEG))
        assert k.call("fall", _state(mission, 100), None).drag.ok
        assert k.starts == 1                         # the same child throughout
    finally:
        k.close()


def test_a_killed_kernel_is_said_with_its_exit_code_and_started_again(flight):
    rocket, env, mission = flight
    k = KernelProcess(rocket, "motor")
    try:
        k.call("configure", env, (ELEVATION_DEG, AZIMUTH_DEG))
        before = k.call("fall", _state(mission, 100), None)
        pid = k.process_id
        os.kill(pid, signal.SIGKILL)
        with pytest.raises(KernelDied, match=rf"pid {pid}\) died, exit code -9"):
            k.call("fall", _state(mission, 100), None)
        # started again at the next call, with nothing of the old one's (said as such)
        with pytest.raises(KernelError, match="no environment yet"):
            k.call("fall", _state(mission, 100), None)
        assert k.starts == 2 and k.process_id != pid
        k.call("configure", env, (ELEVATION_DEG, AZIMUTH_DEG))
        assert repr(_strip(k.call("fall", _state(mission, 100), None))) == repr(
            _strip(before))
    finally:
        k.close()
    assert k.process_id is None


class _Sink:
    def __init__(self):
        self.errors, self.plans, self.forecasts = [], [], []

    def setting(self):
        return (ELEVATION_DEG, AZIMUTH_DEG)

    def error(self, kind, text):
        self.errors.append((kind, text))

    def plan(self, info):
        self.plans.append(info)

    def spread(self, step, fall):
        pass

    def forecast(self, f):
        self.forecasts.append(f)


def _until(cond, what, timeout_s=120.0):
    """Wait on a condition (the deadline only ends a hung run, it is not a timing)."""
    end = time.monotonic() + timeout_s
    while not cond():
        assert time.monotonic() < end, f"never happened: {what}"
        time.sleep(0.02)


def test_the_loop_says_a_dead_kernel_and_goes_on_with_new_falls(flight):
    rocket, env, mission = flight
    rng = load_range(sr.paths.config_dir() / "range.yaml")
    core = TrackerCore(rocket, env, rng, launcher_deg=(ELEVATION_DEG, AZIMUTH_DEG))
    sink = _Sink()
    loop = FallWorker(core, KernelProcess(rocket, "motor"), sink, 0.0, 0.2)
    loop.start()
    a = mission.ascent

    def feed(t_from, t_to):
        """The flight's positions as 10 Hz fixes (no noise), each waking the loop."""
        for t in np.arange(t_from, t_to, 0.1):
            p = [float(np.interp(t, a.time_s, a.state[:, k])) for k in range(3)]
            lat, lon, h = env.enu_to_latlon(*p)
            out = core.update(Measurement(float(t), "gnss", (float(lat), float(lon),
                                                              float(h)), 4.0 * np.eye(3)),
                              now_s=float(t))
            assert isinstance(out, TrackerUpdate) or out.outcome.value == "initialised", out
            loop.wake()
    try:
        feed(0.5, 20.0)
        _until(lambda: core.fall is not None, "a fall before the kill")
        pid = loop.kernel.process_id
        os.kill(pid, signal.SIGKILL)
        feed(20.0, 40.0)
        _until(lambda: any(k == "worker_process_died" for k, _ in sink.errors),
               "the death said")
        kind, text = next(e for e in sink.errors if e[0] == "worker_process_died")
        assert f"pid {pid}) died, exit code -9" in text and "(1 in all)" in text
        _until(lambda: len(sink.plans) == 2, "the plan flown again in the new child")
        t_kill = core.filter.time_s
        feed(40.0, 60.0)
        _until(lambda: core.fall.time_s > t_kill, "a fall of the new child")
        assert loop.kernel.process_id not in (None, pid)
        assert [k for k, _ in sink.errors] == ["worker_process_died"], sink.errors
        assert not math.isnan(core.fall.drag.latitude_deg)
    finally:
        loop.stop()
    assert loop.kernel.process_id is None                 # its child ended with it


def test_the_kernel_ends_when_its_parent_is_killed(tmp_path):
    """A parent killed outright (no atexit, no close) leaves no child: the child reads
    its pipe's end of file and ends."""
    script = tmp_path / "parent.py"
    script.write_text(textwrap.dedent("""
        import sys, time
        from sounding_ros.tracking.worker_kernel import KernelProcess
        from sounding_ros.vehicle.rocket import load_rocket
        if __name__ == "__main__":
            k = KernelProcess(load_rocket("paper"), "motor")
            k.call("restart_spread")               # the child is up and serving
            print(k.process_id, flush=True)
            time.sleep(600)
    """))
    import select
    parent = subprocess.Popen([sys.executable, str(script)], stdout=subprocess.PIPE,
                              text=True)
    try:
        ready, _, _ = select.select([parent.stdout], [], [], 120.0)
        assert ready, "the parent never said its child's pid"
        child = int(parent.stdout.readline())
        parent.kill()
        parent.wait(timeout=60)

        def gone():
            try:
                os.kill(child, 0)
            except ProcessLookupError:
                return True
            # a zombie (reparented, not yet reaped) has ended as well
            try:
                with open(f"/proc/{child}/stat") as fh:
                    return fh.read().split(")")[-1].split()[0] == "Z"
            except FileNotFoundError:
                return True
            return False
        _until(gone, f"the child {child} ending after its parent", 60.0)
    finally:
        if parent.poll() is None:
            parent.kill()


class _DiesInTheChild(str):
    """A body name whose unpickling ends the process that unpickles it (exit code 3):
    a kernel process that dies as it starts, every time; this process never unpickles
    it (a kernel here takes it as it is)."""

    def __reduce__(self):
        return (os._exit, (3,))


def test_a_kernel_process_that_keeps_dying_is_given_up_for_this_process(flight):
    from sounding_ros.ros.tracker_loop import FALLBACK_AFTER
    rocket, env, mission = flight
    rng = load_range(sr.paths.config_dir() / "range.yaml")
    core = TrackerCore(rocket, env, rng, launcher_deg=(ELEVATION_DEG, AZIMUTH_DEG))
    sink = _Sink()
    # (the waits between the tries from 10 ms, not the node's 0.5 s: the test's time)
    loop = FallWorker(core, KernelProcess(rocket, _DiesInTheChild("motor")), sink, 0.0, 0.2,
                      retry_s=0.01)
    loop.start()
    a = mission.ascent
    try:
        for t in np.arange(0.5, 10.0, 0.1):
            p = [float(np.interp(t, a.time_s, a.state[:, k])) for k in range(3)]
            lat, lon, h = env.enu_to_latlon(*p)
            core.update(Measurement(float(t), "gnss", (float(lat), float(lon), float(h)),
                                    4.0 * np.eye(3)), now_s=float(t))
        _until(lambda: isinstance(loop.kernel, LocalKernel), "the fallback to this process")
        died = [t for k, t in sink.errors if k == "worker_process_died"]
        assert len(died) == FALLBACK_AFTER, sink.errors
        assert "exit code 3" in died[0], died[0]
        assert "from now on" in died[-1] and "from now on" not in died[-2]
        loop.wake()
        _until(lambda: core.fall is not None, "a fall in this process")
        _until(lambda: sink.plans, "the plan flown in this process")
        assert sink.plans[-1].ok
    finally:
        loop.stop()
