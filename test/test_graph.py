"""The mission graph as separate processes over real DDS (launch_testing-style)."""

from __future__ import annotations

import json
import math
import re
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

pytestmark = [pytest.mark.ros, pytest.mark.slow]

TARGET_M = 66000.0


@pytest.fixture(scope="module", autouse=True)
def shared_weighting_cache(module_weighting_cache):
    """One weighting-factor cache for the module: the first solve computes it."""
    return module_weighting_cache


def _types():
    from sounding_ros_interfaces.msg import LaunchSolution, Status, WindProfile
    from sounding_ros_interfaces.srv import SimulateTrajectory
    return LaunchSolution, Status, WindProfile, SimulateTrajectory


def start_core(g, wind="profile_a", recorder=None, compensator=True, **wind_params):
    """The simulator, the wind publisher and the compensator (and a recorder)."""
    procs = {}
    if recorder is not None:
        procs["rec"] = g.start("mission_recorder", name="mission_recorder",
                               params={"output": str(recorder)})
    procs["sim"] = g.start("trajectory_simulator", name="trajectory_simulator")
    procs["wind"] = g.start("wind_profile_publisher", name="wind_profile_publisher",
                            params={"wind": wind, **wind_params})
    if compensator:
        procs["comp"] = g.start("wind_compensator", name="wind_compensator")
    return procs


def take_solution(g, timeout=180.0, where=None):
    from sounding_ros.ros.qos import LATCHED, LAUNCH_SOLUTION_TOPIC
    LaunchSolution = _types()[0]
    q = g.probe.subscribe(LaunchSolution, LAUNCH_SOLUTION_TOPIC, LATCHED)
    return g.take(q, timeout=timeout, where=where)


def test_full_graph_solution_and_recording(ros_graph, tmp_path):
    """The default mission: a solution within 1 m, the dispersion with every sample's
    descent mode, the launch verdict, and the recording holds it all."""
    from rosbags.highlevel import AnyReader
    from sounding_ros_interfaces.msg import LandingDispersion, LaunchVerdict

    from sounding_ros.ros.qos import DISPERSION_TOPIC, LATCHED, VERDICT_TOPIC
    bag = tmp_path / "bag"
    start_core(ros_graph, recorder=bag)
    ros_graph.start("recovery_predictor", name="recovery_predictor",
                    params={"samples": 24, "workers": 2})
    dispersions = ros_graph.probe.subscribe(LandingDispersion, DISPERSION_TOPIC, LATCHED)
    verdicts = ros_graph.probe.subscribe(LaunchVerdict, VERDICT_TOPIC, LATCHED)
    from sensor_msgs.msg import NavSatFix
    from visualization_msgs.msg import Marker, MarkerArray
    fixes = ros_graph.probe.subscribe(NavSatFix, "/recovery/sonde/mean_fix", LATCHED)
    nominal_fixes = ros_graph.probe.subscribe(NavSatFix, "/recovery/motor/nominal_fix",
                                              LATCHED)
    markers = ros_graph.probe.subscribe(MarkerArray, "/recovery/markers", LATCHED)
    from foxglove_msgs.msg import GeoJSON
    geojson = ros_graph.probe.subscribe(GeoJSON, "/recovery/landing_geojson", LATCHED)
    from diagnostic_msgs.msg import DiagnosticArray

    from sounding_ros.ros.qos import DIAGNOSTICS
    diagnostics = ros_graph.probe.subscribe(DiagnosticArray, "/diagnostics", DIAGNOSTICS)
    sol = take_solution(ros_graph)
    assert sol.success, sol.message
    assert abs(sol.altitude_at_target_q_after_m - TARGET_M) < 1.0
    assert abs(sol.altitude_at_target_q_before_m - TARGET_M) > 10.0
    assert sol.simulations > 0 and sol.wall_time_s > 0.0
    # the solution's simulations and the report's two reference flights, counted apart
    assert sol.report_simulations == 2
    served = sol.simulations + sol.report_simulations
    # the wind crossed to the simulator once (with the weighting curve's standard-air
    # one): every other request named it by its wind_id. The simulator is this graph's
    # only client's, so once it says it served all of them it has served no more.
    def sim_counts(arr):
        st = next((s for s in arr.status if s.name == "/trajectory_simulator"), None)
        kv = {v.key: v.value for v in st.values} if st is not None else {}
        return kv if int(kv.get("requests_served", 0)) >= served else None
    kv = sim_counts(ros_graph.take(diagnostics, timeout=30, where=sim_counts))
    assert int(kv["requests_served"]) == served
    assert int(kv["winds_received"]) + int(kv["winds_reused"]) == served
    assert int(kv["winds_reused"]) >= 1 and int(kv["winds_unknown"]) == 0
    assert len(sol.wind.layers) == 32
    assert not math.isnan(sol.trajectory.sonde_landing.latitude_deg)
    disp = ros_graph.take(dispersions, timeout=240)
    assert disp.samples == 24 and disp.elevation_deg == sol.elevation_deg
    assert list(sol.trajectory.body_names) == ["sonde", "motor"]
    assert [b.body for b in disp.bodies] == ["sonde", "motor"]
    assert disp.bodies[0].cep50_m == disp.sonde.cep50_m
    for body in (disp.sonde, disp.motor):
        assert len(body.sample_east_m) == disp.samples - disp.failed_samples
        assert [e.sigma for e in body.ellipses] == [1.0, 2.0, 3.0]
        assert body.ellipses[0].semi_major_m >= body.ellipses[0].semi_minor_m > 0.0
    # the README shows this very output: its launch solution and flight stay current
    from sounding_ros.app.mission import format_solution
    readme = (Path(__file__).resolve().parents[1] / "README.md").read_text()
    shown = readme[readme.index("```\nLAUNCH SOLUTION") + 4:
                   readme.index("\n\nLANDING DISPERSION  (200")].splitlines()
    printed = format_solution(sol).splitlines()[:len(shown)]

    def untimed(line):   # the time taken, and the simulations (fewer with a warm cache)
        line = re.sub(r"\d+ simulations", "<n> simulations", line)
        return re.sub(r", [0-9.]+ s( \(\+\d+ for the report\))?$", r", <t> s\1", line)
    assert [untimed(x) for x in printed] == [untimed(x) for x in shown]
    # the map and 3D tools' view of the same: fixes and markers
    fix = ros_graph.take(fixes, timeout=30)
    assert fix.latitude == pytest.approx(disp.sonde.mean.latitude_deg, abs=1e-9)
    assert fix.longitude == pytest.approx(disp.sonde.mean.longitude_deg, abs=1e-9)
    assert fix.position_covariance_type == NavSatFix.COVARIANCE_TYPE_KNOWN
    assert fix.position_covariance[0] == pytest.approx(disp.sonde.covariance_m2[0])
    nominal = ros_graph.take(nominal_fixes, timeout=30)
    assert nominal.latitude == pytest.approx(sol.trajectory.motor_landing.latitude_deg)
    arr = ros_graph.take(markers, timeout=30)
    by_ns = {}
    for m in arr.markers[1:]:
        by_ns.setdefault(m.ns, []).append(m)
        assert m.header.frame_id == "launcher_enu"
    assert len(by_ns["sonde/ellipses"]) == 3 and len(by_ns["motor/ellipses"]) == 3
    assert len(by_ns["sonde/samples"][0].points) == len(disp.sonde.sample_east_m)
    # the spent motor coasts on to the apogee after separation (z is up from the launcher)
    top = max(p.z for p in by_ns["motor/trajectory"][0].points)
    assert top == pytest.approx(sol.trajectory.apogee_altitude_m - 1000.0, rel=0.01)
    # it lands on the ground: in the launcher's tangent plane, the Earth's curvature
    # puts it d^2 / 2R below (sphere of the mean radius; d ~ 190 km: about 2.7 km)
    end = by_ns["sonde/trajectory"][0].points[-1]
    d2 = end.x ** 2 + end.y ** 2
    assert end.z == pytest.approx(-d2 / (2 * 6_371_000.0), rel=0.02)
    assert by_ns["safety_area"][0].type == Marker.LINE_STRIP
    # Foxglove's Map panel: the same landings as GeoJSON, each feature named and styled
    fc = json.loads(ros_graph.take(geojson, timeout=30).geojson)
    kinds = [f["properties"]["kind"] for f in fc["features"]]
    assert kinds.count("ellipse") == 6 and kinds.count("safety_area") == 1
    assert kinds.count("sample") == 2 * (disp.samples - disp.failed_samples)
    mean = next(f for f in fc["features"] if f["properties"]["kind"] == "mean"
                and f["properties"]["body"] == "sonde")
    assert mean["geometry"]["coordinates"] == pytest.approx(
        [disp.sonde.mean.longitude_deg, disp.sonde.mean.latitude_deg], abs=1e-9)
    assert all(f["properties"]["name"] and f["properties"]["style"]["color"]
               for f in fc["features"])
    # and the compensated flight's paths, from the solution's record: the sonde's ends
    # at the solution's sonde landing
    lines = {f["properties"]["body"]: f for f in fc["features"]
             if f["properties"]["kind"] == "track"}
    assert set(lines) == {"ascent", "sonde", "motor"}
    assert lines["sonde"]["geometry"]["coordinates"][-1][:2] == pytest.approx(
        [sol.trajectory.sonde_landing.longitude_deg,
         sol.trajectory.sonde_landing.latitude_deg], abs=1e-7)
    # every sample in its descent mode: the modes' counts add up to the samples
    _check_the_dispersions_modes(disp, fc)
    # the launch verdict on this solution and this dispersion, each criterion named
    _check_the_verdict(ros_graph.take(verdicts, timeout=60, where=lambda v: not {
        "dispersion", "launch_solution"} & set(v.reason_names)), sol, disp)
    ros_graph.take(diagnostics, timeout=30, where=_decision_diagnostics(sol))
    # once the recorder holds the results, stop it cleanly
    ros_graph.recorded({"/mission/launch_solution": 1, "/recovery/landing_dispersion": 1,
                         "/recovery/launch_verdict": 1,
                         "/recovery/markers": 1, "/recovery/sonde/mean_fix": 1,
                         "/recovery/landing_geojson": 1,
                         # each simulation's request and response (what a lagging
                         # recorder lost comes again at the writer's next heartbeat)
                         "/trajectory/simulate/_service_event": 2 * served})
    rec = ros_graph.graph.processes[0]
    assert rec.stop() == 0
    assert (bag / "metadata.yaml").exists()
    with AnyReader([bag]) as reader:
        topics = {c.topic: c for c in reader.connections}
        for t in ("/wind/profile", "/mission/launch_solution", "/rosout",
                  "/recovery/landing_dispersion", "/recovery_predictor/status",
                  "/trajectory/simulate/_service_event", "/wind_compensator/status",
                  "/trajectory_simulator/status", "/wind_profile_publisher/status",
                  "/recovery/markers", "/recovery/sonde/mean_fix",
                  "/recovery/motor/nominal_fix", "/diagnostics",
                  "/recovery/landing_geojson", "/recovery/launch_verdict"):
            assert t in topics, t
            assert topics[t].msgdef, t            # every channel has its schema
        # the type names Foxglove's Map panel recognises
        assert topics["/recovery/landing_geojson"].msgtype == "foxglove_msgs/msg/GeoJSON"
        assert topics["/recovery/sonde/mean_fix"].msgtype == "sensor_msgs/msg/NavSatFix"
        conn = topics["/mission/launch_solution"]
        msgs = [reader.deserialize(raw, conn.msgtype)
                for _, _, raw in reader.messages(connections=[conn])]
    assert len(msgs) == 1
    rec_sol = msgs[0]
    assert rec_sol.elevation_deg == sol.elevation_deg
    assert rec_sol.azimuth_deg == sol.azimuth_deg
    assert rec_sol.altitude_at_target_q_after_m == sol.altitude_at_target_q_after_m
    assert rec_sol.trajectory.sonde_landing.east_m == sol.trajectory.sonde_landing.east_m
    # service events: every request and response of the simulator was recorded
    assert topics["/trajectory/simulate/_service_event"].msgcount == 2 * served
    # ... and the solution's own wind (its 32 layers) crossed once: every other request
    # for it named its wind_id
    from mcap.reader import make_reader
    from rclpy.serialization import deserialize_message
    from service_msgs.msg import ServiceEventInfo

    from sounding_ros.ros.schemas import message_class
    event_type = message_class("sounding_ros_interfaces/srv/SimulateTrajectory_Event")
    requests = []
    with open(next(bag.glob("*.mcap")), "rb") as fh:
        for _, channel, message in make_reader(fh).iter_messages(
                topics=["/trajectory/simulate/_service_event"]):
            ev = deserialize_message(message.data, event_type)
            if ev.info.event_type == ServiceEventInfo.REQUEST_RECEIVED:
                requests.append(ev.request[0])
    # the compensation's simulations, then the report's two reference ascents
    assert len(sol.flights) == 3
    assert len(requests) == sol.simulations + sol.report_simulations
    assert sum(r.with_history for r in requests) == 3
    whole = [r for r in requests if len(r.wind.layers) == 32]
    calm = [r for r in whole if not any(x.wind_east_mps or x.wind_north_mps
                                        for x in r.wind.layers)]
    assert len(whole) == 2 and len(calm) == 1     # the solution's wind, its calm copy
    solution_id = next(r.wind_id for r in requests
                       if r.wind_id and not r.wind.layers
                       and r.elevation_deg == sol.elevation_deg)
    assert sum(r.wind_id == solution_id for r in requests) >= 3


def _cp(k: int, n: int) -> list[float]:
    """The exact (Clopper-Pearson) 95 % interval of k of n, from its definition."""
    from scipy.stats import beta
    return [0.0 if k == 0 else float(beta.ppf(0.025, k, n - k + 1)),
            1.0 if k == n else float(beta.ppf(0.975, k + 1, n - k))]


VERDICT_NAMES = ["probability_outside.sonde", "probability_outside.motor", "launcher_tilt",
                 "surface_wind", "compensation_residual", "wind_age"]


def _check_the_dispersions_modes(disp, fc):
    """Every sample is counted: the landed (in any mode) and those that could not be
    flown make the samples; each body's per-sample modes count to its mode counts, and
    the missions' (a sample's first non-nominal body mode) to the message's; each
    body's landings outside the shipped safety area (a latitude/longitude box, tested
    here on the GeoJSON's points) are its outside count, with the exact interval."""
    from collections import Counter

    from sounding_ros.planning.dispersion import UncertaintyModel
    assert disp.landed_samples + disp.failed_samples == disp.samples
    assert sum(disp.descent_mode_counts) == disp.landed_samples
    assert len(disp.descent_mode_examples) == len(disp.descent_modes)
    assert disp.descent_modes[0] == "nominal" and disp.descent_mode_examples[0] == ""
    area = UncertaintyModel.default().safety_area
    lat = [v[0] for v in area.vertices]
    lon = [v[1] for v in area.vertices]
    assert len(area.vertices) == 4 and len(set(lat)) == len(set(lon)) == 2   # a box
    samples = [f["properties"] | {"lonlat": f["geometry"]["coordinates"]}
               for f in fc["features"] if f["properties"]["kind"] == "sample"]
    u = disp.failed_samples
    for b in disp.bodies:
        n = b.landed_samples
        assert n == len(b.sample_east_m) == len(b.sample_mode) == disp.landed_samples
        counts = dict(zip(b.descent_modes, b.descent_mode_counts))
        assert dict(Counter(b.sample_mode)) == counts and sum(counts.values()) == n
        mine = [s for s in samples if s["body"] == b.body]
        assert [s["descent_mode"] for s in mine] == list(b.sample_mode)
        outside = [not (min(lat) <= s["lonlat"][1] <= max(lat)
                        and min(lon) <= s["lonlat"][0] <= max(lon)) for s in mine]
        k = sum(outside)
        assert b.outside_safety_area_count == k
        assert list(b.descent_mode_outside_counts) == [
            sum(o for o, s in zip(outside, mine) if s["descent_mode"] == m)
            for m in b.descent_modes]
        assert b.probability_outside_safety_area == pytest.approx(k / n)
        assert list(b.probability_outside_ci95) == pytest.approx(_cp(k, n), abs=1e-9)
        assert b.worst_case_probability_outside == pytest.approx((k + u) / (n + u))
        assert list(b.worst_case_probability_outside_ci95) == pytest.approx(
            _cp(k + u, n + u), abs=1e-9)
    missions = [next((m for m in modes if m != "nominal"), "nominal")
                for modes in zip(*(b.sample_mode for b in disp.bodies))]
    assert dict(Counter(missions)) == dict(zip(disp.descent_modes, disp.descent_mode_counts))


def _check_the_verdict(v, sol, disp):
    """The predictor's verdict: each criterion's value is what the solution and the
    dispersion give (P(outside) the upper end of the exact interval of the worst case);
    profile A carries no time, so its age is unknown and the verdict NO-GO."""
    from sounding_ros.decision import LaunchCriteria
    crit = LaunchCriteria.default()
    assert list(v.reason_names) == VERDICT_NAMES
    assert v.elevation_deg == sol.elevation_deg and v.azimuth_deg == sol.azimuth_deg
    r = {name: (value, limit, passed, resolved) for name, value, limit, passed, resolved
         in zip(v.reason_names, v.reason_values, v.reason_limits, v.reason_passed,
                v.reason_resolved)}
    u = disp.failed_samples
    for b in disp.bodies:
        k, n = b.outside_safety_area_count + u, b.landed_samples + u
        lo, hi = _cp(k, n)
        value, limit, passed, resolved = r[f"probability_outside.{b.body}"]
        assert value == pytest.approx(hi, abs=1e-9)
        assert limit == crit.probability_outside.max
        assert passed is (hi <= limit)
        assert resolved is (hi <= limit or lo > limit)
    assert r["launcher_tilt"][:3] == (pytest.approx(90.0 - sol.elevation_deg, abs=1e-12),
                                      crit.launcher_tilt_deg.max, True)
    # profile A's lowest layer: 4.1 m/s at 1000 m, the launcher's height
    assert r["surface_wind"][:3] == (pytest.approx(4.1, abs=1e-9),
                                     crit.surface_wind_mps.max, True)
    assert r["compensation_residual"][0] == pytest.approx(abs(sol.residual_m))
    assert sol.wind.header.stamp.sec == 0 and sol.wind.header.stamp.nanosec == 0
    assert math.isnan(r["wind_age"][0]) and r["wind_age"][2] is False
    assert v.go is False and v.resolved is all(x[3] for x in r.values())
    assert v.headline.startswith("NO-GO") and "wind_age unknown" in v.headline


def _decision_diagnostics(sol):
    """The DiagnosticStatus "/recovery_predictor: launch decision": ERROR for NO-GO,
    each criterion a key whose value says its outcome."""
    from diagnostic_msgs.msg import DiagnosticStatus

    def check(arr):
        st = next((s for s in arr.status
                   if s.name == "/recovery_predictor: launch decision"), None)
        if st is None:
            return None
        kv = {x.key: x.value for x in st.values}
        assert st.level == DiagnosticStatus.ERROR and st.message.startswith("NO-GO")
        assert set(VERDICT_NAMES) <= set(kv) and kv["verdict"] == st.message
        assert kv["wind_age"].startswith("fail: wind_age unknown")
        assert kv["launcher_tilt"].startswith(
            f"pass: launcher_tilt {90.0 - sol.elevation_deg:.4g} deg <= ")
        return st
    return check


def _wait_future(future, timeout: float):
    done = threading.Event()
    future.add_done_callback(lambda _f: done.set())
    assert done.wait(timeout), f"no answer in {timeout} s"
    return future.result()


#: the predictor decides again every DECISION_PERIOD_S (1 s); a second more for a busy
#: host's executor
DECIDED_WITHIN_S = 2.0


def test_the_verdict_follows_the_wind_as_it_ages(ros_graph, tmp_path):
    """GO on a fresh wind, then NO-GO (wind_age) once the wind grows older than its limit:
    published once, at the change (the predictor decides again every second and
    republishes only when a criterion changes state), within a decision period of the
    moment; /diagnostics says OK, then ERROR. The predictor alone, given its solution by
    the disperse action, the wind stamped so that it crosses the limit a few
    dispersions' times after the verdict on it."""
    from action_msgs.msg import GoalStatus
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
    from sounding_ros_interfaces.action import Disperse
    from sounding_ros_interfaces.msg import LaunchSolution, LaunchVerdict

    from sounding_ros.env.site import LaunchSite
    from sounding_ros.io.winds import load_wind
    from sounding_ros.ros.actions import SafeActionClient
    from sounding_ros.ros.convert import stamp_from_msg, stamp_to_msg, wind_to_msg
    from sounding_ros.ros.qos import DIAGNOSTICS, LATCHED, VERDICT_TOPIC
    limit_s = 3600.0
    crit = tmp_path / "criteria.yaml"
    crit.write_text("\n".join(f"{k}: {{max: {v}, source: test}}" for k, v in (
        ("probability_outside", 0.6), ("launcher_tilt_deg", 15.0),
        ("surface_wind_mps", 10.0), ("compensation_residual_m", 10.0),
        ("wind_age_s", limit_s))) + "\n")
    ros_graph.start("recovery_predictor", name="recovery_predictor",
                    params={"samples": 12, "workers": 1, "launch_criteria": str(crit)})
    verdicts = ros_graph.probe.subscribe(LaunchVerdict, VERDICT_TOPIC, LATCHED)
    diagnostics = ros_graph.probe.subscribe(DiagnosticArray, "/diagnostics", DIAGNOSTICS)
    client = SafeActionClient(ros_graph.probe.node, Disperse, "/recovery/disperse")
    assert client.wait_for_server(timeout_sec=30)
    sol = LaunchSolution(success=True, elevation_deg=80.0, azimuth_deg=0.0, residual_m=0.5)
    sol.wind = wind_to_msg(load_wind("profile_a"), LaunchSite.default())

    def disperse(stamp: float) -> float:
        sol.wind.header.stamp = stamp_to_msg(stamp)
        t0 = time.monotonic()
        handle = _wait_future(client.send_goal_async(
            Disperse.Goal(solution=sol, samples=12, seed=1)), 30)
        res = _wait_future(handle.get_result_async(), 240)
        assert res.status == GoalStatus.STATUS_SUCCEEDED, res.result.message
        return time.monotonic() - t0

    def age(v) -> float:
        return dict(zip(v.reason_names, v.reason_values))["wind_age"]

    def decision(level):
        def check(arr):
            return next((s for s in arr.status if s.name.endswith(": launch decision")
                         and s.level == level), None)
        return check
    took = disperse(time.time())          # a fresh wind; and how long a dispersion takes
    v = ros_graph.take(verdicts, timeout=30)
    assert v.go and v.resolved, v.headline
    assert v.headline == "GO" and age(v) < took + DECIDED_WITHIN_S
    # the wind stamped to cross its limit 3 dispersions' times (and 5 s) from now
    crossing = time.time() + 3.0 * took + 5.0
    disperse(crossing - limit_s)
    v = ros_graph.take(verdicts, timeout=30, where=lambda m: age(m) > limit_s / 2)
    assert v.go, (v.headline, crossing - time.time())
    ok = decision(DiagnosticStatus.OK)
    st = ok(ros_graph.take(diagnostics, timeout=10, where=ok))
    assert st.message == "GO"
    # the very next verdict: NO-GO, the wind's age alone, decided at the crossing
    v = ros_graph.take(verdicts, timeout=3.0 * took + 5.0 + 30.0)
    assert not v.go and v.resolved
    assert [n for n, ok in zip(v.reason_names, v.reason_passed) if not ok] == ["wind_age"]
    decided = stamp_from_msg(v.header.stamp)
    assert crossing <= decided < crossing + DECIDED_WITHIN_S, decided - crossing
    assert age(v) == pytest.approx(decided - (crossing - limit_s), abs=1e-3)
    assert v.headline.startswith("NO-GO — wind_age ")
    error = decision(DiagnosticStatus.ERROR)
    st = error(ros_graph.take(diagnostics, timeout=10, where=error))
    assert st.message.startswith("NO-GO — wind_age ")
    assert {x.key: x.value for x in st.values}["wind_age"].startswith("fail: wind_age ")
    client.destroy()


def test_replayed_wind_gives_the_same_solution(ros_graph, tmp_path):
    """Record a mission, replay its wind topic from the bag into a fresh graph."""
    bag = tmp_path / "bag"
    start_core(ros_graph, wind="profile_c", recorder=bag)
    first = take_solution(ros_graph)
    ros_graph.recorded({"/wind/profile": 1, "/mission/launch_solution": 1})
    codes = ros_graph.graph.stop_all()
    assert all(c == 0 for c in codes.values()), codes
    # a fresh graph in the same harness: replay the recorded wind
    ros_graph.graph.processes.clear()
    ros_graph._probe.close()
    ros_graph._probe = None
    start_core(ros_graph, wind=str(bag), rate=0.0)
    second = take_solution(ros_graph)
    assert second.elevation_deg == pytest.approx(first.elevation_deg, abs=1e-9)
    assert second.azimuth_deg == pytest.approx(first.azimuth_deg, abs=1e-9)
    assert second.altitude_at_target_q_after_m == pytest.approx(
        first.altitude_at_target_q_after_m, abs=1e-6)


def test_late_compensator_receives_the_latched_profile(ros_graph):
    from sounding_ros.ros.qos import WIND, WIND_TOPIC
    WindProfile = _types()[2]
    start_core(ros_graph, wind="profile_b", compensator=False)
    # the profile has been published (the probe has it) before the compensator exists
    ros_graph.take(ros_graph.probe.subscribe(WindProfile, WIND_TOPIC, WIND), timeout=60)
    ros_graph.start("wind_compensator", name="wind_compensator")
    sol = take_solution(ros_graph)
    assert sol.success and abs(sol.altitude_at_target_q_after_m - TARGET_M) < 1.0


def test_bad_input_is_reported_and_nothing_dies(ros_graph, tmp_path):
    from sounding_ros_interfaces.msg import WindLayer

    from sounding_ros.ros.qos import SIMULATE_SERVICE, STATUS, WIND, WIND_TOPIC
    LaunchSolution, Status, WindProfile, SimulateTrajectory = _types()
    bag = tmp_path / "bag"
    procs = start_core(ros_graph, recorder=bag, compensator=True, wind="calm")
    take_solution(ros_graph)          # the graph works on good wind first
    probe = ros_graph.probe
    statuses = probe.subscribe(Status, "/wind_compensator/status", STATUS)
    pub = probe.publisher(WindProfile, WIND_TOPIC, WIND)
    probe.wait_for_subscribers(WIND_TOPIC, count=2)

    def profile(layers):
        m = WindProfile()
        m.header.frame_id = "enu"
        m.site.altitude_m = 1000.0
        m.layers = [WindLayer(altitude_m=a, wind_east_mps=e, wind_north_mps=0.0)
                    for a, e in layers]
        return m

    cases = [("NaN", profile([(1000.0, 1.0), (5000.0, float("nan"))]), "layer 1"),
             ("unsorted", profile([(5000.0, 1.0), (1000.0, 2.0)]), "altitudes must"),
             ("empty", profile([]), "no layers")]
    ros_graph.recorded({WIND_TOPIC: 1})
    for k, (name, msg, text) in enumerate(cases):
        pub.publish(msg)
        # wait for this case's own report: the status topic also repeats the last one
        bad = ros_graph.take(statuses, timeout=20, where=lambda s, text=text: (
            s.level == Status.ERROR and "rejected" in s.message and text in s.message))
        assert text in bad.message, (name, bad.message)
        # and for the recorder to hold it before the next one replaces it (the wind
        # topic's writers keep only their last sample)
        ros_graph.recorded({WIND_TOPIC: 2 + k})
    # an impossible simulation request: answered with the reason
    req = SimulateTrajectory.Request(elevation_deg=-5.0, azimuth_deg=0.0)
    resp = probe.call(SimulateTrajectory, SIMULATE_SERVICE, req)
    assert not resp.success and "elevation_deg" in resp.message
    for p in procs.values():
        assert p.running(), p.name
    # the recorder kept recording through it
    assert procs["rec"].stop() == 0
    from rosbags.highlevel import AnyReader
    with AnyReader([bag]) as reader:
        n_wind = sum(c.msgcount for c in reader.connections if c.topic == "/wind/profile")
    assert n_wind >= 4


def test_simulator_killed_mid_mission_then_restarted(ros_graph, tmp_path):
    LaunchSolution, Status, WindProfile, SimulateTrajectory = _types()
    from sounding_ros.ros.qos import STATUS
    sim = ros_graph.start("trajectory_simulator", name="trajectory_simulator")
    statuses = ros_graph.probe.subscribe(Status, "/wind_compensator/status", STATUS)
    # an empty cache: the weighting factors take seconds, the kill lands in them
    ros_graph.start("wind_compensator", name="wind_compensator",
                    params={"service_timeout_s": 5.0, "retry_period_s": 0.5},
                    env={"SOUNDING_CACHE_DIR": str(tmp_path / "fresh-cache")})
    # matched with the compensator's status before any wind exists, so that the
    # short-lived "computing" state cannot pass unseen
    ros_graph.take(statuses, timeout=60, where=lambda s: s.state == "waiting")
    ros_graph.start("wind_profile_publisher", name="wind_profile_publisher",
                    params={"wind": "shear"})
    ros_graph.take(statuses, timeout=60, where=lambda s: s.state == "computing")
    sim.kill()
    sim.expected_returncodes = (-9,)
    down = ros_graph.probe.take(statuses, timeout=60,
                                where=lambda s: s.state == "simulator_unavailable")
    assert down.level == Status.ERROR
    assert "not available" in down.message or "did not answer" in down.message
    ros_graph.start("trajectory_simulator", name="trajectory_simulator")
    sol = take_solution(ros_graph, timeout=180)
    assert sol.success and abs(sol.altitude_at_target_q_after_m - TARGET_M) < 1.0


def test_a_wind_the_simulator_no_longer_keeps_is_sent_again(ros_graph, tmp_path):
    """A simulator that keeps one wind only: the weighting curve's winds evict each
    other, requests naming an evicted wind are answered unknown_wind, the compensator
    sends those winds again, and the solution is still right."""
    from diagnostic_msgs.msg import DiagnosticArray

    from sounding_ros.ros.qos import DIAGNOSTICS
    diagnostics = ros_graph.probe.subscribe(DiagnosticArray, "/diagnostics", DIAGNOSTICS)
    ros_graph.start("trajectory_simulator", name="trajectory_simulator",
                    params={"wind_cache_size": 1})
    ros_graph.start("wind_profile_publisher", name="wind_profile_publisher",
                    params={"wind": "profile_b"})
    ros_graph.start("wind_compensator", name="wind_compensator",   # the curve is flown
                    env={"SOUNDING_CACHE_DIR": str(tmp_path / "fresh-cache")})
    sol = take_solution(ros_graph, timeout=240)
    assert sol.success and abs(sol.altitude_at_target_q_after_m - TARGET_M) < 1.0

    def values(name, key):
        def get(arr):
            st = next((s for s in arr.status if s.name == name), None)
            kv = {v.key: v.value for v in st.values} if st is not None else {}
            return kv if key in kv else None
        return get
    resent_key = "winds resent (unknown to the simulator)"
    comp = values("/wind_compensator", resent_key)
    kv = comp(ros_graph.take(diagnostics, timeout=30, where=comp))
    assert int(kv[resent_key]) >= 1
    sim = values("/trajectory_simulator", "winds_unknown")
    kv = sim(ros_graph.take(diagnostics, timeout=30, where=sim))
    assert int(kv["winds_unknown"]) >= 1


def test_four_clients_25_requests_each_all_answered(ros_graph):
    from sounding_ros.app.probe import GraphProbe
    from sounding_ros.env.site import LaunchSite
    from sounding_ros.env.wind import WindProfile as Profile
    from sounding_ros.ros.convert import wind_to_msg
    from sounding_ros.ros.qos import SIMULATE_SERVICE
    SimulateTrajectory = _types()[3]
    # a queue deep enough for all 100 (a shallower one answers the rest busy: see
    # test_graph_faults.py)
    ros_graph.start("trajectory_simulator", name="trajectory_simulator",
                    params={"queue_depth": 100})
    ros_graph.probe.wait_for_service(SimulateTrajectory, SIMULATE_SERVICE, timeout=120)
    wind = wind_to_msg(Profile.calm(), LaunchSite.default())
    results: dict[int, list] = {}
    errors: list = []

    def client(k: int) -> None:
        probe = GraphProbe(ros_graph.domain_id, name=f"client_{k}")
        try:
            cl = probe.client(SimulateTrajectory, SIMULATE_SERVICE)
            # matched both ways before the burst: an answer sent before is lost
            probe.handshake(SimulateTrajectory, SIMULATE_SERVICE, timeout=120)
            futures = []
            for i in range(25):
                req = SimulateTrajectory.Request(
                    elevation_deg=80.0 + 0.1 * i + 0.01 * k, azimuth_deg=0.0, wind=wind,
                    ascent_only=True,
                    separation_trigger=SimulateTrajectory.Request.TRIGGER_TIME,
                    separation_value=20.0)
                futures.append(cl.call_async(req))   # all in flight at once
            deadline = time.monotonic() + 240
            while not all(f.done() for f in futures) and time.monotonic() < deadline:
                time.sleep(0.05)
            results[k] = [f.result() for f in futures]
        except Exception as exc:  # noqa: BLE001 - reported below
            errors.append(repr(exc))
        finally:
            probe.close()

    threads = [threading.Thread(target=client, args=(k,)) for k in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(300)
    assert not errors, errors
    assert sorted(results) == [0, 1, 2, 3]
    for k, resps in results.items():
        assert len(resps) == 25 and all(r is not None and r.success for r in resps), k
        # each answer belongs to its own request (elevations differ)
        alts = [r.summary.separation_altitude_m for r in resps]
        assert len(set(alts)) == 25


def test_recorder_closes_cleanly_on_sigterm(ros_graph, tmp_path):
    import signal

    from rosbags.highlevel import AnyReader
    bag = tmp_path / "bag"
    rec = ros_graph.start("mission_recorder", name="mission_recorder",
                          params={"output": str(bag)})
    ros_graph.start("wind_profile_publisher", name="wind_profile_publisher",
                    params={"wind": "profile_c"})
    ros_graph.recorded({"/wind/profile": 1})
    rec.signal(signal.SIGTERM)
    assert rec.popen.wait(20) == 0
    assert (bag / "metadata.yaml").exists()
    with AnyReader([bag]) as reader:
        conn = next(c for c in reader.connections if c.topic == "/wind/profile")
        msg = reader.deserialize(next(reader.messages(connections=[conn]))[2], conn.msgtype)
    assert len(msg.layers) == 32


def test_the_main_job_names_a_node_that_dies_within_seconds(tmp_path):
    """A node of the main job's graph that dies (here the simulator and the predictor, on
    a rocket file that does not exist) is reported by name within seconds, not after
    --timeout-s."""
    from harness import next_domain_id

    from sounding_ros.app.processes import local_dds_env
    env = local_dds_env(next_domain_id())
    cmd = [sys.executable, "-c", "from sounding_ros.app.cli import main; "
           "raise SystemExit(main())", "mission", "--samples", "5", "--out",
           str(tmp_path / "run"), "--rocket", str(tmp_path / "no_such_rocket.yaml"),
           "--timeout-s", "300"]
    t0 = time.monotonic()
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=240, env=env)
    elapsed = time.monotonic() - t0
    out = r.stdout + r.stderr
    assert r.returncode != 0, out
    assert ("node trajectory_simulator died" in out
            or "node recovery_predictor died" in out), out
    assert "no_such_rocket.yaml" in out, out          # its log says why
    assert elapsed < 60.0, elapsed      # the graph's start-up included, not 300 s


def test_the_main_job_refuses_zero_samples():
    r = subprocess.run([sys.executable, "-c", "from sounding_ros.app.cli import main; "
                        "raise SystemExit(main())", "mission", "--samples", "0"],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and "--samples" in r.stderr and "Traceback" not in r.stderr


def test_two_pads_in_two_namespaces_share_a_domain(ros_graph):
    """Two graphs, /pad_a and /pad_b, in one domain: each flies its own wind to its own
    solution. Both read the shipped params file (its /**/ keys reach namespaced nodes:
    pad_a's publisher flies the file's profile_a, not its built-in default calm)."""
    from sounding_ros.paths import config_dir
    from sounding_ros.ros.qos import LATCHED
    LaunchSolution = _types()[0]
    pf = [config_dir() / "params" / "mission.yaml"]
    for pad, wind in (("pad_a", None), ("pad_b", "profile_c")):
        ros_graph.start("trajectory_simulator", name="trajectory_simulator",
                        namespace=pad, params_files=pf)
        ros_graph.start("wind_profile_publisher", name="wind_profile_publisher",
                        namespace=pad, params_files=pf,
                        params={"wind": wind} if wind else None)
        ros_graph.start("wind_compensator", name="wind_compensator", namespace=pad,
                        params_files=pf)
    qa = ros_graph.probe.subscribe(LaunchSolution, "/pad_a/mission/launch_solution",
                                   LATCHED)
    qb = ros_graph.probe.subscribe(LaunchSolution, "/pad_b/mission/launch_solution",
                                   LATCHED)
    a, b = ros_graph.take(qa, timeout=240), ros_graph.take(qb, timeout=240)
    assert a.success and b.success, (a.message, b.message)
    assert "profile_a" in a.wind.provenance and "profile_c" in b.wind.provenance
    assert abs(a.elevation_deg - b.elevation_deg) > 0.1
    for sol in (a, b):
        assert abs(sol.altitude_at_target_q_after_m - TARGET_M) < 1.0
    names = dict(ros_graph.probe.node.get_topic_names_and_types())
    assert "/mission/launch_solution" not in names and "/wind/profile" not in names
    services = dict(ros_graph.probe.node.get_service_names_and_types())
    assert {"/pad_a/trajectory/simulate", "/pad_b/trajectory/simulate"} <= set(services)


def _set_params(g, node: str, **values):
    """rcl_interfaces/srv/SetParameters on ``node``; the results (successful, reason)."""
    from rcl_interfaces.msg import Parameter
    from rcl_interfaces.srv import SetParameters
    from rclpy.parameter import Parameter as P
    req = SetParameters.Request(parameters=[
        Parameter(name=k, value=P(k, value=v).get_parameter_value())
        for k, v in values.items()])
    return g.probe.call(SetParameters, f"/{node}/set_parameters", req, timeout=60).results


def test_parameters_set_at_run_time_take_effect_or_are_refused(ros_graph):
    """A new wind source is published at once; a new target makes the compensator solve
    again; a source that cannot be flown, an unknown objective and a read-only parameter
    are refused with the reason, and nothing changes."""
    from sounding_ros.ros.qos import LATCHED, WIND, WIND_TOPIC
    LaunchSolution, _, WindProfile, _ = _types()
    start_core(ros_graph, wind="profile_a")
    winds = ros_graph.probe.subscribe(WindProfile, WIND_TOPIC, WIND)
    sols = ros_graph.probe.subscribe(LaunchSolution, "/mission/launch_solution", LATCHED)
    first = ros_graph.take(sols, timeout=240)
    assert first.success and "profile_a" in first.wind.provenance
    # the wind source
    [r] = _set_params(ros_graph, "wind_profile_publisher", wind="no_such_wind")
    assert not r.successful and "no_such_wind" in r.reason, r.reason
    [r] = _set_params(ros_graph, "wind_profile_publisher", wind="profile_c")
    assert r.successful, r.reason
    ros_graph.take(winds, timeout=30, where=lambda m: "profile_c" in m.provenance)
    second = ros_graph.take(sols, timeout=240, where=lambda m: "profile_c" in
                            m.wind.provenance)
    assert second.success and abs(second.altitude_at_target_q_after_m - TARGET_M) < 1.0
    # the target
    [r] = _set_params(ros_graph, "wind_compensator", objective="nonsense")
    assert not r.successful and "objective" in r.reason and "nonsense" in r.reason
    [r] = _set_params(ros_graph, "wind_compensator", target_altitude_m=66500.0)
    assert r.successful, r.reason
    third = ros_graph.take(sols, timeout=240, where=lambda m: abs(
        m.target_altitude_m - 66500.0) < 1e-6)
    assert third.success and abs(third.altitude_at_target_q_after_m - 66500.0) < 1.0
    assert "profile_c" in third.wind.provenance
    # read-only: refused by rclpy, with its reason
    [r] = _set_params(ros_graph, "trajectory_simulator", rtol=1e-9)
    assert not r.successful and "read-only" in r.reason, r.reason


def test_the_main_job_writes_maps_of_the_graphs_results(tmp_path):
    """landing.geojson and landing.kml beside the report, from the published results: the
    samples' latitude and longitude agree with pyproj's conversion of their east/north
    on the ground (an independent geodesy), the flight's paths end where its landings
    are, the KML holds the same placemarks. The report is drawn from the graph's
    flights, and from the recording alone the same."""
    import json
    import xml.etree.ElementTree as ET

    import pyproj
    from harness import next_domain_id

    from sounding_ros.app.processes import local_dds_env
    out = tmp_path / "run"
    r = subprocess.run([sys.executable, "-c", "from sounding_ros.app.cli import main; "
                        "raise SystemExit(main())", "mission", "--samples", "12",
                        "--out", str(out), "--timeout-s", "300"], capture_output=True,
                       text=True, timeout=400, env=local_dds_env(next_domain_id()))
    assert r.returncode == 0, (r.stdout + r.stderr)[-3000:]
    assert "maps " in r.stdout
    # the report is drawn from the graph's own flights (LaunchSolution.flights): its
    # mission is the compensated flight the solution names, to the last digit
    assert "report: drawn from the launch solution's flight records" in r.stdout
    mission = json.loads((out / "mission.json").read_text())
    sol = json.loads((out / "summary.json").read_text())["launch_solution"]
    assert "flights" not in sol and "weighting" not in sol
    traj = sol["trajectory"]
    assert mission["separation"]["altitude_m"] == traj["separation_altitude_m"]
    assert mission["apogee_altitude_m"] == traj["apogee_altitude_m"]
    for name, point in zip(traj["body_names"], traj["body_landings"]):
        assert mission["landings"][name]["east_m"] == point["east_m"], name
        assert mission["landings"][name]["north_m"] == point["north_m"], name
    assert set(mission["extra"]["source"]["flights"]) == {
        "compensated", "uncompensated", "nominal_calm"}
    assert (out / "uncompensated_ascent.csv").is_file()
    assert json.loads((out / "weighting.json").read_text())["altitude_m"]
    # the recording alone makes the same report (the post-flight review)
    review = tmp_path / "review"
    r2 = subprocess.run([sys.executable, "-c", "from sounding_ros.app.cli import main; "
                         "raise SystemExit(main())", "report", str(review), "--from-bag",
                         str(out / "bag")], capture_output=True, text=True, timeout=120)
    assert r2.returncode == 0, (r2.stdout + r2.stderr)[-3000:]
    again = json.loads((review / "mission.json").read_text())
    # where the recorder lagged on a busy host, a latched status topic's intermediate
    # value may be lost (its writers keep one): the review says so, and says nothing else
    for note in again["extra"]["source"].pop("recording_notes", []):
        assert "were lost before it received them" in note, note
    for d in (mission, again):
        d["run"].pop("created_utc")
        d["run"].pop("write_wall_time_s")
        d["extra"]["source"].pop("what")
    assert again == mission
    for f in sorted(out.glob("*.csv")):
        assert (review / f.name).read_text() == f.read_text(), f.name
    assert (review / "report.html").is_file()
    # the verdict first on the console, in summary.json, and in both reports
    printed = r.stdout[r.stdout.index("VERDICT: "):].splitlines()
    summary_verdict = json.loads((out / "summary.json").read_text())["launch_verdict"]
    assert printed[0] == f"VERDICT: {summary_verdict['headline']}"
    assert printed[0].startswith("VERDICT: NO-GO")
    assert printed[len(VERDICT_NAMES) + 2].startswith("LAUNCH SOLUTION")
    assert [x.split()[1] for x in printed[1:len(VERDICT_NAMES) + 1]] == VERDICT_NAMES
    verdict = json.loads((out / "verdict.json").read_text())
    assert json.loads((review / "verdict.json").read_text()) == verdict
    assert [x["name"] for x in verdict["reasons"]] == summary_verdict["reason_names"]
    for folder in (out, review):
        page = (folder / "report.html").read_text()
        assert page.index('id="verdict"') < page.index('id="launch-solution"')
    gj = json.loads((out / "landing.geojson").read_text())
    feats = gj["features"]
    kinds = {}
    for f in feats:
        kinds.setdefault((f["properties"]["kind"], f["properties"].get("body")), []).append(f)
    ok = gj["properties"]["samples"] - gj["properties"]["failed_samples"]
    for body in ("sonde", "motor"):
        assert len(kinds[("sample", body)]) == ok
        assert len(kinds[("ellipse", body)]) == 3
        assert len(kinds[("mean", body)]) == 1 and len(kinds[("nominal", body)]) == 1
    assert len(kinds[("safety_area", None)]) == 1
    # the compensated flight's paths in 3-D, from the solution's record (thinned, both
    # ends kept): the sonde's ends at the landing the solution reports
    for body in ("ascent", "sonde", "motor"):
        assert len(kinds[("track", body)]) == 1, body
    land = dict(zip(traj["body_names"], traj["body_landings"]))["sonde"]
    end = kinds[("track", "sonde")][0]["geometry"]["coordinates"][-1]
    assert end[:2] == pytest.approx([land["longitude_deg"], land["latitude_deg"]],
                                    abs=1e-7)
    site = gj["properties"]["site"]
    to_geo = pyproj.Transformer.from_pipeline(
        f"+proj=pipeline +step +inv +proj=topocentric +ellps=WGS84 "
        f"+lat_0={site['lat_deg']} +lon_0={site['lon_deg']} +h_0={site['altitude_m']} "
        f"+step +inv +proj=cart +ellps=WGS84")
    for f in kinds[("sample", "sonde")]:
        e, n = f["properties"]["east_m"], f["properties"]["north_m"]
        lon, lat = f["geometry"]["coordinates"]
        # on the ground: the ENU point that lies at the launcher's height, found by
        # dropping the tangent-plane point down to that height (two pyproj passes)
        up = 0.0
        for _ in range(3):
            glon, glat, h = to_geo.transform(e, n, up)
            up -= h - site["altitude_m"]
        assert (glon, glat) == pytest.approx((lon, lat), abs=2e-5)
    kml = ET.parse(out / "landing.kml")
    ns = {"k": "http://www.opengis.net/kml/2.2"}
    assert len(kml.findall(".//k:Placemark", ns)) == len(feats)


def test_a_two_stage_vehicle_over_dds(ros_graph):
    """NASA's Nike-Apache (two stages, no recovery) through the simulator's service and
    the recovery predictor: every body that lands (the Apache, the spent Nike) comes
    over DDS with its landing, the staging events, and its own dispersion ellipse."""
    from sounding_ros_interfaces.msg import LandingDispersion, LaunchSolution

    from sounding_ros.env.site import LaunchSite
    from sounding_ros.env.wind import WindProfile as Profile
    from sounding_ros.ros.convert import site_to_msg, wind_to_msg
    from sounding_ros.ros.qos import (
        DISPERSION_TOPIC,
        LATCHED,
        LAUNCH_SOLUTION_TOPIC,
        SIMULATE_SERVICE,
    )
    SimulateTrajectory = _types()[3]
    ros_graph.start("trajectory_simulator", name="trajectory_simulator",
                    params={"rocket": "nike_apache"})
    ros_graph.start("recovery_predictor", name="recovery_predictor",
                    params={"rocket": "nike_apache", "samples": 6, "workers": 1})
    ros_graph.probe.wait_for_service(SimulateTrajectory, SIMULATE_SERVICE, timeout=120)
    site = LaunchSite.default()
    wind = wind_to_msg(Profile.calm(), site)
    resp = ros_graph.probe.call(SimulateTrajectory, SIMULATE_SERVICE,
                                SimulateTrajectory.Request(elevation_deg=80.0,
                                                           azimuth_deg=100.0, wind=wind),
                                timeout=120)
    assert resp.success, resp.message
    tr = resp.summary
    assert list(tr.body_names) == ["rocket", "nike"]
    assert all(math.isfinite(p.latitude_deg) for p in tr.body_landings)
    assert [st.stage for st in tr.staging] == ["nike", "upper"]
    assert tr.staging[0].separation_time_s == pytest.approx(3.5)
    assert tr.staging[1].ignition_time_s == pytest.approx(20.0)
    assert math.isnan(tr.staging[1].separation_time_s)
    # an ascent to a q trigger (what the compensation asks) works without a sonde too
    asc = ros_graph.probe.call(SimulateTrajectory, SIMULATE_SERVICE, SimulateTrajectory.Request(
        elevation_deg=80.0, azimuth_deg=100.0, wind=wind, ascent_only=True,
        separation_trigger=SimulateTrajectory.Request.TRIGGER_DYNAMIC_PRESSURE,
        separation_value=10.0), timeout=120)
    assert asc.success, asc.message
    assert 70_000.0 < asc.summary.separation_altitude_m < 100_000.0
    assert asc.summary.separation_time_s > tr.staging[1].burnout_time_s
    dispersions = ros_graph.probe.subscribe(LandingDispersion, DISPERSION_TOPIC, LATCHED)
    pub = ros_graph.probe.publisher(LaunchSolution, LAUNCH_SOLUTION_TOPIC, LATCHED)
    ros_graph.probe.wait_for_subscribers(LAUNCH_SOLUTION_TOPIC, timeout=60)
    pub.publish(LaunchSolution(site=site_to_msg(site), success=True, elevation_deg=80.0,
                               azimuth_deg=100.0, trajectory=tr, wind=wind))
    disp = ros_graph.take(dispersions, timeout=240)
    assert [b.body for b in disp.bodies] == ["rocket", "nike"], disp.failure_examples
    assert disp.failed_samples == 0, list(disp.failure_examples)
    for b in disp.bodies:
        assert len(b.sample_east_m) == 6
        assert b.ellipses[0].semi_major_m > 0.0
    assert disp.sonde.body == "" and disp.motor.body == ""     # not this vehicle's bodies
    assert any("drawn independently" in w for w in disp.warnings), list(disp.warnings)
