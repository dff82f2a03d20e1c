"""The landing of each body forecast from a tracked state (tracking/landing.py, issue 28):
the mission flown from a mid-flight state against the same mission flown from the rail,
the forecast from a state without attitude, and what is held after the separation."""

from __future__ import annotations

import math

import numpy as np
import pytest

import sounding_ros as sr
from sounding_ros.sim.ascent import InitialState, dcm_from_quaternions
from sounding_ros.sim.mission import simulate_mission, simulate_mission_from_state
from sounding_ros.tracking.iip import TrackState
from sounding_ros.tracking.landing import LandingStatus, PlannedSequence, forecast_landings
from sounding_ros.vehicle.rocket import load_rocket

ELEVATION_DEG, AZIMUTH_DEG = 84.0, 30.0
#: the forecast's error budget (docs/tracking.md, section 10): 0.1 % of the landing's
#: range, a tenth of EWR 127-1's 1 % for the IIP; of it the integration may take a
#: hundredth, 1e-5 of the range (1.7 m of the paper sonde's 174 km). A restart is a
#: second integration of the same flight: it must agree within the integration's share.
FORECAST_BUDGET = 1e-3
INTEGRATION_SHARE = 1e-5


@pytest.fixture(scope="module")
def planned():
    rocket = load_rocket("paper")
    env = sr.load_environment("profile_a", sr.LaunchSite.default())
    mission = simulate_mission(rocket, env, elevation_deg=ELEVATION_DEG,
                               azimuth_deg=AZIMUTH_DEG)
    return rocket, env, mission


def _ascent_state(mission, t_s):
    """The ascent's own state at its first step at or after ``t_s``: position, velocity,
    attitude and rates, exactly as the integrator had them."""
    asc = mission.ascent
    i = int(np.searchsorted(asc.time_s, t_s))
    y = asc.state[i]
    v = dcm_from_quaternions(y[None, 6:10])[0] @ y[3:6]
    return float(asc.time_s[i]), y, v


def _miss_m(a, b) -> float:
    return math.hypot(a.east_m - b.east_m, a.north_m - b.north_m)


@pytest.mark.parametrize("t_s", [3.0, 30.0, 60.0])
def test_the_mission_flown_from_a_state_of_its_ascent_lands_where_the_mission_lands(
        planned, t_s):
    """Restarting the flight from one of its own states (attitude and rates included)
    must land each body where the flight from the rail lands, within the integration's
    share of the budget (measured here: 0.02-0.05 m at 3 s, under 1 mm after 30 s)."""
    rocket, env, mission = planned
    ts, y, v = _ascent_state(mission, t_s)
    again = simulate_mission_from_state(rocket, env, InitialState(
        ts, tuple(y[0:3]), tuple(v), tuple(y[6:10]), tuple(y[10:13])))
    for body in ("sonde", "motor"):
        ref, got = mission.landing(body), again.landing(body)
        assert got is not None, (body, again.failure_reason)
        bound = INTEGRATION_SHARE * math.hypot(ref.east_m, ref.north_m)
        assert _miss_m(got, ref) <= bound, (body, ts, _miss_m(got, ref))
        assert again.mode(body) is mission.mode(body)


def test_the_forecast_from_a_state_without_attitude_converges_on_the_landing(planned):
    """The tracker knows no attitude: the forecast flies the state with its axis along
    the velocity through the air. Off the rail (0.7 s) that is kilometres wrong (the
    body still weathercocks); once it flies straight it must meet the budget (measured:
    0.6-2 m of 174 km after 10 s)."""
    rocket, env, mission = planned
    plan = PlannedSequence.of(mission)
    misses = {}
    for t_s in (0.6, 10.0, 30.0, 60.0):
        ts, y, v = _ascent_state(mission, t_s)
        f = forecast_landings(rocket, env, TrackState.from_vector(
            ts, np.concatenate([y[0:3], v])), plan)
        for b in f.bodies:
            assert b.status is LandingStatus.OK, b
            assert b.from_time_s == ts and b.mode == "nominal"
            ref = mission.landing(b.body)
            misses[(b.body, t_s)] = _miss_m(b, ref) / math.hypot(ref.east_m, ref.north_m)
    for body in ("sonde", "motor"):
        assert misses[(body, 0.6)] > 1e-3 * 5        # the weathercocking left out
        for t_s in (10.0, 30.0, 60.0):
            assert misses[(body, t_s)] <= FORECAST_BUDGET, (body, t_s, misses)


def test_after_the_separation_the_untracked_bodies_are_held_and_said(planned):
    """Between the planned separation and the canopy's opening nothing is flown (every
    body held, from the last whole-vehicle state); under the open canopy the sonde is
    flown from its own state (quasi-steady, as the mission's last phase: a restart, the
    integration's share; measured 1.04 m, 0.013 m with a 100x tighter descent_rtol) and
    the motor stays held, with the time it is from."""
    rocket, env, mission = planned
    plan = PlannedSequence.of(mission)
    assert plan.bodies == ("sonde", "motor")
    assert 0.0 < plan.separation_s < plan.canopy_open_s
    ts, y, v = _ascent_state(mission, 60.0)
    whole = forecast_landings(rocket, env, TrackState.from_vector(
        ts, np.concatenate([y[0:3], v])), plan)
    sonde = mission.sonde

    def sonde_state(t_s):
        j = int(np.searchsorted(sonde.time_s, t_s))
        return TrackState.from_vector(float(sonde.time_s[j]), np.concatenate(
            [sonde.position_enu_m[j], sonde.velocity_enu_mps[j]]))
    between = forecast_landings(rocket, env, sonde_state(plan.separation_s + 5.0), plan,
                                previous=whole)
    for b in between.bodies:
        assert b.status is LandingStatus.HELD and f"{ts:.2f} s" in b.reason, b
        assert (b.east_m, b.north_m) == (whole.body(b.body).east_m,
                                         whole.body(b.body).north_m)
    under = forecast_landings(rocket, env, sonde_state(plan.canopy_open_s + 50.0), plan,
                              previous=between)
    s, m = under.body("sonde"), under.body("motor")
    assert s is not None and m is not None
    assert s.status is LandingStatus.OK and m.status is LandingStatus.HELD
    ref = mission.landing("sonde")
    assert _miss_m(s, ref) <= INTEGRATION_SHARE * math.hypot(ref.east_m, ref.north_m)
    assert "not tracked since the separation" in m.reason


def test_with_nothing_to_hold_and_a_failed_flight_every_body_is_said(planned):
    rocket, env, mission = planned
    plan = PlannedSequence.of(mission)
    t = plan.separation_s + 1.0
    f = forecast_landings(rocket, env, TrackState.from_vector(
        t, np.array([0.0, 0.0, 80_000.0, 0.0, 0.0, -10.0])), plan)
    assert [b.status for b in f.bodies] == [LandingStatus.FAILED] * 2
    assert all("no earlier forecast to hold" in b.reason for b in f.bodies)
    under = forecast_landings(rocket, env, TrackState.from_vector(
        10.0, np.array([0.0, 0.0, -500.0, 0.0, 0.0, 10.0])), plan)     # underground
    assert {b.status for b in under.bodies} == {LandingStatus.FAILED}, under
    assert all("500.0 m under the ground" in b.reason for b in under.bodies)


def test_a_tracked_motor_is_flown_on_from_its_state_after_the_separation(planned):
    """The rehearsal's receiver rides the spent motor: after the separation its planned
    fall is flown from its state (a restart: the integration's share), the sonde held."""
    rocket, env, mission = planned
    plan = PlannedSequence.of(mission)
    ts, y, v = _ascent_state(mission, 60.0)
    whole = forecast_landings(rocket, env, TrackState.from_vector(
        ts, np.concatenate([y[0:3], v])), plan, tracked_body="motor")
    motor = mission.motor
    for dt in (2.0, 100.0):
        j = int(np.searchsorted(motor.time_s, plan.separation_s + dt))
        st = TrackState.from_vector(float(motor.time_s[j]), np.concatenate(
            [motor.position_enu_m[j], motor.velocity_enu_mps[j]]))
        f = forecast_landings(rocket, env, st, plan, previous=whole, tracked_body="motor")
        m, s = f.body("motor"), f.body("sonde")
        assert m is not None and s is not None
        assert m.status is LandingStatus.OK and m.from_time_s == st.time_s, m
        assert s.status is LandingStatus.HELD and s.from_time_s == ts, s
        ref = mission.landing("motor")
        assert _miss_m(m, ref) <= INTEGRATION_SHARE * math.hypot(ref.east_m, ref.north_m)


SIGMA_P_M, SIGMA_V_MPS = 5.0, 0.2


def _local_axes(lat_deg, lon_deg):
    la, lo = math.radians(lat_deg), math.radians(lon_deg)
    sl, cl, so, co = math.sin(la), math.cos(la), math.sin(lo), math.cos(lo)
    return np.array([[-so, -sl * co, cl * co], [co, -sl * so, cl * so], [0.0, cl, sl]])


def _motor_measurements(env, mission, rate_hz=2.0, seed=11):
    """GNSS on the spent motor: the ascent's path to the separation, then the motor's own
    fall (both the 6-DoF mission's, which the filter does not share), with seeded noise
    of the stated sigmas, position and velocity in one measurement."""
    from scipy.interpolate import CubicHermiteSpline

    from sounding_ros.tracking.filter import Measurement
    rng = np.random.default_rng(seed)
    asc, motor = mission.ascent, mission.motor
    t_sep = mission.separation.time_s
    end = motor.time_s[-1] - 5.0
    site = _local_axes(env.site.latitude_deg, env.site.longitude_deg)
    out = []
    # the steps' own positions and velocities, cubic Hermite between them (the fall's
    # steps are seconds long: a linear interpolant would be metres off)
    paths = []
    for ts, ps, vs in ((asc.time_s, asc.state[:, 0:3], asc.velocity_enu_mps),
                       (motor.time_s, motor.position_enu_m, motor.velocity_enu_mps)):
        keep = np.concatenate([[True], np.diff(ts) > 0.0])
        paths.append(CubicHermiteSpline(ts[keep], ps[keep], vs[keep]))
    for t in np.arange(1.0, end, 1.0 / rate_hz):
        path = paths[0] if t < t_sep else paths[1]
        p, v = path(t), path(t, 1)
        lat, lon, h = (float(x) for x in env.enu_to_latlon(p[0], p[1], p[2]))
        local = _local_axes(lat, lon).T @ (site @ v) + rng.normal(0.0, SIGMA_V_MPS, 3)
        d = rng.normal(0.0, SIGMA_P_M, 3)
        out.append(Measurement(float(t), "gnss", (
            lat + math.degrees(d[1] / 6.371e6),
            lon + math.degrees(d[0] / (6.371e6 * math.cos(math.radians(lat)))), h + d[2]),
            SIGMA_P_M ** 2 * np.eye(3), tuple(local), SIGMA_V_MPS ** 2 * np.eye(3)))
    return out


def test_the_tracked_motor_keeps_its_track_through_the_fall_with_its_own_model(planned):
    """After the separation the tracked motor falls with its own mass and tumbling drag
    area (PlannedSequence.separated_body); with the whole rocket's, the filter lost the
    track in the fall and restarted again and again (66 times in a rehearsal). With the
    motor's, a right filter gates a measurement once in 1000 (the gate): over the ~700
    measurements of the fall, more than 5 outliers (P < 1e-4 for a right filter) or any
    restart fails (measured: 0 and 0; the rocket's model 320 and 79)."""
    from sounding_ros.tracking.filter import OnlineFilter, Outcome
    rocket, env, mission = planned
    plan = PlannedSequence.of(mission)
    body = plan.separated_body(rocket, "motor")
    assert body is not None and body.time_s == mission.separation.time_s
    ms = _motor_measurements(env, mission)
    counts = {}
    for label, sep in (("motor", body), ("rocket", None)):
        f = OnlineFilter(rocket, env, launcher_deg=(ELEVATION_DEG, AZIMUTH_DEG))
        f.set_separated(sep)
        outs = [f.update(m) for m in ms]
        after = [o for o in outs if o.time_s > body.time_s + 2.0]
        counts[label] = (sum(o.outcome is Outcome.OUTLIER for o in after),
                         sum(o.outcome is Outcome.REINITIALISED for o in after), len(after))
    outliers, restarts, n = counts["motor"]
    assert n > 600 and restarts == 0 and outliers <= 5, counts
    assert counts["rocket"][1] > 0, counts        # the old model loses the track


def test_a_prediction_that_diverges_restarts_the_filter_and_says_so(planned):
    """A process model that cannot fly the state (here the sonde's open canopy put on
    the falling motor: thousands of m/s^2 of drag, beyond the RK4 step's stability)
    leaves the numbers; the filter must start again from the measurement and say why,
    never carry NaN on (the rehearsal's tracker failed every update after it)."""
    from sounding_ros.tracking.filter import OnlineFilter, Outcome, SeparatedBody
    rocket, env, mission = planned
    ms = _motor_measurements(env, mission)
    f = OnlineFilter(rocket, env, launcher_deg=(ELEVATION_DEG, AZIMUTH_DEG))
    f.set_separated(SeparatedBody("sonde", mission.separation.time_s, 1.0, 60.0))
    outs = [f.update(m) for m in ms]
    diverged = [o for o in outs if "diverged" in o.reason]
    assert diverged and all(o.outcome is Outcome.REINITIALISED for o in diverged)
    for o in outs:
        assert o.estimate is None or np.all(np.isfinite(o.estimate.state.vector))


def test_the_forecast_goes_on_the_map_and_the_markers(planned):
    """Each body's forecast landing as a GeoJSON point (its status and the time it is
    from) and a marker of namespace landing/<body>, where the forecast puts it."""
    import json

    from sounding_ros.paths import config_dir
    from sounding_ros.ros.convert import stamp_to_msg
    from sounding_ros.ros.impact_msgs import tracker_geojson, tracker_markers
    from sounding_ros.ros.tracker_core import TrackerCore, TrackerUpdate
    from sounding_ros.tracking.range_safety import load_range
    rocket, env, mission = planned
    rng = load_range(config_dir() / "range.yaml")
    core = TrackerCore(rocket, env, rng, launcher_deg=(ELEVATION_DEG, AZIMUTH_DEG))
    u = None
    for m in _motor_measurements(env, mission)[:20]:
        out = core.update(m)
        u = out if isinstance(out, TrackerUpdate) else u
    assert u is not None
    f = forecast_landings(rocket, env, u.state, PlannedSequence.of(mission))
    feats = json.loads(tracker_geojson(u, rng, env, [], f))["features"]
    pts = {x["properties"]["name"]: x for x in feats if x["properties"]["name"]
           .startswith("landing: ")}
    for b in f.bodies:
        p = pts[f"landing: {b.body}"]
        assert p["geometry"]["coordinates"] == [b.longitude_deg, b.latitude_deg]
        assert p["properties"]["status"] == "ok"
    marks = {mk.ns: mk for mk in tracker_markers(stamp_to_msg(0.0), u, rng, env,
                                                 f).markers}
    for b in f.bodies:
        mk = marks[f"landing/{b.body}"]
        assert (mk.pose.position.x, mk.pose.position.y) == (b.east_m, b.north_m)
