"""Several motors in one stage (``motors:``, ``vehicle.rocket.cluster_motor``) against
independent truth: a boost and a sustain motor of different exhaust velocities fired in
sequence follow the rocket equation burn by burn (each motor's propellant burns with its
own impulse); two motors lit together fly as the one motor of twice the thrust and
propellant; YAML errors name the field."""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest

from sounding_ros.config import ConfigError, Section
from sounding_ros.env.environment import Earth, Environment
from sounding_ros.env.site import LaunchSite
from sounding_ros.sim.ascent import FlightOptions, simulate
from sounding_ros.sim.kernels import core
from sounding_ros.vehicle.rocket import rocket_from_section

G = 9.80665
SITE = LaunchSite(latitude_deg=30.0, longitude_deg=10.0, altitude_m=0.0)
NO_AERO = {"mach": [0.0], "axial_force_coefficient_power_off": 0.0,
           "normal_force_slope_per_rad": 0.0, "center_of_pressure_from_nose_m": 1.5}

# boost: 4000 N for 2 s on 8 kg (exhaust velocity 1000 m/s); sustain, lit at 2 s:
# 1000 N for 6 s on 12 kg (500 m/s)
BOOST = {"name": "boost", "time_s": [0.0, 2.0], "thrust_n": [4000.0, 4000.0],
         "propellant_mass_kg": 8.0}
SUSTAIN = {"name": "sustain", "time_s": [0.0, 6.0], "thrust_n": [1000.0, 1000.0],
           "propellant_mass_kg": 12.0, "delay_s": 2.0}
ROCKET = {
    "name": "boost-sustain",
    "geometry": {"length_m": 2.0, "diameter_m": 0.2},
    "mass": {"liftoff_kg": 50.0, "burnout_kg": 30.0, "cm_liftoff_from_nose_m": 1.0,
             "cm_burnout_from_nose_m": 0.9,
             "inertia_liftoff_kgm2": {"xx": 0.3, "yy": 15.0, "zz": 15.0},
             "inertia_burnout_kgm2": {"xx": 0.2, "yy": 10.0, "zz": 10.0}},
    "motors": [BOOST, SUSTAIN],
    "aerodynamics": NO_AERO,
    "rail": {"length_m": 4.0, "front_button_from_nose_m": 0.5,
             "aft_button_from_nose_m": 1.5},
}


def rocket(**changes):
    data = copy.deepcopy(ROCKET)
    data.update(changes)
    return rocket_from_section(Section(data, source="<test>"))


def fly(r):
    env = Environment(site=SITE, earth=Earth.flat(G))
    return simulate(r, env, elevation_deg=90.0,
                    options=FlightOptions(stop="apogee", q_crossings_pa=()))


def test_boost_then_sustain_follow_the_rocket_equation_burn_by_burn():
    """Vertical, vacuum, constant g: v = 1000 ln(50/(50 - 4t)) - g t for the boost,
    then + 500 ln(42/(42 - 2(t - 2))) - g (t - 2) for the sustainer. Burned with the
    cluster's total impulse instead, the boost would take 11.4 kg, not 8."""
    r = rocket()
    assert r.motor.burn_time_s == pytest.approx(8.0, abs=1e-12)
    assert r.motor.total_impulse_ns == pytest.approx(14000.0, abs=0.01)
    res = fly(r)

    def v(t):
        if t <= 2.0:
            return 1000.0 * math.log(50.0 / (50.0 - 4.0 * t)) - G * t
        return (1000.0 * math.log(50.0 / 42.0) - 2.0 * G
                + 500.0 * math.log(42.0 / (42.0 - 2.0 * (t - 2.0))) - G * (t - 2.0))

    bo = res.event("burnout")
    assert bo.time_s == pytest.approx(8.0, abs=1e-12)
    assert float(np.linalg.norm(bo.state[3:6])) == pytest.approx(v(8.0), abs=2e-3)
    burn = res.time_s <= 8.0
    ts, speed, mass = (res.time_s[burn], res.obs[burn, core.OBS_SPEED],
                       res.obs[burn, core.OBS_MASS])
    assert ts.size > 10
    assert np.max(np.abs(speed - [v(t) for t in ts])) < 2e-3
    # the mass: 4 kg/s for the boost, 2 kg/s for the sustainer
    exact = np.where(ts <= 2.0, 50.0 - 4.0 * ts, 42.0 - 2.0 * (ts - 2.0))
    assert np.max(np.abs(mass - exact)) < 1e-4


def test_two_motors_lit_together_fly_as_one_of_twice_their_thrust():
    half = {"time_s": [0.0, 1.0, 4.0], "thrust_n": [0.0, 1250.0, 1250.0],
            "propellant_mass_kg": 10.0}
    whole = {"time_s": [0.0, 1.0, 4.0], "thrust_n": [0.0, 2500.0, 2500.0],
             "propellant_mass_kg": 20.0}
    data = copy.deepcopy(ROCKET)
    del data["motors"]
    one = rocket_from_section(Section(dict(data, motor=whole), source="<test>"))
    two = rocket(motors=[half, dict(half, name="twin")])
    a, b = fly(one), fly(two)
    assert b.event("apogee").altitude_m == pytest.approx(a.event("apogee").altitude_m,
                                                         rel=1e-9)
    assert b.event("apogee").time_s == pytest.approx(a.event("apogee").time_s, abs=1e-9)


@pytest.mark.parametrize("changes, field, words", [
    ({"motor": BOOST}, "motors", "not both"),
    ({"motors": [dict(BOOST, delay_s=1.0), SUSTAIN]}, "motors", "delay_s 0"),
    ({"motors": [BOOST, dict(SUSTAIN, nozzle_from_nose_m=1.8)]},
     "motors[1].nozzle_from_nose_m", "thrust line"),
    ({"motors": [dict(BOOST, nozzle_exit_area_m2=0.01),
                 dict(SUSTAIN, nozzle_exit_area_m2=0.01)]},
     "motors[1].nozzle_exit_area_m2", "together"),
    ({"motors": [dict(BOOST, nozzle_exit_area_m2=0.01), SUSTAIN]},
     "motors[0].nozzle_exit_area_m2", "whole of the stage's burn"),
    ({"motors": [BOOST, dict(SUSTAIN, propellant_mass_kg=30.0)]}, "motors", "differs"),
    ({"motors": []}, "motors", "at least one"),
])
def test_bad_motors_name_the_field(changes, field, words):
    with pytest.raises(ConfigError) as err:
        rocket(**changes)
    assert err.value.field == field
    assert words in str(err.value)


def test_a_lower_stage_with_motors():
    """A booster of two motors in a stack: the stage's burn is its cluster's."""
    from test_staging import VEHICLE
    data = copy.deepcopy(VEHICLE)
    m = data["lower_stages"][0].pop("motor")
    data["lower_stages"][0]["motors"] = [dict(m, propellant_mass_kg=30.0,
                                              thrust_n=[5000.0, 5000.0]),
                                         dict(m, propellant_mass_kg=30.0, name="b",
                                              thrust_n=[5000.0, 5000.0])]
    r = rocket_from_section(Section(data, source="<test>"))
    assert r.lower_stages[0].motor.total_impulse_ns == pytest.approx(30000.0)
    res = fly(r)
    st = {x.stage: x for x in res.staging}
    # the same burn as the one 10 kN motor of test_staging: v_e 500 m/s, 150 -> 90 kg
    assert st["booster"].burnout_velocity_mps == pytest.approx(
        500.0 * math.log(150.0 / 90.0) - G * 3.0, abs=1e-3)
