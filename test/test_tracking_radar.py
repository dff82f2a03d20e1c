"""Radar in the tracker's EKF (sounding_ros.tracking.filter, tracking/radar_update.py):
checked against the rehearsal's true flight (``tracking.truth.true_flight``: a 6-DoF
dispersion draw of the paper rocket, which the filter's point mass does not share),
sampled by ``truth.radar_measurements`` / ``gnss_fixes`` with seeded noise of the stated
sigmas. The station's geometry itself is held against pyproj in test/test_radar.py."""

from __future__ import annotations

import csv
import json
import math
import re

import numpy as np
import pytest
from scipy.stats import chi2

import sounding_ros.tracking.filter as flt
from sounding_ros.tracking.radar import RadarMeasurement, RadarStation, innovation
from sounding_ros.tracking.truth import SensorErrors, gnss_fixes, radar_measurements
from sounding_ros.vehicle.rocket import load_rocket

EL, AZ, SEED = 84.0, 30.0, 3          # the rehearsal's setting (test_tracking_filter's)
STATION = "config/radar/example_station.yaml"
END_S = 150.0   # to apogee: on the motor's descent (~207 s on) the point mass is not the
#               # spent motor's fall, for GNSS and radar alike (docs/tracking.md)


@pytest.fixture(scope="module")
def world():
    from sounding_ros.env.site import LaunchSite
    from sounding_ros.io.winds import load_environment
    from sounding_ros.tracking.truth import true_flight
    rocket = load_rocket("paper")
    env = load_environment("profile_a", LaunchSite.default())
    truth = true_flight(rocket, env, elevation_deg=EL, azimuth_deg=AZ, seed=SEED)
    return rocket, env, truth, RadarStation.load(STATION)


def _radar(truth, st, end_s=END_S, rate_hz=2.0, seed=SEED):
    return [flt.Measurement.of_radar(RadarMeasurement(
        r.time_s, r.azimuth_deg, r.elevation_deg, r.range_m, r.range_rate_mps), st)
        for r in radar_measurements(truth, st, SensorErrors(rate_hz=rate_hz), seed=seed,
                                    start_s=0.5) if r.time_s <= end_s]


def _gnss(truth, end_s=END_S, seed=SEED):
    out = []
    for f in gnss_fixes(truth, SensorErrors(rate_hz=2.0), seed=seed, start_s=0.5):
        if f.time_s <= end_s:
            out.append(flt.Measurement(
                f.time_s, "gnss", (f.latitude_deg, f.longitude_deg, f.altitude_m),
                f.sigma_position_m ** 2 * np.eye(3), f.velocity_local_enu_mps,
                f.sigma_velocity_mps ** 2 * np.eye(3)))
    return out


def _run(world, measurements, stations=None):
    rocket, env, truth, st = world
    filt = flt.OnlineFilter(rocket, env, stations=[st] if stations is None else stations,
                            launcher_deg=(EL, 0.0))
    ms = sorted(measurements, key=lambda m: m.time_s)
    return filt, [filt.update(m) for m in ms]


def _errors(truth, results, after_s=5.0):
    """(time, 6-D error against the truth, NEES) of every used estimate after
    ``after_s``."""
    out = []
    for r in results:
        if r.used and r.time_s > after_s:
            e = r.estimate
            pos, vel = truth.history.state_at([e.state.time_s])
            err = e.state.vector - np.concatenate([pos[0], vel[0]])
            out.append((r.time_s, err, float(err @ np.linalg.solve(e.covariance, err))))
    return out


def test_the_analytic_jacobian_is_the_central_difference_along_the_flight(world):
    _, env, truth, st = world
    geo = st.geometry(env)
    pos, vel = truth.history.state_at(np.array([2.0, 30.0, 90.0, 140.0]))
    for p, v in zip(pos, vel):
        x = np.concatenate([p, v])
        h, fd = geo.jacobian(x), geo.jacobian_fd(x)
        assert h == pytest.approx(fd, rel=1e-6, abs=1e-9)


def test_a_radar_only_track_converges_and_its_covariance_holds(world):
    """Radar alone (azimuth, elevation, range, range rate of the example station, 2 Hz)
    from 0.5 s to apogee: the filter starts from the radar's position, gates nothing a
    correct filter would not (of 300 at 1e-3 each: at most 3), and its NEES averaged over
    the run is within the chi-square interval's upper side. The errors are correlated
    from update to update, so the run's samples are taken as one per 10 s (15
    independent: chi2(6*15) / 15 at 99.9 %, 9.0); it is measured 3.4, below the matched
    6 by the process noise's assumed floor (the point mass's model error). The check can
    fail: a covariance 3x too small in sigma puts the mean at 31."""
    _, _, truth, _ = world
    filt, res = _run(world, _radar(truth, world[3]))
    assert res[0].outcome is flt.Outcome.INITIALISED and "radar position" in res[0].reason
    assert sum(r.outcome is flt.Outcome.OUTLIER for r in res) <= 3
    assert filt.reinitialisations == 0
    errs = _errors(truth, res)
    nees = np.array([d2 for _, _, d2 in errs])
    n_eff = END_S / 10.0
    assert nees.mean() <= chi2.ppf(0.999, 6 * n_eff) / n_eff, nees.mean()
    assert nees.mean() >= 1.0                 # and not uselessly wide
    assert 9.0 * nees.mean() > chi2.ppf(0.999, 6 * n_eff) / n_eff      # it can fail
    pos_rms = math.sqrt(np.mean([float(e[:3] @ e[:3]) for _, e, _ in errs]))
    assert pos_rms < 10.0, pos_rms           # measured 4.0 m at 9-80 km


def test_gnss_and_radar_together_beat_either_alone(world):
    """The position error's RMS against the truth: with both sources under each alone
    (measured 0.95 m against 1.43 m GNSS and 4.04 m radar, to 120 s)."""
    _, _, truth, st = world
    rms = {}
    for name, ms in (("radar", _radar(truth, st)), ("gnss", _gnss(truth)),
                     ("both", _radar(truth, st) + _gnss(truth))):
        _, res = _run(world, ms)
        assert not [r for r in res if r.outcome is flt.Outcome.OUTLIER][3:], name
        errs = _errors(truth, res)
        rms[name] = math.sqrt(np.mean([float(e[:3] @ e[:3]) for _, e, _ in errs]))
    assert rms["both"] < min(rms["gnss"], rms["radar"]), rms


def test_the_linearisation_error_is_small_in_steady_state_and_not_after_a_start(world):
    """The model's second-order error over the prediction's spread, in the
    measurement's sigmas: at each update draw 200 states from the predicted covariance
    and take |h(x + dx) - h(x) - H dx| (azimuth wrapped). In steady state (after 5 s:
    ranges 9-80 km, spreads of metres) it is under 0.01 sigma in angle and range and 0.05
    in range rate (measured 0.0005-0.003 and 0.02); at the first update after the
    start (the 300 m/s velocity prior) it is over 1 sigma: there the update iterates."""
    _, env, truth, st = world
    filt = flt.OnlineFilter(world[0], env, stations=[st], launcher_deg=(EL, 0.0))
    geo = filt.geometry(st.name)
    sig = np.array([st.sigma_azimuth_deg, st.sigma_elevation_deg, st.sigma_range_m,
                    st.sigma_range_rate_mps])
    rng = np.random.default_rng(0)
    steady, first = [], None
    for k, m in enumerate(_radar(truth, st, end_s=120.0)):
        if filt.started and (first is None or k % 4 == 0):
            x, p = filt.predict(m.time_s)
            dx = (np.linalg.cholesky(0.5 * (p + p.T)) @ rng.standard_normal((6, 200))).T
            h, z0 = geo.jacobian(x), geo.measure_vector(x)
            e = np.array([innovation(geo.measure_vector(x + d), z0) - h @ d for d in dx])
            rel = np.sqrt(np.mean(e ** 2, axis=0)) / sig
            if first is None:
                first = rel
            elif m.time_s > 5.0:
                steady.append(rel)
        filt.update(m)
    worst = np.max(steady, axis=0)
    assert np.all(worst[:3] < 0.01) and worst[3] < 0.05, worst
    assert first[0] > 1.0 and first[3] > 1.0, first


def test_a_lost_radar_track_restarts_from_a_radar_position(world):
    """A forced divergence (the velocity 200 m/s wrong at 60 s), radar alone: the
    REINIT_OUTLIERS-th gated measurement restarts the filter from the radar's position,
    and the iterated update brings it back within its 99.9 % ellipsoid of the truth;
    the outliers' reasons name the station and the miss in the measured units."""
    rocket, env, truth, st = world
    filt = flt.OnlineFilter(rocket, env, stations=[st], launcher_deg=(EL, 0.0))
    out = []
    for m in _radar(truth, st, end_s=80.0):
        if abs(m.time_s - 60.0) < 1e-9:
            filt.x = filt.x.copy()
            filt.x[3:] += np.array([200.0, 0.0, 0.0])
        out.append(filt.update(m))
    gated = [r for r in out if r.outcome is flt.Outcome.OUTLIER]
    assert gated and "station 'radar_sw' missed by azimuth" in gated[0].reason
    assert re.search(r"range [+-][\d,.]+ m, range rate [+-][\d,.]+ m/s", gated[0].reason)
    restarts = [r for r in out if r.outcome is flt.Outcome.REINITIALISED]
    assert len(restarts) == 1 and "the radar position of station 'radar_sw'" in \
        restarts[0].reason
    est = filt.estimate()
    pos, vel = truth.history.state_at([est.state.time_s])
    err = est.state.vector - np.concatenate([pos[0], vel[0]])
    assert float(err @ np.linalg.solve(est.covariance, err)) <= chi2.ppf(0.999, 6)


def test_the_azimuth_wraps_across_north(world):
    """A station 11 km south of the launcher and 1.7 km east: the vehicle (flying
    north-east) is first west of its meridian (azimuth ~355 deg), then east (~5 deg
    and up). Wrapped, nothing is gated; the innovation of 359.99 against 0.01 deg is
    -0.02, not 359.98."""
    rocket, env, truth, _ = world
    south = RadarStation("south", env.site.latitude_deg - 0.1,
                         env.site.longitude_deg + 0.02, env.site.altitude_m,
                         sigma_range_rate_mps=0.5)
    ms = _radar(truth, south, end_s=60.0)
    az = np.array([m.radar.azimuth_deg for m in ms])
    assert np.any(az > 350.0) and np.any(az < 10.0)
    _, res = _run(world, ms, stations=[south])
    assert all(r.used for r in res), [r.reason for r in res if not r.used][:3]
    assert innovation(np.array([359.99, 0, 0]), np.array([0.01, 0, 0]))[0] == \
        pytest.approx(-0.02)


def test_straight_above_the_antenna_only_the_range_is_used(world):
    """The filter started (in the coast: no thrust to move it) from a fix 3 km straight
    above a station at the launcher: the
    azimuth and elevation rows are NaN there, so the update uses the range and the range
    rate (2 degrees of freedom: the gate chi2(2)) and says so; 20 km off, all four."""
    rocket, env, _, _ = world
    st = RadarStation("pad", env.site.latitude_deg, env.site.longitude_deg,
                      env.site.altitude_m, sigma_range_rate_mps=0.5)
    for east_m, dof in ((0.0, 2), (20_000.0, 4)):
        filt = flt.OnlineFilter(rocket, env, stations=[st])
        lat, lon, h = env.enu_to_latlon(east_m, 0.0, 3000.0)
        filt.update(flt.Measurement(100.0, "gnss", (float(lat), float(lon), float(h)),
                                    np.eye(3), (0.0, 0.0, 1.0), 0.01 * np.eye(3)))
        x, _ = filt.predict(100.5)
        z = filt.geometry("pad").measure_vector(x)
        r = filt.update(flt.Measurement.of_radar(RadarMeasurement(
            100.5, float(z[0]), float(z[1]), float(z[2]), float(z[3])), st))
        assert r.outcome is flt.Outcome.ACCEPTED, r.reason
        assert r.threshold_d2 == pytest.approx(chi2.ppf(0.999, dof))
        assert ("straight above station 'pad'" in r.reason) == (dof == 2), r.reason
        if dof == 2:
            assert "azimuth and elevation not used, range and range rate only" in r.reason


def test_an_unknown_or_misplaced_station_is_refused_and_the_filter_goes_on(world):
    rocket, env, truth, st = world
    ms = _radar(truth, st, end_s=5.0)
    filt, res = _run(world, ms[:4])
    other = RadarStation("nobody", 40.1, 100.1, 1000.0)
    r = filt.update(flt.Measurement.of_radar(ms[4].radar, other))
    assert r.outcome is flt.Outcome.UNKNOWN_STATION
    assert "'nobody' is not a known station" in r.reason and "'radar_sw'" in r.reason
    assert STATION in r.reason                       # the known one's file named
    moved = RadarStation(st.name, st.latitude_deg + 1e-4, st.longitude_deg,
                         st.altitude_m)              # 11 m north of its file's
    r = filt.update(flt.Measurement.of_radar(ms[4].radar, moved))
    assert r.outcome is flt.Outcome.STATION_MISMATCH and "11.1" in r.reason
    assert "tolerance 1 m" in r.reason
    assert filt.update(ms[4]).outcome is flt.Outcome.ACCEPTED       # it goes on
    # and a filter that knows no station refuses every radar measurement, said
    lone = flt.OnlineFilter(rocket, env)
    r = lone.update(ms[0])
    assert r.outcome is flt.Outcome.UNKNOWN_STATION and "known: none" in r.reason


@pytest.mark.parametrize("change, text", [
    ({"range_m": -5.0}, "range_m = -5.0"), ({"range_m": 0.0}, "a range must be positive"),
    ({"azimuth_deg": math.nan}, "azimuth_deg = nan: not finite"),
    ({"elevation_deg": 95.0}, "elevation_deg = 95.0: outside"),
    ({"range_rate_mps": math.inf}, "range_rate_mps = inf"),
    ({"sigma_range_m": -1.0}, "sigma_range_m = -1.0")])
def test_a_damaged_radar_measurement_is_invalid(world, change, text):
    from dataclasses import replace
    rocket, env, _, st = world
    good = RadarMeasurement(1.0, 10.0, 45.0, 9000.0, 100.0)
    filt = flt.OnlineFilter(rocket, env, stations=[st])
    r = filt.update(flt.Measurement.of_radar(replace(good, **change), st))
    assert r.outcome is flt.Outcome.INVALID and text in r.reason, r.reason
    r = filt.update(flt.Measurement(1.0, "radar/x", radar=good))
    assert r.outcome is flt.Outcome.INVALID and "without its station" in r.reason


# -- the batch track and the command line ------------------------------------------------

def _write_radar(path, ms, damage_line=None):
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["time_s", "azimuth_deg", "elevation_deg", "range_m", "range_rate_mps"])
        for k, m in enumerate(ms):
            r = m.radar
            w.writerow([r.time_s, "abc" if k == damage_line else repr(r.azimuth_deg),
                        repr(r.elevation_deg), repr(r.range_m), repr(r.range_rate_mps)])


def test_the_batch_track_is_the_online_filter_over_both_sources(world, tmp_path):
    from sounding_ros.tracking.fixes import FixFile, GnssFix
    from sounding_ros.tracking.radar_fixes import read_radar
    rocket, env, truth, st = world
    radar = _radar(truth, st, end_s=20.0)
    path = tmp_path / "radar.csv"
    _write_radar(path, radar)
    fixes = FixFile("fixes", tuple(GnssFix(m.time_s, *m.position_lla, m.velocity_local_mps,
                                           5.0, 0.1, k + 2)
                                   for k, m in enumerate(_gnss(truth, end_s=20.0))))
    res = flt.track(rocket, env, fixes, radar=[read_radar(path, st)])
    _, online = _run(world, _gnss(truth, end_s=20.0) + radar)   # ties: GNSS first
    used = [r for r in online if r.used]
    assert len(res.estimates) == len(used)
    assert res.estimates[-1].state.vector == pytest.approx(
        used[-1].estimate.state.vector, abs=1e-6)
    counts = res.counts()
    assert counts["radar/radar_sw"]["measurements"] == len(radar)
    assert counts["gnss"]["used"] + counts["radar/radar_sw"]["used"] == len(used)


def test_sounding_track_with_a_radar_alone(world, tmp_path):
    """Radar only (no --fixes) through the command line, default environment (the
    flight flown here in it), track.json counting the source."""
    from sounding_ros.app.cli import main
    from sounding_ros.env.environment import Environment
    from sounding_ros.sim.ascent import simulate
    rocket, _, _, st = world
    env = Environment.standard()
    res = simulate(rocket, env, elevation_deg=80.0, azimuth_deg=45.0)
    geo = st.geometry(env)
    rng = np.random.default_rng(5)
    ms = []
    for t in np.arange(20.0, 36.0, 0.5):
        x = np.array([np.interp(t, res.time_s, res.state[:, k]) for k in range(3)]
                     + [np.interp(t, res.time_s, res.velocity_enu_mps[:, k])
                        for k in range(3)])
        z = geo.measure_vector(x) + rng.standard_normal(4) * [0.01, 0.01, 5.0, 0.5]
        ms.append(flt.Measurement.of_radar(RadarMeasurement(float(t), float(z[0]) % 360,
                                                            *map(float, z[1:])), st))
    path = tmp_path / "radar.csv"
    _write_radar(path, ms)
    out = tmp_path / "run"
    assert main(["track", "--radar", STATION, "--radar-track", str(path), "--out",
                 str(out)]) == 0
    summary = json.loads((out / "track.json").read_text())
    assert summary["fixes_file"] is None
    (src,) = summary["sources"]
    assert src["source"] == "radar/radar_sw" and src["measurements"] == len(ms)
    assert src["used"] + src["rejected"] == len(ms) and src["rejected"] <= 1
    assert summary["last_iip"]["drag"]["status"] == "ok"


def test_sounding_track_names_a_damaged_radar_row(world, tmp_path, capsys):
    from sounding_ros.app.cli import main
    _, _, truth, st = world
    path = tmp_path / "bad_radar.csv"
    _write_radar(path, _radar(truth, st, end_s=5.0), damage_line=3)
    assert main(["track", "--radar", STATION, "--radar-track", str(path), "--out",
                 str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "bad_radar.csv" in err and "line 5" in err and "azimuth_deg" in err
    assert main(["track", "--radar", STATION, "--out", str(tmp_path / "o")]) == 2
    assert "give them in pairs" in capsys.readouterr().err


# -- the ROS input: RadarTrack messages --------------------------------------------------

def test_a_radar_track_message_becomes_a_measurement(world, tmp_path):
    from sounding_ros.config import ConfigError
    from sounding_ros.ros.radar_input import (
        load_stations,
        measurement_from_radar_track,
        radar_topics,
        station_paths,
    )
    from sounding_ros.ros.tracking_sim_msgs import radar_msg
    rocket, env, truth, st = world
    assert station_paths(f" {STATION}, ,") == [STATION]
    assert station_paths([STATION, ""]) == [STATION]
    stations = load_stations(station_paths([STATION]))
    assert radar_topics(stations) == {"tracking/radar/radar_sw": "radar_sw"}
    with pytest.raises(ConfigError, match="one file per station"):
        load_stations([STATION, STATION])
    sim = radar_measurements(truth, st, SensorErrors(rate_hz=2.0), seed=SEED, start_s=0.5)
    filt = flt.OnlineFilter(rocket, env, stations=stations.values())
    for s in sim[:6]:
        m, why = measurement_from_radar_track(radar_msg(s, 0), s.time_s)
        assert m is not None and why == "" and m.source == "radar/radar_sw"
        assert filt.update(m).used
    bad = radar_msg(sim[6], 0)
    bad.station_latitude_deg = math.nan
    m, why = measurement_from_radar_track(bad, sim[6].time_s)
    assert m is None and "latitude_deg = nan" in why and "radar/radar_sw" in why
    bad = radar_msg(sim[6], 0)
    bad.station_name = "radar_ne"
    m, _ = measurement_from_radar_track(bad, sim[6].time_s)
    r = filt.update(m)
    assert r.outcome is flt.Outcome.UNKNOWN_STATION and "'radar_ne'" in r.reason
