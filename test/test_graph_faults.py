"""Faults on the live graph (real processes, real DDS): overload, and peers that go away
and come back."""

from __future__ import annotations

import os
import signal
import threading
import time

import pytest

pytestmark = [pytest.mark.ros, pytest.mark.slow]


def _request(**kw):
    from sounding_ros_interfaces.srv import SimulateTrajectory

    from sounding_ros.env.site import LaunchSite
    from sounding_ros.io.winds import load_wind
    from sounding_ros.ros.convert import wind_to_msg
    return SimulateTrajectory.Request(wind=wind_to_msg(load_wind("profile_a"), LaunchSite()),
                                      **kw)


def test_overload_answers_busy_at_once_and_loses_no_request(ros_graph):
    """1,500 requests in flight at once on a simulator that computes one and queues two:
    every request is answered, either computed or refused as busy, saying why, without
    being computed. (How soon: bench/bench_busy.py; speed is not a test's to judge.)"""
    from sounding_ros_interfaces.msg import Status
    from sounding_ros_interfaces.srv import SimulateTrajectory

    from sounding_ros.ros.qos import SIMULATE_SERVICE, STATUS
    n = 1500
    status = ros_graph.probe.subscribe(Status, "/trajectory_simulator/status", STATUS)
    ros_graph.start("trajectory_simulator", name="trajectory_simulator",
                    params={"threads": 1, "queue_depth": 2})
    # matched both ways before the burst (GraphProbe.handshake): an answer sent before
    # is lost, and the count below would miss it
    ros_graph.probe.handshake(SimulateTrajectory, SIMULATE_SERVICE, timeout=120)
    client = ros_graph.probe.client(SimulateTrajectory, SIMULATE_SERVICE)
    req = _request(elevation_deg=85.0, azimuth_deg=0.0, ascent_only=True)
    done = threading.Semaphore(0)
    futures = []
    for _ in range(n):
        f = client.call_async(req)
        f.add_done_callback(lambda _f: done.release())
        futures.append(f)
    deadline = time.monotonic() + 240
    for i in range(n):
        if not done.acquire(timeout=max(0.0, deadline - time.monotonic())):
            break
    results = [f.result() for f in futures if f.done()]
    assert len(results) == n, f"{n - len(results)} of {n} requests never answered"
    busy = [r for r in results if r.busy]
    served = [r for r in results if not r.busy]
    assert busy and served, (len(busy), len(served))
    assert all(r.success for r in served), {r.message for r in served if not r.success}
    assert all(not r.success and "busy: 3 requests in flight" in r.message for r in busy)
    # refused, not computed: a busy answer names no rocket flown nor wind kept
    assert all(not r.rocket_id and not r.wind_id for r in busy)
    assert all(r.rocket_id and r.wind_id for r in served)
    msg = ros_graph.take(status, timeout=10, where=lambda m: m.state == "busy")
    assert msg.level == Status.WARN


def test_the_compensator_asks_again_when_the_simulator_is_busy(ros_graph,
                                                               module_weighting_cache):
    """A simulator that takes one request at a time and queues none answers most of the
    compensator's parallel evaluations busy; the compensator asks again and solves."""
    from sounding_ros_interfaces.msg import LaunchSolution, Status

    from sounding_ros.ros.qos import LATCHED, LAUNCH_SOLUTION_TOPIC, STATUS
    status = ros_graph.probe.subscribe(Status, "/wind_compensator/status", STATUS)
    solutions = ros_graph.probe.subscribe(LaunchSolution, LAUNCH_SOLUTION_TOPIC, LATCHED)
    ros_graph.start("trajectory_simulator", name="trajectory_simulator",
                    params={"threads": 1, "queue_depth": 0})
    ros_graph.start("wind_profile_publisher", name="wind_profile_publisher",
                    params={"wind": "profile_a"})
    ros_graph.start("wind_compensator", name="wind_compensator", params={"threads": 4})
    sol = ros_graph.take(solutions, timeout=240)
    assert sol.success and abs(sol.residual_m) < 10.0, sol.message
    msg = ros_graph.take(status, timeout=10, where=lambda m: m.state == "solved")
    assert "busy answers asked again" in msg.message, msg.message


def _gone(name):
    # "(gone N s)": lost after being seen, not the "(not seen yet)" of a node's start
    return lambda m: f"waiting for: {name} (gone" in m.message and m.level >= 1


def _back(name):
    return lambda m: name not in m.message and m.level == 0


@pytest.mark.parametrize("how", ["sigint", "kill9"])
def test_peers_going_away_and_coming_back_are_reported(ros_graph, module_weighting_cache,
                                                       how):
    """The compensator says when the simulator service or the wind publisher goes away
    and when it comes back; the predictor says so of the compensator."""
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
    from sounding_ros_interfaces.msg import Status

    from sounding_ros.ros.qos import DIAGNOSTICS, STATUS
    comp_status = ros_graph.probe.subscribe(Status, "/wind_compensator/status", STATUS)
    diagnostics = ros_graph.probe.subscribe(DiagnosticArray, "/diagnostics", DIAGNOSTICS)
    pred_status = ros_graph.probe.subscribe(Status, "/recovery_predictor/status", STATUS)
    sim = ros_graph.start("trajectory_simulator", name="trajectory_simulator")
    ros_graph.start("wind_profile_publisher", name="wind_profile_publisher",
                    params={"wind": "profile_a"})
    comp = ros_graph.start("wind_compensator", name="wind_compensator")
    pred = ros_graph.start("recovery_predictor", name="recovery_predictor",
                           params={"samples": 5})
    ros_graph.take(comp_status, timeout=240, where=lambda m: m.state == "solved"
                   and m.level == 0)

    def stop(proc):
        if how == "kill9":
            proc.kill()
            proc.expected_returncodes = (-9,)
        else:
            assert proc.stop(timeout=20) == 0

    t0 = time.monotonic()
    stop(sim)
    ros_graph.take(comp_status, timeout=60, where=_gone("service /trajectory/simulate"))
    lost_s = time.monotonic() - t0

    def diag(node, level, key, value=""):
        def match(arr):
            return any(st.name == node and st.level == level and any(
                kv.key == key and kv.value.startswith(value) for kv in st.values)
                for st in arr.status)
        return match
    # the standard tools see it too: WARN on /diagnostics, with what it waits for (the
    # queue also holds the node's start, when it had seen nothing yet: "gone" only)
    arr = ros_graph.take(diagnostics, timeout=10, where=diag(
        "/wind_compensator", DiagnosticStatus.WARN,
        "waiting for service /trajectory/simulate", "gone"))
    st = next(x for x in arr.status if x.name == "/wind_compensator")
    keys = {kv.key for kv in st.values}
    assert {"state", "requests_served", "errors", "age of wind profile (s)"} <= keys, keys
    ros_graph.start("trajectory_simulator", name="trajectory_simulator_2")
    ros_graph.take(comp_status, timeout=120, where=_back("/trajectory/simulate"))
    ros_graph.take(diagnostics, timeout=10, where=diag(
        "/wind_compensator", DiagnosticStatus.OK, "age of wind profile (s)"))
    t0 = time.monotonic()
    stop(comp)
    ros_graph.take(pred_status, timeout=60,
                   where=_gone("a publisher of /mission/launch_solution"))
    pred_lost_s = time.monotonic() - t0
    ros_graph.start("wind_compensator", name="wind_compensator_2")
    ros_graph.take(pred_status, timeout=120, where=_back("/mission/launch_solution"))
    print(f"{how}: simulator loss seen in {lost_s:.1f} s, compensator loss in "
          f"{pred_lost_s:.1f} s")
    # Seen by config/dds's discovery lease, not by Fast DDS's default one. With the
    # profile: the 3 s lease runs out at most 3 s after the kill (it counts from the
    # last message received), PeerWatch polls every 0.5 s and publishes at once:
    # ~3.5 s plus the scheduling of a busy machine (5.04 s seen once, in a full-suite
    # run on 2 cores); a SIGINT says goodbye at once. Without it, Fast DDS's default
    # lease (20 s, announced every 3 s: a last message at most 3 s before the kill)
    # drops a killed peer no sooner than 20 - 3 = 17 s after the kill: that is the
    # bound, and the slack for scheduling is the 13.5 s between the two.
    default_lease_s, default_announcement_s = 20.0, 3.0
    bound_s = default_lease_s - default_announcement_s
    assert lost_s < bound_s and pred_lost_s < bound_s, (lost_s, pred_lost_s)
    # the returns were seen by the nodes themselves (their logs say so)
    assert "peer back: service /trajectory/simulate" in comp.log()
    pred.wait_for_log(r"peer back: a publisher of /mission/launch_solution", timeout=10)
    ros_graph.graph.processes[-1].wait_for_log(r"launch solution", timeout=60)


def _set_params(g, node: str, **values):
    """rcl_interfaces/srv/SetParameters on ``node``; the results (successful, reason)."""
    from rcl_interfaces.msg import Parameter
    from rcl_interfaces.srv import SetParameters
    from rclpy.parameter import Parameter as P
    req = SetParameters.Request(parameters=[
        Parameter(name=k, value=P(k, value=v).get_parameter_value())
        for k, v in values.items()])
    return g.probe.call(SetParameters, f"/{node}/set_parameters", req, timeout=60).results


#: the compensator's service_timeout_s in the fail-over test: far beyond the test's own
#: waits, so that a compensator that waits out the request in flight fails the test
FAILOVER_SERVICE_TIMEOUT_S = 600.0


@pytest.mark.parametrize("then", ["new_wind", "same_wind"])
def test_a_simulator_killed_mid_solution_fails_over_at_once(ros_graph, tmp_path, then):
    """kill -9 of the simulator while the compensator waits on its answers: the requests
    in flight fail over as soon as the graph says the simulator is gone (not after
    service_timeout_s), the compensator says so on ~/status and /diagnostics, and once a
    simulator serves again the solution goes on there, the winds sent again (a restarted
    simulator knows no wind_id). ``new_wind``: a new wind comes, the new simulator is
    started once the old one is seen gone (its lease ran out), and the new wind is
    solved; ``same_wind``: the new simulator is started at once (seen before the old
    one's lease runs out) and the solution under way goes on."""
    from diagnostic_msgs.msg import DiagnosticArray
    from sounding_ros_interfaces.msg import LaunchSolution, Status
    from sounding_ros_interfaces.srv import SimulateTrajectory

    from sounding_ros.ros.qos import (
        DIAGNOSTICS,
        LATCHED,
        LAUNCH_SOLUTION_TOPIC,
        SIMULATE_SERVICE,
        STATUS,
    )
    status = ros_graph.probe.subscribe(Status, "/wind_compensator/status", STATUS)
    diagnostics = ros_graph.probe.subscribe(DiagnosticArray, "/diagnostics", DIAGNOSTICS)
    solutions = ros_graph.probe.subscribe(LaunchSolution, LAUNCH_SOLUTION_TOPIC, LATCHED)
    sim = ros_graph.start("trajectory_simulator", name="trajectory_simulator")
    # an empty weighting cache: the solution flies the weighting curve first (seconds of
    # simulations), so the simulator is stopped in the middle of it
    comp = ros_graph.start("wind_compensator", name="wind_compensator",
                           params={"service_timeout_s": FAILOVER_SERVICE_TIMEOUT_S},
                           env={"SOUNDING_CACHE_DIR": str(tmp_path / "fresh-cache")})
    ros_graph.take(status, timeout=60, where=lambda m: m.state == "waiting")
    ros_graph.probe.wait_for_service(SimulateTrajectory, SIMULATE_SERVICE, timeout=120)
    ros_graph.start("wind_profile_publisher", name="wind_profile_publisher",
                    params={"wind": "profile_a"})
    ros_graph.take(status, timeout=120, where=lambda m: m.state == "computing")
    # frozen first: from here on nothing it was asked is answered, so the solution is
    # left waiting on it whatever this machine's speed; then killed, as a crash
    os.kill(sim.pid, signal.SIGSTOP)
    sim.kill()
    sim.expected_returncodes = (-9,)
    t_kill = time.monotonic()
    wanted = "profile_a"
    if then == "new_wind":
        wanted = "profile_c"
        assert all(r.successful for r in _set_params(ros_graph, "wind_profile_publisher",
                                                     wind="profile_c"))
        ros_graph.take(status, timeout=60, where=_gone("service /trajectory/simulate"))
    ros_graph.start("trajectory_simulator", name="trajectory_simulator_2")
    t_restart = time.monotonic()
    # A compensator that waits the request in flight out answers no sooner than
    # service_timeout_s (600 s) after the kill. This one fails over when the graph drops
    # the killed simulator (its 3 s discovery lease, config/dds, or sooner: when the new
    # simulator is seen first) and solves on the new one: seconds. The wait below,
    # 0.4 * service_timeout_s = 240 s (the wait for any solution in this file), tells
    # the two apart on any machine the suite runs on.
    sol = ros_graph.take(solutions, timeout=0.4 * FAILOVER_SERVICE_TIMEOUT_S,
                         where=lambda m: wanted in m.wind.provenance)
    t_solved = time.monotonic()
    assert t_solved - t_kill < FAILOVER_SERVICE_TIMEOUT_S
    assert sol.success and abs(sol.residual_m) < 10.0, sol.message
    # reported: gone (the requests in flight failed over), then back after N s, in its
    # log, on /diagnostics (every second) and in the solution's status (latched); the
    # moments between, a few ms apart, may pass a depth-1 status reader by
    comp.wait_for_log(r"simulator_lost: /trajectory/simulate went away mid-solution: "
                      r"the requests in flight failed over", timeout=10)
    comp.wait_for_log(r"simulator back after [0-9.]+ s", timeout=10)

    def diag(arr):
        return any(st.name == "/wind_compensator" and any(
            kv.key == "simulator back after (s)" for kv in st.values) for st in arr.status)
    arr = ros_graph.take(diagnostics, timeout=10, where=diag)
    st = next(x for x in arr.status if x.name == "/wind_compensator")
    values = {kv.key: kv.value for kv in st.values}
    assert int(values["simulator failovers"]) >= 1, values
    solved = ros_graph.take(status, timeout=10, where=lambda m: m.state == "solved")
    assert solved.level == Status.OK, solved.message
    assert "the simulator was lost mid-solution and back after" in solved.message
    print(f"{then}: killed; new simulator started {t_restart - t_kill:.1f} s later; "
          f"solved {t_solved - t_restart:.1f} s after that ({t_solved - t_kill:.1f} s "
          f"after the kill); {solved.message!r}")


def _wait_future(future, timeout: float):
    done = threading.Event()
    future.add_done_callback(lambda _f: done.set())
    assert done.wait(timeout), f"no answer in {timeout} s"
    return future.result()


def test_the_compensate_action_gives_feedback_a_result_and_can_be_cancelled(
        ros_graph, tmp_path):
    from action_msgs.msg import GoalStatus
    from sounding_ros_interfaces.action import Compensate
    from sounding_ros_interfaces.msg import LaunchSolution

    from sounding_ros.ros.actions import SafeActionClient as ActionClient
    from sounding_ros.ros.qos import LATCHED
    bag = tmp_path / "bag"
    rec = ros_graph.start("mission_recorder", name="mission_recorder",
                          params={"output": str(bag)})
    sim = ros_graph.start("trajectory_simulator", name="trajectory_simulator")
    ros_graph.start("wind_profile_publisher", name="wind_profile_publisher",
                    params={"wind": "profile_a"})
    # an empty weighting cache: each goal computes the factors (many simulations)
    ros_graph.start("wind_compensator", name="wind_compensator",
                    env={"SOUNDING_CACHE_DIR": str(tmp_path / "cache")})
    sols = ros_graph.probe.subscribe(LaunchSolution, "/mission/launch_solution", LATCHED)
    ros_graph.take(sols, timeout=240)            # the wind's own solution, first
    client = ActionClient(ros_graph.probe.node, Compensate, "/mission/compensate")
    assert client.wait_for_server(timeout_sec=30)
    feedback = []
    first = threading.Event()

    def on_feedback(fb) -> None:
        feedback.append(fb.feedback)
        first.set()
    goal = Compensate.Goal(target_altitude_m=66500.0)
    handle = _wait_future(client.send_goal_async(goal, feedback_callback=on_feedback), 30)
    assert handle.accepted
    # the recorder is frozen (SIGSTOP) during the goal, as a process starved on a busy
    # host, until three more feedbacks have come or for at most 1.5 s: under the 3 s
    # discovery lease (config/dds) after which its peers would drop it. On a host so
    # busy that no feedback came in a window, it runs again until the next feedback and
    # is frozen anew (at most five windows). It must still get every feedback.
    assert first.wait(60)
    result = handle.get_result_async()
    during = 0
    for _ in range(5):
        before = len(feedback)
        os.kill(rec.pid, signal.SIGSTOP)
        try:
            deadline = time.monotonic() + 1.5
            while len(feedback) - before < 3 and time.monotonic() < deadline:
                time.sleep(0.01)
            during = len(feedback) - before
        finally:
            os.kill(rec.pid, signal.SIGCONT)
        if during or result.done():
            break
        deadline = time.monotonic() + 60.0      # the goal goes on: its next feedback
        while len(feedback) == before and not result.done() \
                and time.monotonic() < deadline:
            time.sleep(0.01)
    # not vacuous: feedback was published while the recorder could not take it
    assert during >= 1, "no feedback while the recorder was frozen, in five windows"
    res = _wait_future(result, 240)
    assert res.status == GoalStatus.STATUS_SUCCEEDED, res.result.solution.message
    sol = res.result.solution
    assert sol.success and abs(sol.altitude_at_target_q_after_m - 66500.0) < 1.0
    phases = [f.phase for f in feedback]
    assert {"weighting", "preliminary", "pattern search", "final flight"} <= set(phases)
    counts = [f.simulations for f in feedback]
    assert counts == sorted(counts) and counts[-1] >= sol.simulations - 1
    # the latched topic keeps the latest result for late joiners
    late = ros_graph.probe.subscribe(LaunchSolution, "/mission/launch_solution", LATCHED)
    assert ros_graph.take(late, timeout=10).target_altitude_m == pytest.approx(66500.0)
    # cancelled in the middle: the goal ends CANCELED, nothing is published for it. The
    # simulator is frozen before the goal is sent and until the cancel is accepted, so
    # the goal cannot finish first however fast the machine, or however late the
    # client's feedback (a starved client once got the first feedback after the goal's
    # whole 1.4 s). A freeze past the 3 s lease only makes the compensator wait for the
    # simulator to come back; the goal still cannot end before the cancel.
    fresh = Compensate.Goal(target_altitude_m=66300.0, target_q_pa=12.0)
    os.kill(sim.pid, signal.SIGSTOP)
    try:
        handle = _wait_future(client.send_goal_async(fresh), 30)
        assert handle.accepted
        cancel = _wait_future(handle.cancel_goal_async(), 30)
        assert len(cancel.goals_canceling) == 1, cancel
    finally:
        os.kill(sim.pid, signal.SIGCONT)
    res = _wait_future(handle.get_result_async(), 120)
    assert res.status == GoalStatus.STATUS_CANCELED, res.status
    assert not res.result.solution.success and "cancel" in res.result.solution.message
    # a goal with a damaged wind is aborted with the reason
    from sounding_ros_interfaces.msg import WindLayer
    bad = Compensate.Goal()
    bad.wind.header.frame_id = "enu"
    bad.wind.layers = [WindLayer(altitude_m=float("nan"))]
    handle = _wait_future(client.send_goal_async(bad), 30)
    res = _wait_future(handle.get_result_async(), 60)
    assert res.status == GoalStatus.STATUS_ABORTED
    assert "bad goal" in res.result.solution.message, res.result.solution.message
    client.destroy()
    ros_graph.expect_errors("wind_compensator", r"compensate goal ended")
    # the recording holds the action's feedback and status topics, with their schemas
    # (the recorder, frozen through the first goal, catches up first)
    ros_graph.recorded({"/mission/compensate/_action/feedback": len(feedback),
                        "/mission/compensate/_action/status": 1})
    assert rec.stop() == 0
    from sounding_ros.io.recording import read_recording
    got = read_recording(next(bag.glob("*.mcap")))
    chans = {c.topic: c for c in got.channels.values()}
    fb = chans["/mission/compensate/_action/feedback"]
    schema = got.schemas[fb.schema_id]
    assert schema.name == "sounding_ros_interfaces/action/Compensate_FeedbackMessage"
    assert b"residual_m" in bytes(schema.data) and b"goal_id" in bytes(schema.data)
    recorded = [m for m in got.messages if m.channel_id == fb.id]
    assert len(feedback) > 20 and len(recorded) >= len(feedback), (len(recorded), len(feedback))


def test_the_disperse_action_reports_samples_and_eta_and_can_be_cancelled(ros_graph):
    from action_msgs.msg import GoalStatus
    from sounding_ros_interfaces.action import Disperse
    from sounding_ros_interfaces.msg import LandingDispersion, LaunchSolution

    from sounding_ros.ros.actions import SafeActionClient as ActionClient
    from sounding_ros.ros.qos import LATCHED
    ros_graph.start("trajectory_simulator", name="trajectory_simulator")
    ros_graph.start("wind_profile_publisher", name="wind_profile_publisher",
                    params={"wind": "profile_a"})
    ros_graph.start("wind_compensator", name="wind_compensator")
    ros_graph.start("recovery_predictor", name="recovery_predictor",
                    params={"samples": 8, "workers": 1})
    sols = ros_graph.probe.subscribe(LaunchSolution, "/mission/launch_solution", LATCHED)
    disps = ros_graph.probe.subscribe(LandingDispersion, "/recovery/landing_dispersion",
                                      LATCHED)
    ros_graph.take(sols, timeout=240)
    ros_graph.take(disps, timeout=240)          # the solution's own dispersion, first
    client = ActionClient(ros_graph.probe.node, Disperse, "/recovery/disperse")
    assert client.wait_for_server(timeout_sec=30)
    feedback = []
    handle = _wait_future(client.send_goal_async(
        Disperse.Goal(samples=30, seed=7),
        feedback_callback=lambda fb: feedback.append(fb.feedback)), 30)
    res = _wait_future(handle.get_result_async(), 240)
    assert res.status == GoalStatus.STATUS_SUCCEEDED, res.result.message
    d = res.result.dispersion
    assert d.samples == 30 and d.seed == 7
    assert feedback and feedback[-1].samples_done == 30
    done = [f.samples_done for f in feedback]
    assert done == sorted(done) and all(f.samples_total == 30 for f in feedback)
    assert all(f.eta_s >= 0.0 for f in feedback if f.samples_done)
    # the running statistics: the last feedback's are those of the whole result
    last = {b.body: b for b in feedback[-1].bodies}
    assert set(last) == {"sonde", "motor"}
    for body in (d.sonde, d.motor):
        run = last[body.body]
        assert run.mean.east_m == pytest.approx(body.mean.east_m, rel=1e-9)
        assert run.mean.north_m == pytest.approx(body.mean.north_m, rel=1e-9)
        assert list(run.covariance_m2) == pytest.approx(list(body.covariance_m2), rel=1e-9)
        assert [e.semi_major_m for e in run.ellipses] == pytest.approx(
            [e.semi_major_m for e in body.ellipses], rel=1e-9)
        assert run.cep90_m == pytest.approx(body.cep90_m, rel=1e-9)
    late = ros_graph.probe.subscribe(LandingDispersion, "/recovery/landing_dispersion",
                                     LATCHED)
    assert ros_graph.take(late, timeout=10).seed == 7      # latched for late joiners
    # a long one, cancelled once it has started
    started = threading.Event()
    handle = _wait_future(client.send_goal_async(
        Disperse.Goal(samples=2000, seed=9), feedback_callback=lambda fb: started.set()),
        30)
    assert started.wait(120)
    _wait_future(handle.cancel_goal_async(), 30)
    res = _wait_future(handle.get_result_async(), 120)
    assert res.status == GoalStatus.STATUS_CANCELED, (res.status, res.result.message)
    handle = _wait_future(client.send_goal_async(Disperse.Goal(samples=50_000)), 30)
    res = _wait_future(handle.get_result_async(), 30)
    assert res.status == GoalStatus.STATUS_ABORTED and "50000" in res.result.message
    client.destroy()
    ros_graph.expect_errors("recovery_predictor", r"disperse goal ended")


def _children(pid: int) -> dict[int, str]:
    """pid -> command line of the direct children of ``pid`` (from /proc)."""
    import os
    out = {}
    for d in os.listdir("/proc"):
        if not d.isdigit():
            continue
        try:
            with open(f"/proc/{d}/stat") as fh:
                ppid = int(fh.read().rsplit(")", 1)[1].split()[1])
            if ppid == pid:
                with open(f"/proc/{d}/cmdline", "rb") as fh:
                    out[int(d)] = fh.read().replace(b"\0", b" ").decode(errors="replace")
        except (OSError, ValueError, IndexError):
            continue
    return out


def test_the_main_job_names_a_node_killed_mid_mission_at_its_next_look(tmp_path):
    """kill -9 of the predictor while the main job waits for the dispersion: the main
    job says which node died, with its exit code, at its next look at its processes,
    and exits non-zero."""
    import os
    import signal
    import subprocess
    import sys

    from harness import next_domain_id

    from sounding_ros.app.processes import local_dds_env
    proc = subprocess.Popen(
        [sys.executable, "-c", "from sounding_ros.app.cli import main; "
         "raise SystemExit(main())", "mission", "--samples", "5000", "--out",
         str(tmp_path / "run"), "--timeout-s", "300"], stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT, text=True, env=local_dds_env(next_domain_id()))
    lines = []
    try:
        for line in proc.stdout:
            lines.append(line)
            if "waiting for the landing dispersion" in line:
                break
        kids = {pid: cmd for pid, cmd in _children(proc.pid).items()
                if "recovery_predictor" in cmd}
        assert kids, "".join(lines)
        t0 = time.monotonic()
        os.kill(next(iter(kids)), signal.SIGKILL)
        for line in proc.stdout:
            lines.append(line)
            if "node recovery_predictor died" in line:
                break
        seen = time.monotonic() - t0
        rest, _ = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(30)
    text = "".join(lines) + rest
    assert "node recovery_predictor died (exit code -9)" in text, text[-3000:]
    # The job looks at its processes every _WATCH_PERIOD_S (0.5 s) between waits on
    # the probe, so it names the death within one period plus one probe wait of at
    # most the same period. Ten periods (5 s) leave the rest for a starved host to
    # schedule the job and the reaped child: a job that did not look (and waited out
    # its 300 s timeout for the dispersion) fails by two orders of magnitude.
    from sounding_ros.app.mission import _WATCH_PERIOD_S
    assert seen < 10 * _WATCH_PERIOD_S, seen
    assert proc.returncode != 0


def test_a_compensator_stopped_under_a_running_goal_exits_quietly(ros_graph, tmp_path):
    """SIGINT to the compensator while a compensate goal runs (as a range's launch
    system stops a graph): it exits 0, says the goal ended by its shutdown, and logs no
    error or traceback (its feedback publisher was already gone: rclpy's action server
    logged 'Error raised in execute callback ... feedback publisher is invalid')."""
    from sounding_ros_interfaces.action import Compensate
    from sounding_ros_interfaces.msg import LaunchSolution

    from sounding_ros.ros.actions import SafeActionClient as ActionClient
    from sounding_ros.ros.qos import LATCHED
    sim = ros_graph.start("trajectory_simulator", name="trajectory_simulator")
    ros_graph.start("wind_profile_publisher", name="wind_profile_publisher",
                    params={"wind": "profile_a"})
    comp = ros_graph.start("wind_compensator", name="wind_compensator",
                           env={"SOUNDING_CACHE_DIR": str(tmp_path / "cache")})
    sols = ros_graph.probe.subscribe(LaunchSolution, "/mission/launch_solution", LATCHED)
    ros_graph.take(sols, timeout=240)            # the wind's own solution, first
    client = ActionClient(ros_graph.probe.node, Compensate, "/mission/compensate")
    assert client.wait_for_server(timeout_sec=60)
    first = threading.Event()

    def freeze_on_first(fb) -> None:      # the goal then waits on the simulator
        if not first.is_set():
            os.kill(sim.pid, signal.SIGSTOP)
            first.set()
    try:
        handle = _wait_future(client.send_goal_async(
            Compensate.Goal(target_altitude_m=66400.0, target_q_pa=11.0),
            feedback_callback=freeze_on_first), 30)
        assert handle.accepted and first.wait(120)
        assert comp.stop() == 0, comp.log()[-3000:]
    finally:
        os.kill(sim.pid, signal.SIGCONT)
    client.destroy()
    assert not comp.error_lines(), comp.error_lines()
    assert "a compensate goal ended by the node's shutdown" in comp.log(), \
        comp.log()[-3000:]
