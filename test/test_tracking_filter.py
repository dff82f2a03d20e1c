"""The tracker's EKF (sounding_ros.tracking.filter) and ``sounding track`` on GNSS fixes
made from a flight of the project's 6-DoF simulator (the truth the filter does not
share: its process model is a point mass), with seeded noise and one 10 km jump."""

from __future__ import annotations

import csv
import json
import math
import re

import numpy as np
import pytest

from sounding_ros.env.environment import Environment
from sounding_ros.sim.ascent import simulate
from sounding_ros.tracking.filter import IIP_COLUMNS, iip_series, predict, track
from sounding_ros.tracking.fixes import FixFile, GnssFix
from sounding_ros.tracking.iip import TrackState, drag_iip
from sounding_ros.vehicle.rocket import load_rocket

SIGMA_P_M, SIGMA_V_MPS = 5.0, 0.2
JUMP_INDEX = 40               # the fix that jumps 10 km up
#: the chi-square 99.9 % quantile of 3 degrees of freedom (tables; scipy gives 16.266)
CHI2_3_999 = 16.266


@pytest.fixture(scope="module")
def flight():
    rocket = load_rocket("paper")
    env = Environment.standard()
    res = simulate(rocket, env, elevation_deg=80.0, azimuth_deg=45.0)
    return rocket, env, res


def _local_axes(lat_deg, lon_deg):
    la, lo = math.radians(lat_deg), math.radians(lon_deg)
    sl, cl, so, co = math.sin(la), math.cos(la), math.sin(lo), math.cos(lo)
    return np.array([[-so, -sl * co, cl * co], [co, -sl * so, cl * so], [0.0, cl, sl]])


def _fixes(env, res, times, seed=1, jump_index=JUMP_INDEX):
    """GNSS fixes of the simulated flight at ``times``: the true position and velocity
    (the velocity turned into the receiver's local axes) plus seeded Gaussian noise."""
    rng = np.random.default_rng(seed)
    pos = np.column_stack([np.interp(times, res.time_s, res.state[:, k]) for k in range(3)])
    vel = np.column_stack([np.interp(times, res.time_s, res.velocity_enu_mps[:, k])
                           for k in range(3)])
    lat, lon, h = env.enu_to_latlon(pos[:, 0], pos[:, 1], pos[:, 2])
    site_axes = _local_axes(env.site.latitude_deg, env.site.longitude_deg)
    out = []
    for i, t in enumerate(times):
        local = _local_axes(lat[i], lon[i]).T @ (site_axes @ vel[i])
        v = local + rng.normal(0.0, SIGMA_V_MPS, 3)
        d = rng.normal(0.0, SIGMA_P_M, 3)
        up = h[i] + d[2] + (10_000.0 if i == jump_index else 0.0)
        out.append(GnssFix(float(t), float(lat[i] + math.degrees(d[1] / 6.371e6)),
                           float(lon[i] + math.degrees(d[0] / (6.371e6 * math.cos(
                               math.radians(lat[i]))))), float(up),
                           (float(v[0]), float(v[1]), float(v[2])), SIGMA_P_M, SIGMA_V_MPS,
                           i + 2))
    return FixFile("synthetic", tuple(out))


def _truth(res, t):
    return np.array([np.interp(t, res.time_s, res.state[:, k]) for k in range(3)])


def test_the_10_km_jump_is_rejected_and_recorded(flight):
    rocket, env, res = flight
    times = np.arange(1.0, res.time_s[-1] - 1.0, 1.0)
    out = track(rocket, env, _fixes(env, res, times))
    assert [r.line for r in out.rejected] == [JUMP_INDEX + 2]
    rej = out.rejected[0]
    assert rej.mahalanobis_d2 > rej.threshold_d2
    # the reason says how far: 10 km, give or take the noise (5 m) and the prediction's
    miss_m = float(re.search(r"position ([\d,.]+) m", rej.reason).group(1).replace(",", ""))
    assert miss_m == pytest.approx(10_000.0, abs=50.0)
    assert rej.time_s == times[JUMP_INDEX]
    assert len(out.estimates) == times.size - 1


def test_the_filter_is_consistent_with_its_covariance(flight):
    """The position error against the truth, in the filter's own covariance: a filter
    whose covariance is right has it inside the 99.9 % ellipsoid 999 times in 1000; 95 %
    allows for the errors' correlation from fix to fix (some tens of fixes move
    together). An overconfident filter (a covariance 3x too small in sigma) fails it."""
    rocket, env, res = flight
    times = np.arange(1.0, res.time_s[-1] - 1.0, 1.0)
    out = track(rocket, env, _fixes(env, res, times, jump_index=-1))
    d2 = []
    for est in out.estimates:
        e = np.array(est.state.position_enu_m) - _truth(res, est.state.time_s)
        d2.append(float(e @ np.linalg.solve(est.covariance[:3, :3], e)))
    d2 = np.array(d2)
    assert np.mean(d2 <= CHI2_3_999) >= 0.95
    assert np.mean(9.0 * d2 <= CHI2_3_999) < 0.95     # the check can fail


def test_the_iip_from_the_filter_lands_near_the_flight(flight):
    """After burnout the drag IIP of the filtered state against where the 6-DoF flight
    landed: within the IIP of the true state (the process model's own error: zero angle
    of attack, no body rates) plus 4 sigma_major of the IIP ellipse (a 2-D Gaussian is
    beyond 4 sigma_major with a probability under exp(-8) = 3e-4)."""
    rocket, env, res = flight
    times = np.arange(1.0, 61.0, 1.0)
    out = track(rocket, env, _fixes(env, res, times, jump_index=-1))
    imp = res.event("impact")
    sub = type(out)(out.source, out.estimates[29::10], out.rejected, out.notes,
                    out.settings)        # t = 30, 40, 50, 60 s: coasting
    rows = iip_series(rocket, env, sub)
    assert len(rows) == 4
    for row, est in zip(rows, sub.estimates):
        t = est.state.time_s
        i = int(np.searchsorted(res.time_s, t))
        true_state = TrackState(res.time_s[i], tuple(res.state[i, :3]),
                                tuple(res.velocity_enu_mps[i]))
        own = drag_iip(rocket, true_state, env)
        model_error = math.hypot(own.east_m - imp.state[0], own.north_m - imp.state[1])
        miss = math.hypot(row.drag.east_m - imp.state[0], row.drag.north_m - imp.state[1])
        assert miss <= model_error + 4.0 * row.sigma_major_m, (t, miss, model_error,
                                                              row.sigma_major_m)
        assert row.vacuum.ok and row.vacuum.range_m > row.drag.range_m  # drag shortens
        assert 0.0 <= row.major_azimuth_deg < 180.0


def test_the_prediction_is_the_vacuum_parabola_without_air():
    """The process model against the analytic case: the flat Earth, a body with no
    drag (the NESC dragless sphere), no motor: the parabola, to RK4's round-off."""
    from pathlib import Path

    from sounding_ros.env.environment import Earth
    ball = load_rocket(Path(__file__).resolve().parents[1] / "config" / "nesc"
                       / "sphere_dragless.yaml")
    env = Environment.standard(earth=Earth.flat(9.8))
    st = TrackState(0.0, (0.0, 0.0, 1000.0), (30.0, -20.0, 100.0))
    out = predict(ball, env, st, 12.3)
    t = 12.3
    assert out.position_enu_m == pytest.approx(
        (30.0 * t, -20.0 * t, 1000.0 + 100.0 * t - 4.9 * t * t), abs=1e-9)
    assert out.velocity_enu_mps == pytest.approx((30.0, -20.0, 100.0 - 9.8 * t), abs=1e-9)


def test_sounding_track_writes_iip_csv_and_track_json(flight, tmp_path):
    from sounding_ros.app.cli import main
    rocket, env, res = flight
    times = np.arange(20.0, 36.0, 1.0)
    fixes = _fixes(env, res, times, jump_index=5)
    path = tmp_path / "fixes.csv"
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["time_s", "latitude_deg", "longitude_deg", "altitude_m", "east_mps",
                    "north_mps", "up_mps", "sigma_position_m", "sigma_velocity_mps"])
        for f in fixes.fixes:
            w.writerow([f.time_s, repr(f.latitude_deg), repr(f.longitude_deg),
                        f.altitude_m, *f.velocity_enu_mps, f.sigma_position_m,
                        f.sigma_velocity_mps])
        w.writerow([36.0, "nan", "nan", "nan", 0, 0, 0, 5, 0.2])      # dropped, noted
    out = tmp_path / "run"
    assert main(["track", "--rocket", "paper", "--fixes", str(path), "--out",
                 str(out)]) == 0
    rows = list(csv.reader((out / "iip.csv").open()))
    assert tuple(rows[0]) == IIP_COLUMNS + ("inside_safety_area",)
    assert len(rows) == 1 + times.size - 1          # one per accepted fix
    assert all(cell != "" for cell in rows[-1])
    assert {r[-1] for r in rows[1:]} <= {"0", "1"}
    # with the launcher setting, each body's landing forecast from the track: the
    # flight's own mission lands them (calm air), within the forecast's budget (0.1 %
    # of the range: test_landing_forecast's, a tenth of EWR 127-1's 1 %)
    out2 = tmp_path / "run2"
    assert main(["track", "--rocket", "paper", "--fixes", str(path), "--out", str(out2),
                 "--elevation-deg", "80", "--azimuth-deg", "45"]) == 0
    rows = list(csv.DictReader((out2 / "iip.csv").open()))
    from sounding_ros.sim.mission import simulate_mission
    mission = simulate_mission(rocket, env, elevation_deg=80.0, azimuth_deg=45.0)
    geod = __import__("pyproj").Geod(ellps="WGS84")
    for body in ("sonde", "motor"):
        last = rows[-1]
        assert last[f"landing_{body}_status"] == "ok", last
        ld = mission.landing(body)
        _, _, d = geod.inv(float(last[f"landing_{body}_longitude_deg"]),
                           float(last[f"landing_{body}_latitude_deg"]),
                           ld.longitude_deg, ld.latitude_deg)
        assert d <= 1e-3 * math.hypot(ld.east_m, ld.north_m), (body, d)
    summary = json.loads((out / "track.json").read_text())
    assert summary["rejected_count"] == 1
    assert summary["rejected"][0]["line"] == 2 + 5
    assert any("line 18" in n for n in summary["notes"])
    assert summary["last_iip"]["drag"]["status"] == "ok"


def test_sounding_track_refuses_a_damaged_fixes_file(tmp_path, capsys):
    from sounding_ros.app.cli import main
    path = tmp_path / "bad.csv"
    path.write_text("time_s,latitude_deg,longitude_deg,altitude_m\n0,39,-105,abc\n")
    assert main(["track", "--fixes", str(path), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "bad.csv" in err and "line 2" in err and "altitude_m" in err


# -- the online filter: one measurement at a time, and its faults --------------------------

def _measurement(f, source="gnss", velocity=True):
    from sounding_ros.tracking.filter import Measurement
    return Measurement(f.time_s, source, (f.latitude_deg, f.longitude_deg, f.altitude_m),
                       SIGMA_P_M ** 2 * np.eye(3),
                       f.velocity_enu_mps if velocity else None,
                       SIGMA_V_MPS ** 2 * np.eye(3) if velocity else None)


def _online(flight, times, **kw):
    from sounding_ros.tracking.filter import OnlineFilter
    rocket, env, res = flight
    return OnlineFilter(rocket, env), _fixes(env, res, times, jump_index=-1, **kw).fixes


def test_the_online_filter_is_the_batch_filter(flight):
    """The same fixes one at a time give the batch ``track``'s estimates (the same
    equations): to round-off."""
    rocket, env, res = flight
    times = np.arange(1.0, 31.0, 1.0)
    fixes = _fixes(env, res, times, jump_index=-1)
    batch = track(rocket, env, fixes)
    filt, _ = _online(flight, times)
    for f, est in zip(fixes.fixes, batch.estimates):
        r = filt.update(_measurement(f))
        assert r.used
        assert r.estimate.state.vector == pytest.approx(est.state.vector, abs=1e-6)
        assert r.estimate.covariance == pytest.approx(est.covariance, rel=1e-9, abs=1e-9)


def test_position_and_velocity_from_two_sources_at_one_epoch(flight):
    """A position then a velocity of the same stamp (two topics): the second is an
    update without a prediction; together they equal the joint 6-D update (independent
    errors) but for one thing: the velocity's local axes are turned to the site's at the
    filter's position, not at the fix's, which differ by the position's correction (a
    few sigma, ~15 m: 15 m / 6.4e6 m = 2.3e-6 rad, of ~1 km/s: 2.3 mm/s), so the states
    agree within a centimetre over the 20 fixes, the covariances to 1e-5."""
    from sounding_ros.tracking.filter import Measurement
    times = np.arange(1.0, 11.0, 0.5)
    joint, fixes = _online(flight, times)
    split, _ = _online(flight, times)
    for f in fixes:
        a = joint.update(_measurement(f))
        b = split.update(_measurement(f, velocity=False))
        c = split.update(Measurement(f.time_s, "velocity", None, None, f.velocity_enu_mps,
                                     SIGMA_V_MPS ** 2 * np.eye(3)))
        assert a.used and b.used and (c.used or c.outcome.value == "not_started")
    assert split.x == pytest.approx(joint.x, abs=1e-2)
    assert split.p == pytest.approx(joint.p, rel=1e-5, abs=1e-9)


def test_each_fault_is_refused_or_bridged_with_its_reason(flight):
    from sounding_ros.tracking.filter import Measurement, Outcome
    times = np.arange(20.0, 40.0, 0.1)
    filt, fixes = _online(flight, times)
    for f in fixes[:50]:                                   # 20.0 .. 24.9 s
        assert filt.update(_measurement(f), now_s=f.time_s).used
    t_last = filt.time_s
    x_before = filt.x.copy()
    # late: a fix older than the last accepted (out of order)
    r = filt.update(_measurement(fixes[45]), now_s=t_last)
    assert r.outcome is Outcome.LATE and "late" in r.reason and "24.500" in r.reason
    # a duplicate stamp
    r = filt.update(_measurement(fixes[49]), now_s=t_last)
    assert r.outcome is Outcome.DUPLICATE and "duplicate" in r.reason
    # NaN: a receiver without a fix
    nan = Measurement(fixes[50].time_s, "gnss", (math.nan, math.nan, math.nan))
    r = filt.update(nan, now_s=fixes[50].time_s)
    assert r.outcome is Outcome.INVALID and "NaN" in r.reason
    # from the future: 60 s ahead of the clock (a wrong epoch)
    fut = _measurement(fixes[-1])
    r = filt.update(fut, now_s=fixes[50].time_s)
    assert r.outcome is Outcome.FUTURE and "after the clock" in r.reason
    assert np.array_equal(filt.x, x_before) and filt.time_s == t_last    # none moved it
    # a 10 km jump: gated, the filter goes on from its prediction
    f = fixes[50]
    jumped = Measurement(f.time_s, "gnss", (f.latitude_deg, f.longitude_deg,
                                            f.altitude_m + 10_000.0),
                         SIGMA_P_M ** 2 * np.eye(3), f.velocity_enu_mps,
                         SIGMA_V_MPS ** 2 * np.eye(3))
    r = filt.update(jumped, now_s=f.time_s)
    assert r.outcome is Outcome.OUTLIER and r.mahalanobis_d2 > r.threshold_d2
    miss_m = float(re.search(r"position ([\d,.]+) m", r.reason).group(1).replace(",", ""))
    assert miss_m == pytest.approx(10_000.0, abs=50.0)
    # a 3 s gap (fixes 51..80 missing): bridged by the prediction, said, and the fix
    # after it accepted, its estimate within the covariance of the truth
    f = fixes[81]
    r = filt.update(_measurement(f), now_s=f.time_s)
    assert r.outcome is Outcome.ACCEPTED and r.bridged_gap
    assert r.gap_s == pytest.approx(3.1, abs=1e-9) and "gap of 3.10 s bridged" in r.reason
    e = np.array(r.estimate.state.position_enu_m) - _truth(flight[2], f.time_s)
    assert float(e @ np.linalg.solve(r.estimate.covariance[:3, :3], e)) < CHI2_3_999
    # and it goes on
    assert all(filt.update(_measurement(g), now_s=g.time_s).used for g in fixes[82:100])


def test_before_liftoff_and_a_velocity_first_are_not_filtered(flight):
    from sounding_ros.tracking.filter import Measurement, Outcome
    filt, fixes = _online(flight, np.arange(1.0, 3.0, 0.5))
    f = fixes[0]
    r = filt.update(Measurement(-1.0, "gnss", (f.latitude_deg, f.longitude_deg,
                                               f.altitude_m)))
    assert r.outcome is Outcome.BEFORE_LIFTOFF and not filt.started
    r = filt.update(Measurement(1.0, "velocity", None, None, (1.0, 2.0, 50.0)))
    assert r.outcome is Outcome.NOT_STARTED
    assert filt.update(_measurement(f)).outcome is Outcome.INITIALISED


def test_liftoff_is_found_from_the_first_fixes(flight):
    """The epoch from the first fixes off the launcher, against the flight's own: the
    fixes are the simulated flight's at 10 Hz from an epoch T0, noisy; the detector
    flies the nominal flight (another setting: elevation 85 deg) and places the first
    fix faster than 10 m/s on it. The bound: the speed's noise (0.2 m/s) over the
    acceleration there (~100 m/s^2 at 0.1-0.3 s) is 2 ms, the setting's gravity term
    1 ms; 20 ms allowed. From positions alone the first fix 50 m off, with 5 m noise at
    ~40 m/s: 0.13 s (3 sigma over the speed there)."""
    from sounding_ros.tracking.filter import LiftoffDetector
    rocket, env, res = flight
    epoch = 1.7e9
    rng = np.random.default_rng(3)
    det = LiftoffDetector(rocket, env, elevation_deg=85.0)
    det_p = LiftoffDetector(rocket, env, elevation_deg=85.0)
    # speeds: on the pad (noise), on the rail (the flight's own rail history), after it
    rail = res.rail
    for t in np.arange(-1.0, 1.0, 0.1):
        if t < 0.0:
            v = 0.0
        elif t < rail.exit_time_s:
            v = float(np.interp(t, rail.time_s, rail.velocity_mps))
        else:
            v = float(np.linalg.norm([np.interp(t, res.time_s, res.velocity_enu_mps[:, k])
                                      for k in range(3)]))
        det.offer(epoch + t, speed_mps=abs(v + rng.normal(0.0, SIGMA_V_MPS)))
    times = np.arange(0.5, 4.0, 0.1)
    for t, f in zip(times, _fixes(env, res, times, jump_index=-1).fixes):
        det_p.offer(epoch + t, position_lla=(f.latitude_deg, f.longitude_deg,
                                             f.altitude_m))
    assert det.detected and abs(det.epoch_s - epoch) < 0.02, det.reason
    assert det_p.detected and abs(det_p.epoch_s - epoch) < 0.13, det_p.reason
    assert "nominal flight" in det.reason


# -- the rehearsal's flights: the track kept through the burn, and the restart ------------

#: the rehearsal's setting (test_tracking_simulator's) and the seeds whose fixes lost the
#: track before the thrust was put on the launcher's axis on the rail (3 and 7: every
#: measurement gated from 0.5 s on; 5: 10 gated in the burn, d^2 up to 48)
REHEARSAL_EL, REHEARSAL_AZ = 84.0, 30.0
LOST_SEEDS = (3, 7, 5)


@pytest.fixture(scope="module")
def rehearsal_env():
    from sounding_ros.env.site import LaunchSite
    from sounding_ros.io.winds import load_environment
    return load_environment("profile_a", LaunchSite.default())


def _rehearsal_fixes(env, seed, rate_hz=2.0):
    from sounding_ros.tracking.truth import SensorErrors, gnss_fixes, true_flight
    truth = true_flight(load_rocket("paper"), env, elevation_deg=REHEARSAL_EL,
                        azimuth_deg=REHEARSAL_AZ, seed=seed)
    # the tracking simulator's defaults: fixes from 2 s before lift-off, 0.1 s latency
    return truth, gnss_fixes(truth, SensorErrors(rate_hz=rate_hz, latency_s=0.1),
                             seed=seed, start_s=-2.0)


def _as_the_node(filt, detector, fixes, end_s):
    """Feed the fixes as flight_tracker does: each a position ("gnss") and a velocity
    ("velocity") with their stamps, kept until the lift-off detector fixes the epoch
    from them, then filtered in stamp order at stamp - epoch. The results, in order."""
    from dataclasses import replace

    from sounding_ros.tracking.filter import Measurement
    waiting, results, epoch = [], [], None
    for f in fixes:
        if f.time_s > end_s:
            break
        for m in (Measurement(f.time_s, "gnss", (f.latitude_deg, f.longitude_deg,
                                                 f.altitude_m)),
                  Measurement(f.time_s, "velocity",
                              velocity_local_mps=f.velocity_local_enu_mps)):
            if epoch is None:
                waiting.append(m)
                hit = (detector.offer(m.time_s, speed_mps=math.hypot(*m.velocity_local_mps))
                       if m.velocity_local_mps is not None
                       else detector.offer(m.time_s, position_lla=m.position_lla))
                if not hit:
                    continue
                epoch, todo = detector.epoch_s, sorted(waiting, key=lambda w: w.time_s)
            else:
                todo = [m]
            results += [filt.update(replace(w, time_s=w.time_s - epoch)) for w in todo]
    return results, epoch


@pytest.mark.parametrize("seed", LOST_SEEDS)
def test_the_seeds_that_lost_the_track_in_the_burn_keep_it(rehearsal_env, seed,
                                                           monkeypatch):
    """The rehearsal's true flight of the seed (its 2 Hz fixes from the pad, lift-off
    found as the node finds it, the launcher's azimuth unknown: north taken, 30 deg
    off), the restart switched off so that the model alone must keep the track: through
    the burn and 60 s, a correct filter gates a good measurement once in 1000, so of
    ~240 at most 3 (Poisson, mean 0.24: beyond 3 with probability 1e-4); the last
    estimate within the 99.9 % ellipsoid of the truth at its time."""
    from scipy.stats import chi2

    import sounding_ros.tracking.filter as flt
    monkeypatch.setattr(flt, "REINIT_OUTLIERS", 10 ** 9)
    rocket = load_rocket("paper")
    truth, fixes = _rehearsal_fixes(rehearsal_env, seed)
    filt = flt.OnlineFilter(rocket, rehearsal_env, launcher_deg=(REHEARSAL_EL, 0.0))
    det = flt.LiftoffDetector(rocket, rehearsal_env, REHEARSAL_EL)
    results, epoch = _as_the_node(filt, det, fixes, 60.0)
    gated = [r for r in results if r.outcome is flt.Outcome.OUTLIER]
    used = [r for r in results if r.used]
    assert len(used) > 200 and len(gated) <= 3, [(r.time_s, r.mahalanobis_d2)
                                                  for r in gated[:5]]
    est = filt.estimate()
    # the truth at the filter's time (its clock is the detected epoch's)
    pos, vel = truth.history.state_at([est.state.time_s + epoch])
    err = est.state.vector - np.concatenate([pos[0], vel[0]])
    d2 = float(err @ np.linalg.solve(est.covariance, err))
    assert d2 <= chi2.ppf(0.999, 6), (d2, err)


def test_the_process_noise_in_the_burn_covers_the_thrust_uncertainty():
    """The thrust acceleration's sigma the filter adds in the burn against the spread
    of the thrust acceleration over a Monte Carlo of the dispersion's own draws of the
    thrust level, burn time and lift-off mass (perturb_rocket, 400 draws): within 15 %
    at mid-burn (the standard error of a sample sigma of 400 is 3.5 %; the linear model
    of +1 sigma steps is the rest), and at ignition and burnout, where the curve is
    steep, several times the 1 % of the thrust level alone."""
    from sounding_ros.planning.dispersion.sampling import perturb_rocket
    from sounding_ros.tracking.filter import PointMassModel
    rocket = load_rocket("paper")
    model = PointMassModel.of(rocket, Environment.standard())
    burn = rocket.burn_time_s
    ts = np.array([0.5 * burn])
    rng = np.random.default_rng(11)
    acc = []
    for _ in range(400):
        rk = perturb_rocket(rocket, {"motor.thrust_scale": 1.0 + 0.01 * rng.standard_normal(),
                                     "motor.burn_time_scale": 1.0 + 0.02 * rng.standard_normal(),
                                     "mass.liftoff_mass_scale":
                                         1.0 + 0.005 * rng.standard_normal()})
        m = rk.motor
        acc.append(np.interp(ts, m.time_s, m.thrust_n) / rk.mass_state(ts)[0])
    spread = float(np.std(np.array(acc)[:, 0], ddof=1))
    # the misalignment's share (across the axis) is left out of the draws: taken out
    own = model.thrust_sigma(ts[0], ts[0])
    a0 = float(np.interp(ts[0], rocket.motor.time_s, rocket.motor.thrust_n)
               / rocket.mass_state(ts)[0][0])
    own_axial = math.sqrt(own ** 2 - 2.0 * (math.radians(0.05) * a0) ** 2)
    assert own_axial == pytest.approx(spread, rel=0.15)
    assert own_axial > 0.01 * a0
    late = model.thrust_sigma(0.98 * burn, 0.98 * burn)
    a_late = float(np.interp(0.98 * burn, rocket.motor.time_s, rocket.motor.thrust_n)
                   / rocket.mass_state(np.array([0.98 * burn]))[0][0])
    assert late > 2.0 * 0.01 * a_late


def test_a_lost_track_is_restarted_from_the_measurements(rehearsal_env):
    """A forced divergence: in the coast the filter's velocity is made 200 m/s wrong.
    The next REINIT_OUTLIERS - 1 measurements are gated (outliers, said), the
    REINIT_OUTLIERS-th restarts the filter from them (REINITIALISED, with its reason,
    counted), and the measurements after it are used again, the estimate back within
    its 99.9 % ellipsoid of the truth. A run shorter than that (a jump of one fix) is
    only gated: no restart."""
    from scipy.stats import chi2

    import sounding_ros.tracking.filter as flt
    rocket = load_rocket("paper")
    truth, fixes = _rehearsal_fixes(rehearsal_env, 3)
    filt = flt.OnlineFilter(rocket, rehearsal_env, launcher_deg=(REHEARSAL_EL, 0.0))
    det = flt.LiftoffDetector(rocket, rehearsal_env, REHEARSAL_EL)
    before = [f for f in fixes if f.time_s <= 40.0]
    after = [f for f in fixes if 40.0 < f.time_s <= 70.0]
    results, epoch = _as_the_node(filt, det, before, 40.0)
    assert all(r.outcome is not flt.Outcome.OUTLIER for r in results if r.time_s > 0)
    filt.x = filt.x.copy()
    filt.x[3:] += np.array([200.0, 0.0, 0.0])
    ms = []
    for f in after:
        ms += [flt.Measurement(f.time_s - epoch, "gnss",
                               (f.latitude_deg, f.longitude_deg, f.altitude_m)),
               flt.Measurement(f.time_s - epoch, "velocity",
                               velocity_local_mps=f.velocity_local_enu_mps)]
    out = [filt.update(m) for m in ms]
    kinds = [r.outcome for r in out]
    n = flt.REINIT_OUTLIERS
    assert kinds[:n - 1] == [flt.Outcome.OUTLIER] * (n - 1), kinds[:n + 2]
    assert kinds[n - 1] is flt.Outcome.REINITIALISED and out[n - 1].used
    assert f"{n} measurements in a row gated" in out[n - 1].reason
    assert filt.reinitialisations == 1
    rest = out[n:]
    assert sum(r.outcome is flt.Outcome.OUTLIER for r in rest) <= 3
    est = filt.estimate()
    pos, vel = truth.history.state_at([est.state.time_s + epoch])
    err = est.state.vector - np.concatenate([pos[0], vel[0]])
    assert float(err @ np.linalg.solve(est.covariance, err)) <= chi2.ppf(0.999, 6)
    # one fix 10 km off (its position and velocity: two measurements) is gated, no more
    f = fixes[-1]
    t = filt.time_s + 0.5
    jump = [filt.update(flt.Measurement(t, "gnss", (f.latitude_deg + 0.1, f.longitude_deg,
                                                    f.altitude_m)))]
    assert jump[0].outcome is flt.Outcome.OUTLIER and filt.consecutive_outliers == 1
    g = after[-1]
    pos, vel = truth.history.state_at([filt.time_s + 0.5 + epoch])
    ok = filt.update(flt.Measurement(filt.time_s + 0.5, "velocity",
                                     velocity_local_mps=tuple(
                                         flt.local_to_site_axes(rehearsal_env,
                                                                g.latitude_deg,
                                                                g.longitude_deg).T @ vel[0])))
    assert ok.outcome is flt.Outcome.ACCEPTED and filt.consecutive_outliers == 0
    assert filt.reinitialisations == 1
