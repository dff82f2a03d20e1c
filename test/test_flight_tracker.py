"""The flight tracker (issue 28): its core without ROS (the IIP with drag carried from a
fall computed off the update path, against the flight's own impact; the cost of an
update), and the node over real DDS: GNSS fixes and velocities of a simulated flight of
the paper rocket (the 6-DoF simulator: the truth the tracker's point mass does not share)
published by the test probe, the IIP against the flight's impact, the range-safety
status and its alarm, and every fault named on ~/status with the node going on."""

from __future__ import annotations

import math
import re
import time

import numpy as np
import pytest

from sounding_ros.env.environment import Environment
from sounding_ros.sim.ascent import simulate
from sounding_ros.tracking.filter import Measurement
from sounding_ros.vehicle.rocket import load_rocket

SIGMA_P_M, SIGMA_V_MPS = 5.0, 0.2          # the fixes' noise (1 sigma per axis)
ELEVATION_DEG, AZIMUTH_DEG = 80.0, 45.0
#: the issue's accuracy figure: after burnout the IIP within 1 % of the IIP range. The
#: tracker's process model (point mass, zero angle of attack) differs from the 6-DoF
#: truth; from the true states that model's own error is 0.1-25 m of a 62 km range
#: (docs/tracking.md, section 4) and the filter's IIP sigma is 20-50 m, so 1 % (620 m)
#: holds with a factor of 5 or more; the tests also bound the miss by that error + 4
#: sigma_major + the carry's, which is tighter.
ACCURACY = 0.01


def _local_axes(lat_deg, lon_deg):
    la, lo = math.radians(lat_deg), math.radians(lon_deg)
    sl, cl, so, co = math.sin(la), math.cos(la), math.sin(lo), math.cos(lo)
    return np.array([[-so, -sl * co, cl * co], [co, -sl * so, cl * so], [0.0, cl, sl]])


def _samples(env, res, times, seed=7):
    """(t, lat, lon, h, v_local) of the flight at ``times`` with seeded noise: the
    position's in metres on the ground, the velocity turned into the receiver's axes."""
    rng = np.random.default_rng(seed)
    pos = np.column_stack([np.interp(times, res.time_s, res.state[:, k]) for k in range(3)])
    vel = np.column_stack([np.interp(times, res.time_s, res.velocity_enu_mps[:, k])
                           for k in range(3)])
    lat, lon, h = env.enu_to_latlon(pos[:, 0], pos[:, 1], pos[:, 2])
    site_axes = _local_axes(env.site.latitude_deg, env.site.longitude_deg)
    out = []
    for i, t in enumerate(times):
        v = _local_axes(lat[i], lon[i]).T @ (site_axes @ vel[i]) + rng.normal(0, SIGMA_V_MPS, 3)
        d = rng.normal(0.0, SIGMA_P_M, 3)
        out.append((float(t), float(lat[i] + math.degrees(d[1] / 6.371e6)),
                    float(lon[i] + math.degrees(d[0] / (6.371e6 * math.cos(
                        math.radians(lat[i]))))), float(h[i] + d[2]), tuple(map(float, v))))
    return out


def _measurement(s):
    t, lat, lon, h, v = s
    return Measurement(t, "gnss", (lat, lon, h), SIGMA_P_M ** 2 * np.eye(3), v,
                       SIGMA_V_MPS ** 2 * np.eye(3))


@pytest.fixture(scope="module")
def flight():
    rocket = load_rocket("paper")
    env = Environment.standard()
    return rocket, env, simulate(rocket, env, elevation_deg=ELEVATION_DEG,
                                 azimuth_deg=AZIMUTH_DEG)


# -- the core, without ROS --------------------------------------------------------------

def test_the_carried_iip_lands_on_the_flight_and_an_update_costs_milliseconds(flight):
    """10 Hz fixes; a fall with drag every 5th update (as the worker at 0.5 s). After
    burnout every carried IIP is within 1 % of the IIP range of the flight's impact, and
    within the model's own error (25 m, docs/tracking.md section 4) + 4 sigma_major + the
    carry's error; the median update (filter, vacuum IIP, carry, range status) is under
    the issue's 10 ms."""
    from sounding_ros.paths import config_dir
    from sounding_ros.ros.tracker_core import TrackerCore, TrackerUpdate, compute_fall
    from sounding_ros.tracking.range_safety import load_range
    rocket, env, res = flight
    imp = res.event("impact")
    core = TrackerCore(rocket, env, load_range(config_dir() / "range.yaml"))
    costs, misses = [], []
    for i, s in enumerate(_samples(env, res, np.arange(0.5, 60.0, 0.1))):
        t0 = time.perf_counter()
        u = core.update(_measurement(s), now_s=s[0])
        costs.append(time.perf_counter() - t0)
        assert isinstance(u, TrackerUpdate), u
        if i % 5 == 0:
            core.set_fall(compute_fall(rocket, env, u.state))
        if u.iip.method == "drag_carried" and u.state.time_s - u.fall_age_s > \
                rocket.burn_time_s:
            miss = math.hypot(u.iip.east_m - imp.state[0], u.iip.north_m - imp.state[1])
            misses.append(miss)
            assert miss <= ACCURACY * u.iip.range_m, (u.state.time_s, miss)
            assert miss <= 25.0 + 4.0 * u.ellipse.sigma_major_m + 10.0, u.state.time_s
            assert u.safety.inside and not u.safety.alarm
            assert u.ground_velocity_en_mps == (0.0, 0.0)       # no thrust: it stays
    assert len(misses) > 400
    print(f"after burnout: IIP miss median {np.median(misses):.1f} m, max "
          f"{max(misses):.1f} m; update median {np.median(costs) * 1e3:.2f} ms, 95 % "
          f"{np.percentile(costs, 95) * 1e3:.2f} ms")
    assert float(np.median(costs)) <= 10e-3


def test_a_held_drag_correction_would_miss_where_the_carried_fall_does_not(flight):
    """Why the fall is carried, not added to the vacuum IIP as a held correction: 2 s
    after burnout the vacuum IIP runs at km/s over the ground (the drag), so the
    correction of a fall 0.5 s old is kilometres off; the carried fall is not."""
    from sounding_ros.ros.tracker_core import _carried_offset, _moved, compute_fall
    from sounding_ros.tracking.iip import TrackState, vacuum_iip
    rocket, env, res = flight
    imp = res.event("impact")

    def state(t):
        i = int(np.searchsorted(res.time_s, t))
        return TrackState(res.time_s[i], tuple(res.state[i, :3]),
                          tuple(res.velocity_enu_mps[i]))
    t_w = rocket.burn_time_s + 2.0
    old, now = state(t_w), state(t_w + 0.5)
    fall = compute_fall(rocket, env, old)
    vac_old, vac_now = fall.vacuum_bare, vacuum_iip(now, env, j2=False)
    held = (vac_now.east_m + fall.drag.east_m - vac_old.east_m,
            vac_now.north_m + fall.drag.north_m - vac_old.north_m)
    from sounding_ros.tracking.filter import PointMassModel as _Model
    from sounding_ros.tracking.iip import cut_motor
    x_c = _Model.of(cut_motor(rocket, old.time_s), env).propagate(old.time_s, old.vector,
                                                                 now.time_s)
    carried = _moved(env, fall.drag, _carried_offset(
        env, x_c, now, vacuum_iip(now, env, j2=False), fall.jacobian), "drag_carried")
    miss_held = math.hypot(held[0] - imp.state[0], held[1] - imp.state[1])
    miss_carried = math.hypot(carried.east_m - imp.state[0],
                              carried.north_m - imp.state[1])
    assert miss_held > 1000.0 and miss_carried < 100.0, (miss_held, miss_carried)


@pytest.mark.parametrize("seed", [1, 4])
def test_a_fall_of_the_powered_flight_is_carried_past_burnout_as_its_burnout_states(
        flight, seed):
    """A worker that falls behind at the end of the burn (a loaded machine, a rehearsal
    at 20x: its last fall 3 s before the burnout): from 5 s after the burnout (the
    rehearsal test's start) the carried IIP is within the issue's 1 % of the IIP range
    of the fall of the true state (the nominal rocket's 6-DoF fall, drag_iip, of each
    true state: what a tracker with a fall at every update would carry). The truth is a
    dispersed draw (its motor, drag and wind off the tracker's model by tens of m/s at
    burnout), flown by the 6-DoF simulator. The fall of the powered state, carried as it
    was before 24 Dec 2026 (J (x - x_c), its coast with the motor cut at t_w), misses by
    more than that: the thrust's gain since t_w is not linear through J. From the
    burnout on, the miss is within the model's own error (25 m, docs/tracking.md section
    4) + 4 sigma_major of the ellipse, which holds the carry's own error
    (tracker_core.carry_sigma: an assumption, its ratio to the errors of other draws in
    bench/carry_error.py)."""
    from types import SimpleNamespace

    from sounding_ros.env.site import LaunchSite
    from sounding_ros.io.winds import load_environment
    from sounding_ros.paths import config_dir
    from sounding_ros.ros.tracker_core import TrackerCore, TrackerUpdate, _moved
    from sounding_ros.tracking.filter import PointMassModel
    from sounding_ros.tracking.iip import TrackState, cut_motor, drag_iip
    from sounding_ros.tracking.range_safety import load_range
    from sounding_ros.tracking.truth import true_flight
    from sounding_ros.tracking.worker_kernel import FallKernel
    rocket = flight[0]
    env = load_environment("profile_a", LaunchSite.default())
    truth = true_flight(rocket, env, elevation_deg=ELEVATION_DEG, azimuth_deg=AZIMUTH_DEG,
                        seed=seed)
    grid = np.arange(0.0, 60.0, 0.01)
    pos, vel = truth.history.state_at(grid)
    res = SimpleNamespace(time_s=grid, state=pos, velocity_enu_mps=vel)
    kernel = FallKernel(rocket, "motor")
    kernel.configure(env, (ELEVATION_DEG, AZIMUTH_DEG))
    core = TrackerCore(rocket, env, load_range(config_dir() / "range.yaml"),
                       launcher_deg=(ELEVATION_DEG, AZIMUTH_DEG))
    t_b, last = rocket.burn_time_s, None
    misses, old_misses, early = [], [], []
    for i, s in enumerate(_samples(env, res, np.arange(0.5, t_b + 20.0, 0.1))):
        u = core.update(_measurement(s), now_s=s[0])
        assert isinstance(u, TrackerUpdate), u
        if i % 5 == 0 and u.state.time_s <= t_b - 3.0:
            last = kernel.fall(u.state)
            core.set_fall(last)
        t = u.state.time_s
        if t < t_b or i % 2:
            continue
        assert last is not None and last.burnout is not None
        assert u.fall_age_s == pytest.approx(t - last.time_s)
        assert "burnout state predicted" in u.iip.reason, u.iip.reason
        p, v = truth.history.state_at([t])
        ref = drag_iip(rocket, TrackState(t, tuple(p[0]), tuple(v[0])), env)
        miss = math.hypot(u.iip.east_m - ref.east_m, u.iip.north_m - ref.north_m)
        assert miss <= 25.0 + 4.0 * u.ellipse.sigma_major_m, (t, miss, u.carry_sigma_m)
        if t < t_b + 5.0:               # max q: the model's burn's error moves it most
            early.append(miss)
            continue
        misses.append(miss)
        assert miss <= ACCURACY * ref.range_m, (t, miss, ref.range_m)
        x_c = PointMassModel.of(cut_motor(rocket, last.time_s), env).propagate(
            last.time_s, last.state.vector, t)
        old = _moved(env, last.drag, last.jacobian @ (u.state.vector - x_c), "drag_carried")
        old_misses.append(math.hypot(old.east_m - ref.east_m, old.north_m - ref.north_m))
    assert len(misses) > 50
    print(f"the fall of {last.time_s:.1f} s carried from burnout + 5 s: miss median "
          f"{np.median(misses):.0f} m, max {max(misses):.0f} m; carried as before: "
          f"median {np.median(old_misses):.0f} m; in the 5 s after burnout: "
          f"{min(early):.0f}-{max(early):.0f} m")
    assert min(old_misses) > ACCURACY * ref.range_m


def test_a_burnout_fall_that_failed_is_not_carried(flight):
    """Past the burnout the predicted burnout state's fall is carried only when it flew;
    a failed one leaves the fall of the powered flight (the worker says so:
    ``burnout_fall_failed``), before the burnout the powered fall either way."""
    from dataclasses import replace

    from sounding_ros.tracking.iip import IipStatus, ImpactPoint, TrackState
    from sounding_ros.tracking.worker_kernel import FallKernel
    rocket, env, res = flight
    kernel = FallKernel(rocket, "motor")
    kernel.configure(env, (ELEVATION_DEG, AZIMUTH_DEG))
    i = int(np.searchsorted(res.time_s, rocket.burn_time_s - 2.0))
    fall = kernel.fall(TrackState(res.time_s[i], tuple(res.state[i, :3]),
                                  tuple(res.velocity_enu_mps[i])))
    t_b = rocket.burn_time_s
    assert fall.burnout is not None and fall.burnout.time_s == t_b
    assert fall.carried_at(t_b - 0.1) is fall and fall.carried_at(t_b + 1.0) is fall.burnout
    failed = replace(fall, burnout=replace(fall.burnout, drag=ImpactPoint(
        IipStatus.FAILED, "the fall with drag failed: test", "drag", t_b)))
    assert failed.carried_at(t_b + 1.0) is failed


# -- the node over DDS --------------------------------------------------------------------

def _navsatfix(stamp, lat, lon, h, sigma=SIGMA_P_M):
    from sensor_msgs.msg import NavSatFix, NavSatStatus
    from std_msgs.msg import Header
    m = NavSatFix(header=Header(stamp=stamp, frame_id="gnss"))
    m.status = NavSatStatus(status=NavSatStatus.STATUS_FIX, service=NavSatStatus.SERVICE_GPS)
    m.latitude, m.longitude, m.altitude = float(lat), float(lon), float(h)
    m.position_covariance = (sigma ** 2 * np.eye(3)).reshape(-1).tolist()
    m.position_covariance_type = NavSatFix.COVARIANCE_TYPE_KNOWN
    return m


def _twist(stamp, v):
    from geometry_msgs.msg import TwistWithCovarianceStamped
    from std_msgs.msg import Header
    m = TwistWithCovarianceStamped(header=Header(stamp=stamp, frame_id="gnss_enu"))
    m.twist.twist.linear.x, m.twist.twist.linear.y, m.twist.twist.linear.z = v
    c = np.zeros((6, 6))
    c[:3, :3] = SIGMA_V_MPS ** 2 * np.eye(3)
    m.twist.covariance = c.reshape(-1).tolist()
    return m


def _range_file(tmp_path):
    """The shipped safety area and a destruct line 0.3 deg about the launcher (33 km
    north-south, 26 km east-west): the paper rocket's IIP, 62 km north-east, crosses it
    during the burn and lands outside it, which raises the alarm."""
    p = tmp_path / "range.yaml"
    p.write_text("name: test range\nsafety_area:\n  name: notional impact range\n"
                 "  vertices: [[39.70, 99.50], [39.70, 101.50], [42.50, 101.50], "
                 "[42.50, 99.50]]\ndestruct_lines:\n  - name: tight destruct line\n"
                 "    vertices: [[39.70, 99.70], [39.70, 100.30], [40.30, 100.30], "
                 "[40.30, 99.70]]\nalarm_lead_time_s: 10.0\n")
    return p


@pytest.mark.ros
@pytest.mark.slow
# lock-step over about 2,400 measurements (each waits for the tracker's status): 16 s
# alone on two cores (24 Dec, with the probe on one executor thread)
def test_the_tracker_follows_a_flight_and_names_every_fault(ros_graph, tmp_path):
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import TwistWithCovarianceStamped
    from sensor_msgs.msg import NavSatFix
    from sounding_ros_interfaces.msg import (
        ImpactPrediction,
        RangeSafetyStatus,
        Status,
        WindProfile,
    )

    from sounding_ros.ros.convert import environment_from_msg, stamp_to_msg
    from sounding_ros.ros.qos import DIAGNOSTICS, LATCHED, STATUS, WIND, WIND_TOPIC
    g = ros_graph
    g.start("wind_profile_publisher", name="wind_profile_publisher",
            params={"wind": "profile_a"})
    wind = g.take(g.probe.subscribe(WindProfile, WIND_TOPIC, WIND), timeout=60)
    env = environment_from_msg(wind)            # the tracker's environment, from the graph
    rocket = load_rocket("paper")
    res = simulate(rocket, env, elevation_deg=ELEVATION_DEG, azimuth_deg=AZIMUTH_DEG)
    imp = res.event("impact")
    diags = g.probe.subscribe(DiagnosticArray, "/diagnostics", DIAGNOSTICS)
    range_diags = g.probe.subscribe(DiagnosticArray, "/diagnostics", DIAGNOSTICS)
    g.start("flight_tracker", name="flight_tracker",
            params={"range": str(_range_file(tmp_path)), "silence_timeout_s": 1.0,
                    "reliable_inputs": True})    # lock-step: no sample may be lost
    preds = g.probe.subscribe(ImpactPrediction, "/tracking/impact_prediction", LATCHED)
    safety = g.probe.subscribe(RangeSafetyStatus, "/tracking/range_safety", LATCHED)
    statuses = g.probe.subscribe(Status, "/flight_tracker/status", STATUS)
    fix_pub = g.probe.publisher(NavSatFix, "/tracking/gnss_fix", 10)
    vel_pub = g.probe.publisher(TwistWithCovarianceStamped, "/tracking/gnss_velocity", 10)
    for topic in ("/tracking/gnss_fix", "/tracking/gnss_velocity"):
        g.probe.wait_for_subscribers(topic, timeout=60)

    def values(d, name="/flight_tracker"):
        return {kv.key: kv.value for st in d.status if st.name == name for kv in st.values}
    g.take(diags, timeout=60, where=lambda d: values(d).get("environment", "").startswith(
        "wind profile"))

    epoch = time.time() - 400.0        # the flight happened: every stamp is in the past
    samples = _samples(env, res, np.round(np.arange(0.5, 120.0, 0.1), 6))

    def stamp(t):
        return stamp_to_msg(epoch + t)

    sent = {"gnss": 0, "velocity": 0}

    def send(pub, msg, source, *words):
        """Publish a measurement and wait until the tracker has taken it (lock-step):
        every status ends with the measurements taken and the faults counted, so a
        status overwritten by a newer one (the topic keeps the last) loses no count.
        ``words``: what the fault counts must then say."""
        pub.publish(msg)
        sent[source] += 1
        rx = re.compile(rf"taken: .*{source} (\d+)")

        def match(s):
            m = rx.search(s.message)
            return m is not None and int(m.group(1)) >= sent[source] and all(
                w in s.message.split("faults: ")[-1] for w in words)
        return g.take(statuses, timeout=30, where=match)

    def last_fault(*words):
        """The fault's reason, on /diagnostics ("last fault": deeper history)."""
        return g.take(diags, timeout=30, where=lambda d: all(
            w in values(d).get("last fault", "") for w in words))

    for i, s in enumerate(samples[:-1]):
        t, lat, lon, h, v = s
        if 49.9 < t < 52.9:
            continue                                          # a 3 s gap: 49.9 to 52.9
        if t == 52.9:
            send(fix_pub, _navsatfix(stamp(t), lat, lon, h), "gnss", "gap 1")
            last_fault("a gap of 3.00 s bridged")
            send(vel_pub, _twist(stamp(t), v), "velocity")
            continue
        st = stamp(t)
        if i:
            send(fix_pub, _navsatfix(st, lat, lon, h), "gnss")
        else:        # the first waits for lift-off, found from the velocity after it
            fix_pub.publish(_navsatfix(st, lat, lon, h))
            sent["gnss"] += 1
        send(vel_pub, _twist(st, v), "velocity")
        if i == 400:                                          # t = 40.5 s: the faults
            send(fix_pub, _navsatfix(st, math.nan, math.nan, math.nan), "gnss", "invalid 1")
            last_fault("gnss:", "NaN")
            send(fix_pub, _navsatfix(stamp_to_msg(time.time() + 60.0), lat, lon, h), "gnss",
                 "future 1")
            last_fault("after the clock")
            send(fix_pub, _navsatfix(st, lat, lon, h), "gnss", "duplicate 1")
            last_fault("a second measurement stamped", "duplicate")
            send(fix_pub, _navsatfix(stamp(t - 0.5), lat, lon, h), "gnss", "late 1")
            last_fault("0.500 s before the filter", "out of order")
        if i == 420:                                          # a 10 km jump, gated
            nxt = samples[i + 1]
            send(fix_pub, _navsatfix(stamp(nxt[0] - 0.05), nxt[1], nxt[2],
                                     nxt[3] + 10_000.0), "gnss", "outlier")
            said = values(g.take(diags, timeout=30, where=lambda d: re.search(
                r"outlier.*position (9,9|10,0)\d\d\.\d m", values(d).get("last fault", ""))
                ))["last fault"]
            miss = re.search(r"position ([\d,.]+) m", said).group(1).replace(",", "")
            assert float(miss) == pytest.approx(10_000.0, abs=50.0), said
    got = []
    while not preds.empty():
        got.append(preds.get_nowait())
    # the IIP against the flight's impact, after burnout (a fall of a state after it)
    burn = rocket.burn_time_s
    after = [p for p in got if p.method == "drag_carried"
             and p.time_since_liftoff_s - p.drag_fall_age_s > burn]
    assert len(after) > 1500
    misses = [math.hypot(p.east_m - imp.state[0], p.north_m - imp.state[1]) for p in after]
    worst = int(np.argmax(misses))
    assert max(misses) <= ACCURACY * after[worst].range_m, (max(misses), after[worst])
    for p in after:
        assert p.status == "ok" and p.vacuum_status == "ok"
        assert p.vacuum_range_m > p.range_m                    # the drag shortens it
        assert p.time_to_impact_s == pytest.approx(imp.time_s - p.time_since_liftoff_s,
                                                   abs=3.0)
        assert 0.0 < p.sigma_minor_m <= p.sigma_major_m
    # and within the model's own error (25 m, docs/tracking.md section 4), 4 sigma_major
    # and the carry's (10 m: the carried fall's linearisation over its age, measured
    # by test_the_carried_iip_lands_on_the_flight_and_an_update_costs_milliseconds)
    over = [(p.time_since_liftoff_s, m, p.sigma_major_m) for p, m in zip(after, misses)
            if m > 25.0 + 4.0 * p.sigma_major_m + 10.0]
    assert not over, over[:5]
    # the lift-off epoch, found from the first fix (0.5 s into the flight)
    assert abs(after[-1].liftoff_stamp_s - epoch) < 0.02
    # the range safety: outside the tight destruct line, inside the safety area; its
    # distance against the WGS-84 geodesic (pyproj) to the line's boundary sampled every
    # 1e-4 deg in lon/lat (its edges' form), within the ground height's 1.6e-4 (the
    # tracker measures on the ground, 1000 m up) and the sampling's millimetres
    rs = g.take(safety, timeout=30, where=lambda r: r.header.stamp == got[-1].header.stamp)
    assert rs.status == "outside" and rs.alarm and not rs.inside
    assert list(rs.limit_names) == ["notional impact range", "tight destruct line"]
    assert list(rs.limit_inside) == [True, False]
    assert "the IIP is outside tight destruct line" in rs.alarm_reason
    from pyproj import Geod
    k = np.linspace(0.0, 1.0, 6001)
    lats = np.concatenate([39.7 + 0.6 * k, np.full(k.size, 40.3), 40.3 - 0.6 * k,
                           np.full(k.size, 39.7)])
    lons = np.concatenate([np.full(k.size, 99.7), 99.7 + 0.6 * k, np.full(k.size, 100.3),
                           100.3 - 0.6 * k])
    _, _, d = Geod(ellps="WGS84").inv(np.full(lats.size, rs.iip_longitude_deg),
                                      np.full(lats.size, rs.iip_latitude_deg), lons, lats)
    assert rs.limit_distance_m[1] == pytest.approx(float(d.min()), rel=3e-4)
    # /diagnostics: "<node>: range safety" OK while the IIP was inside (early in the
    # burn), then ERROR, naming the line, once outside
    def range_diag(level, *words):
        def match(d):
            return any(st.name == "/flight_tracker: range safety" and st.level == bytes(
                [level]) and all(w in st.message for w in words) for st in d.status)
        return g.take(range_diags, timeout=30, where=match)
    range_diag(Status.OK, "IIP inside")
    range_diag(Status.ERROR, "the IIP is outside tight destruct line")
    # the update's cost, as the node measured it (its latest /diagnostics)
    latency = display = ""
    while not diags.empty():
        v = values(diags.get_nowait())
        latency = v.get("update latency", latency)
        display = v.get("update latency, displays too", display)
    print("IIP miss after burnout: median %.1f m, max %.1f m of %.0f m; update latency %s;"
          " with the displays %s" % (float(np.median(misses)), max(misses),
                                    after[worst].range_m, latency, display))
    # the velocity source dies: said, and the node goes on with the GNSS alone
    g.probe.node.destroy_publisher(vel_pub)
    g.take(statuses, timeout=30, where=lambda s: s.state == "source_silent"
           and "velocity" in s.message.split("; taken")[0])
    t, lat, lon, h, _ = samples[-1]
    assert send(fix_pub, _navsatfix(stamp(t), lat, lon, h), "gnss").level == Status.WARN
    assert g.take(preds, timeout=30).status == "ok"        # it goes on, one source silent


@pytest.mark.ros
@pytest.mark.slow
def test_the_tracker_says_its_worker_process_died_and_goes_on(ros_graph, flight):
    """The worker's kernel runs in a process of its own (docs/tracking.md, section 9):
    killed outright, the node says so on ~/status with its exit code, starts another,
    and the IIP with drag comes again from falls of the new one."""
    import os
    import signal

    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import TwistWithCovarianceStamped
    from sensor_msgs.msg import NavSatFix
    from sounding_ros_interfaces.msg import ImpactPrediction, Status

    from sounding_ros.ros.convert import stamp_to_msg
    from sounding_ros.ros.qos import DIAGNOSTICS, LATCHED, STATUS
    rocket, env, res = flight
    g = ros_graph
    diags = g.probe.subscribe(DiagnosticArray, "/diagnostics", DIAGNOSTICS)
    epoch = time.time() - 400.0
    g.start("flight_tracker", name="flight_tracker",
            params={"liftoff_time_s": epoch, "reliable_inputs": True,
                    "site_altitude_m": env.site.altitude_m,
                    "site_latitude_deg": env.site.latitude_deg,
                    "site_longitude_deg": env.site.longitude_deg})
    preds = g.probe.subscribe(ImpactPrediction, "/tracking/impact_prediction", LATCHED)
    statuses = g.probe.subscribe(Status, "/flight_tracker/status", STATUS)
    fix_pub = g.probe.publisher(NavSatFix, "/tracking/gnss_fix", 10)
    vel_pub = g.probe.publisher(TwistWithCovarianceStamped, "/tracking/gnss_velocity", 10)
    for topic in ("/tracking/gnss_fix", "/tracking/gnss_velocity"):
        g.probe.wait_for_subscribers(topic, timeout=60)

    def worker_said(d, name="/flight_tracker"):
        return {kv.key: kv.value for st in d.status if st.name == name
                for kv in st.values}.get("worker", "")
    said = worker_said(g.take(diags, timeout=60, where=lambda d: re.search(
        r"a process of its own \(pid \d+\)", worker_said(d))))
    pid = int(re.search(r"pid (\d+)", said).group(1))
    samples = iter(_samples(env, res, np.round(np.arange(0.5, 100.0, 0.1), 6)))

    def fly_until(cond, what):
        """Publish the flight's fixes, one epoch per prediction, until ``cond`` holds
        for a prediction (a condition, not a time: the samples run out first)."""
        for t, lat, lon, h, v in samples:
            st = stamp_to_msg(epoch + t)
            fix_pub.publish(_navsatfix(st, lat, lon, h))
            vel_pub.publish(_twist(st, v))
            p = g.take(preds, timeout=30, where=lambda p, t=t: abs(
                p.time_since_liftoff_s - t) < 1e-6)
            if cond(p):
                return p
        raise AssertionError(f"the flight's samples ran out before {what}")
    fly_until(lambda p: p.method == "drag_carried", "an IIP with drag")
    os.kill(pid, signal.SIGKILL)
    died = g.take(statuses, timeout=60, where=lambda s: s.state == "worker_process_died")
    assert died.level == Status.ERROR and f"(pid {pid}) died, exit code -9" in died.message
    # the new kernel is up, its plan flown (a condition, before any more fixes)
    again = worker_said(g.take(diags, timeout=120, where=lambda d: "1 died" in
                               worker_said(d)))
    assert not re.search(rf"pid {pid}\b", again), again
    t_kill = fly_until(lambda p: True, "a fix after the kill").time_since_liftoff_s
    fly_until(lambda p: p.method == "drag_carried"
              and p.time_since_liftoff_s - p.drag_fall_age_s > t_kill,
              "a fall of the new kernel")
