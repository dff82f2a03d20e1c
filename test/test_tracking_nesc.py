"""The tracker against an independent truth with drag (issue 28): NESC check-case 9, the
cannonball shot eastward along the Equator over the rotating WGS-84 Earth with J2 and
US 1976 air (NASA/TM-2015-218675; test/data/nesc, public). Two of the six reference
simulators' trajectories (SIM 01's tabulated atmosphere, SIM 05's equations) become
GNSS fixes with the issue's noise (5 m, 0.1 m/s per axis, 10 Hz), go through
``sounding track``'s library path (``read_fixes``, ``track``, ``iip_series``) with the
cannonball of config/nesc/sphere_drag.yaml, and every IIP is scored against the
reference's own crossing of the impact surface (test/nesc_tracking.py: 3,100 m, where
the references end), its miss by the WGS-84 geodesic of pyproj.

Bounds, both sourced, neither fitted: EWR 127-1's IIP accuracy at the Western Range,
cross- and down-range within 1 % of the IIP range (the issue's; the miss's length is
bounded, which is stricter than each axis); and the issue's honesty figure, the 3-sigma
ellipse (squared Mahalanobis distance d^2 <= 9 in its own axes, 98.9 % for a Gaussian)
holding the true impact for at least 95 % of the fixes after the filter settles. The
settling time (``SETTLE_S`` = 2 s: 20 fixes) is the same as the RocketPy check's
(bench/bench_tracking_accuracy.py); there is no burnout, the ball coasts from its
first fix.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from nesc_tracking import (
    SURFACE_M,
    VEHICLE,
    ellipse_cov,
    environment,
    miss_en_m,
    reference,
    true_range_m,
    write_fixes,
)

from sounding_ros.tracking.filter import iip_series, track
from sounding_ros.tracking.fixes import read_fixes
from sounding_ros.vehicle.rocket import load_rocket

SETTLE_S = 2.0
EWR_SHARE = 0.01
CONTAINED = 0.95


def _scored(rocket, env, ref, seed, tmp_path):
    """The track of the reference's fixes and its IIPs on the surface, for the states
    above it (the IIP of a state under its impact surface is refused: the ball rises
    through 3,100 m at 18.5 s, tops out at 3,260 m at 24 s)."""
    fixes = read_fixes(write_fixes(ref, tmp_path / "fixes.csv", seed))
    result = track(rocket, env, fixes)
    assert not result.rejected and not result.reinitialisations, (
        result.rejected[:3], result.reinitialisations)
    return result, iip_series(rocket, env, result, ground_altitude_m=SURFACE_M)


@pytest.mark.slow
@pytest.mark.parametrize("sim", ["sim_01", "sim_05"])
def test_the_tracked_cannonball_s_iip_lands_on_the_nesc_reference(sim, tmp_path):
    """Five noise draws of one reference's fixes: every IIP within 1 %, and the 3-sigma
    ellipse holding the truth for 95 % of the fixes of the five flights together (one
    flight's 115 IIPs over 11 s are a few independent samples: its own share swings
    from 94 % to 100 % with the draw, bench/bench_tracking_nesc.py)."""
    ref = reference(sim)
    env, rocket = environment(), load_rocket(VEHICLE)
    true_range = true_range_m(ref)
    assert 6000.0 < true_range < 8000.0         # the shot's 6.9 km, as the TM plots it
    shares, d2s = [], []
    for seed in range(1, 6):
        _, series = _scored(rocket, env, ref, seed, tmp_path)
        rows = [r for r in series if r.time_s >= SETTLE_S and r.drag.status.value !=
                "below_surface"]
        assert len(rows) >= 90                  # 10 Hz from 18.6 s to 29.9 s
        for r in rows:
            assert r.drag.ok, (seed, r.time_s, r.drag)
            d = miss_en_m(r.drag.latitude_deg, r.drag.longitude_deg, ref)
            shares.append((float(np.hypot(*d)) / true_range, seed, r.time_s))
            cov = ellipse_cov(r.sigma_major_m, r.sigma_minor_m, r.major_azimuth_deg)
            d2s.append(float(d @ np.linalg.solve(cov, d)))
    worst = max(shares)
    inside = float(np.mean(np.asarray(d2s) <= 9.0))
    print(f"{sim}: IIP miss median {100 * np.median([x for x, _, _ in shares]):.3f} %, "
          f"max {100 * worst[0]:.3f} % of {true_range:.0f} m (seed {worst[1]}, "
          f"{worst[2]:.1f} s); 3-sigma containment {100 * inside:.1f} % of {len(d2s)}")
    assert worst[0] <= EWR_SHARE, worst
    assert inside >= CONTAINED, (inside, sorted(d2s)[-10:])


@pytest.mark.slow
@pytest.mark.parametrize("sim,seed", [("sim_03", 3)])
def test_the_tracked_cannonball_s_fall_flies_through_the_reference_s_last_point(
        sim, seed, tmp_path):
    """Every second from 2 s, the IIP's own fall (``drag_fall``: the zero-angle-of-attack
    coast with drag from the filter's state) flown to the reference's last time (30 s)
    lands on the reference's last point, within the same 1 % of its range from the
    launcher: the fall model and the filter over 2-28 s of look-ahead, through the
    Mach 1.27-0.59 drag the surface's IIPs above see little of."""
    from pyproj import Geod

    from sounding_ros.tracking.iip import drag_fall
    ref = reference(sim)
    env, rocket = environment(), load_rocket(VEHICLE)
    result, _ = _scored(rocket, env, ref, seed, tmp_path)
    t_end = float(ref.time_s[-1])
    geod = Geod(ellps="WGS84")
    end_range = float(geod.inv(0.0, 0.0, ref.longitude_deg[-1], ref.latitude_deg[-1])[2])
    misses = []
    for est in result.estimates:
        t = est.state.time_s
        if t < SETTLE_S or abs(t - round(t)) > 1e-6 or t_end - t < 1.0:
            continue
        _, fall = drag_fall(rocket, est.state, env, max_fall_s=t_end - t)
        assert fall is not None and abs(float(fall.time_s[-1]) - t_end) < 1e-6, t
        lat, lon, h = env.enu_to_latlon(*fall.state[-1, 0:3])
        d = float(geod.inv(float(lon), float(lat), ref.longitude_deg[-1],
                           ref.latitude_deg[-1])[2])
        misses.append((math.hypot(d, float(h) - ref.altitude_m[-1]) / end_range, t))
    assert len(misses) >= 26
    worst = max(misses)
    print(f"{sim}: the fall to {t_end:g} s misses the reference by "
          f"{100 * float(np.median([m for m, _ in misses])):.3f} % median, "
          f"{100 * worst[0]:.3f} % at most (from {worst[1]:g} s) of {end_range:.0f} m")
    assert worst[0] <= EWR_SHARE, worst
