"""The fall model's spread in the IIP ellipse (tracking/fall_spread.py, issue 28): the
reported ellipse must hold the IIP that the true vehicle and wind would give, for
vehicles and winds drawn from the uncertainty model by seeds the spread never uses."""

from __future__ import annotations

import math

import numpy as np
import pytest

import sounding_ros as sr
from sounding_ros.tracking.fall_spread import SPREAD_DRAWS, fall_spread
from sounding_ros.tracking.iip import TrackState, drag_iip, impact_offset_en
from sounding_ros.tracking.truth import true_flight
from sounding_ros.vehicle.rocket import load_rocket

#: a 2-D Gaussian error is inside its 3-sigma ellipse (d^2 <= 9) with probability
#: 1 - exp(-9/2) = 0.989; of 12 independent draws, 10 or fewer inside has probability
#: 0.8 % for a calibrated spread (binomial)
D2_3SIGMA = 9.0
MIN_INSIDE = 11


@pytest.mark.slow
def test_the_spread_holds_the_true_fall_of_vehicles_and_winds_it_never_drew():
    """Six true flights (dispersion draws 1-6 of config/uncertainty.yaml: mass,
    aerodynamics, wind), each from its own state at 20 s and 60 s: the IIP the nominal
    vehicle in the forecast wind predicts, against the IIP of the true vehicle in the
    true wind from the same state. The state's own error is left out (the same state
    on both sides): this checks the fall model's share of the ellipse alone, which the
    state-only ellipse (J P J^T) does not have at all (a rehearsal's held the true IIP
    0.4 % of the time). Measured over draws 1-8 at 20, 50 and 80 s: 24 of 24 inside,
    mean d^2 1.4 (2 for an exact spread: a little conservative)."""
    rocket = load_rocket("paper")
    env = sr.load_environment("profile_a", sr.LaunchSite.default())
    d2, sigmas = [], []
    for seed in range(1, 7):
        tf = true_flight(rocket, env, elevation_deg=84.0, azimuth_deg=30.0, seed=seed)
        asc = tf.mission.ascent
        for t_s in (20.0, 60.0):
            i = int(np.searchsorted(asc.time_s, t_s))
            st = TrackState.from_vector(float(asc.time_s[i]), np.concatenate(
                [asc.state[i, 0:3], asc.velocity_enu_mps[i]]))
            predicted = drag_iip(rocket, st, env)
            truth = drag_iip(tf.rocket, st, tf.environment)
            sp = fall_spread(rocket, st, env, predicted)
            assert sp is not None and sp.draws == SPREAD_DRAWS and sp.failed == 0
            d = impact_offset_en(env, truth, predicted, env.site.altitude_m)
            d2.append(float(d @ np.linalg.solve(sp.covariance_en_m2, d)))
            sigmas.append(math.sqrt(np.linalg.eigvalsh(sp.covariance_en_m2)[1]))
    inside = sum(x <= D2_3SIGMA for x in d2)
    assert inside >= MIN_INSIDE, (inside, d2)
    assert np.mean(d2) <= 4.0, d2          # not overconfident on average (2: exact)
    assert min(sigmas) > 5.0, sigmas       # a spread of metres, not of nothing


def test_the_spread_is_the_same_for_the_same_state_and_moves_with_it():
    """Seeded draws (common random numbers): the same state gives the same spread, a
    later state (less fall left) a smaller one."""
    rocket = load_rocket("paper")
    env = sr.load_environment("profile_a", sr.LaunchSite.default())
    res = sr.simulate(rocket, env, elevation_deg=84.0, azimuth_deg=30.0)
    out = []
    for t_s in (30.0, 30.0, 120.0):
        i = int(np.searchsorted(res.time_s, t_s))
        st = TrackState.from_vector(float(res.time_s[i]), np.concatenate(
            [res.state[i, 0:3], res.velocity_enu_mps[i]]))
        sp = fall_spread(rocket, st, env, drag_iip(rocket, st, env), n=8)
        assert sp is not None
        out.append(np.trace(sp.covariance_en_m2))
    assert out[0] == out[1]
    assert out[2] < out[0]
