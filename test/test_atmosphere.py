"""The standard atmosphere against the published tables of U.S. Standard Atmosphere 1976,
and the measured-profile override and lookup table built on it."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from sounding_ros.env.atmosphere import Atmosphere, AtmosphereState, us76

# Geometric altitude (m) -> T (K), p (Pa), rho (kg/m^3): the standard's tables at the
# layer boundaries (geopotential 0, 11, 20, 32, 47, 51, 71 km and geometric 86 km).
LAYER_BOUNDARIES = [
    (0.0, 288.15, 101325.0, 1.2250),
    (11019.1, 216.65, 22632.1, 0.36392),
    (20063.1, 216.65, 5474.89, 0.088035),
    (32161.9, 228.65, 868.019, 0.013225),
    (47350.1, 270.65, 110.906, 0.0014275),
    (51412.5, 270.65, 66.9389, 0.00086160),
    (71802.0, 214.65, 3.95642, 0.000064211),
    (86000.0, 186.87, 0.37338, 6.958e-6),
]

# Above 86 km, where pressure and density are approximated.
THERMOSPHERE = [
    (90e3, 186.87, 0.18359, 3.416e-6),
    (100e3, 195.08, 0.032011, 5.604e-7),
    (110e3, 240.0, 0.0071042, 9.661e-8),
    (120e3, 360.0, 0.0025381, 2.222e-8),
]

# A few levels of a sparse "sounding", with a layer boundary (11 km) between levels.
LEVELS_M = np.array([500.0, 2000.0, 5000.0, 9000.0, 14000.0, 20000.0, 24000.0])


def rel(a, b):
    return np.abs(np.asarray(a) / np.asarray(b) - 1.0)


# ---- the standard ------------------------------------------------------------------

@pytest.mark.parametrize("z_m, t_k, p_pa, rho", LAYER_BOUNDARIES)
def test_layer_boundaries_match_the_standard_tables(z_m, t_k, p_pa, rho):
    s = us76(z_m)
    assert rel(s.temperature_k, t_k) < 1e-3
    assert rel(s.pressure_pa, p_pa) < 1e-3
    assert rel(s.density_kgpm3, rho) < 1e-3


def test_sea_level_speed_of_sound_and_viscosity():
    s = us76(0.0)
    assert rel(s.speed_of_sound_mps, 340.294) < 1e-3
    assert rel(s.dynamic_viscosity_pas, 1.7894e-5) < 1e-3


@pytest.mark.parametrize("z_m, t_k, p_pa, rho", THERMOSPHERE)
def test_thermosphere_within_five_percent(z_m, t_k, p_pa, rho):
    s = us76(z_m)
    assert abs(s.temperature_k - t_k) < 0.5
    assert rel(s.pressure_pa, p_pa) < 0.05
    assert rel(s.density_kgpm3, rho) < 0.05


def test_pressure_and_density_decrease_monotonically():
    s = us76(np.arange(-5000.0, 150_001.0, 10.0))
    assert np.all(np.diff(s.pressure_pa) < 0.0)
    assert np.all(np.diff(s.density_kgpm3) < 0.0)
    assert np.all(np.isfinite(s.speed_of_sound_mps) & np.isfinite(s.dynamic_viscosity_pas))


def test_continuous_across_86_km():
    s = us76(np.array([85_999.9, 86_000.1]))
    for name, (below, above) in zip(AtmosphereState._fields, s):
        assert rel(above, below) < 1e-4, name


def test_above_150_km_decays_isothermally():
    s = us76(np.array([150e3, 200e3, 300e3]))
    assert np.all(s.temperature_k == s.temperature_k[0])
    assert np.all(np.diff(s.pressure_pa) < 0.0) and np.all(s.pressure_pa > 0.0)


def test_shapes_are_preserved():
    z = np.linspace(-5000.0, 140e3, 12).reshape(3, 4)
    s = us76(z)
    for name, v in zip(AtmosphereState._fields, s):
        assert np.shape(v) == (3, 4), name
        np.testing.assert_allclose(v.reshape(-1), getattr(us76(z.reshape(-1)), name))
    scalar = us76(1000.0)
    assert all(np.ndim(v) == 0 for v in scalar)
    assert float(scalar.temperature_k) == pytest.approx(281.65, abs=0.01)


def test_nan_altitude_gives_nan():
    s = us76(np.array([np.nan, 0.0]))
    assert all(np.isnan(v[0]) and np.isfinite(v[1]) for v in s)


def test_module_does_not_import_ros():
    code = "import sys, sounding_ros.env.atmosphere; sys.exit('rclpy' in sys.modules)"
    assert subprocess.run([sys.executable, "-c", code]).returncode == 0


# ---- profiles ----------------------------------------------------------------------

def test_standard_atmosphere_is_us76():
    z = np.linspace(-3000.0, 160e3, 101)
    for a, b in zip(Atmosphere.standard().at(z), us76(z)):
        np.testing.assert_array_equal(a, b)


def test_profile_of_us76_reproduces_us76():
    s = us76(LEVELS_M)
    atm = Atmosphere.from_profile(LEVELS_M, s.temperature_k, s.pressure_pa, blend_m=4000.0)
    z = np.concatenate((np.linspace(-2000.0, LEVELS_M[-1], 300),
                        np.linspace(LEVELS_M[-1] + 4000.0, 120e3, 100)))
    for name, a, b in zip(AtmosphereState._fields, atm.at(z), us76(z)):
        assert np.max(rel(a, b)) < 5e-3, name


def test_missing_pressure_comes_from_the_hydrostatic_equation():
    s = us76(LEVELS_M)
    p = np.where(np.arange(LEVELS_M.size) % 3 == 1, s.pressure_pa, np.nan)
    atm = Atmosphere.from_profile(LEVELS_M, s.temperature_k, p)
    got = atm.at(LEVELS_M)
    assert np.max(rel(got.pressure_pa, s.pressure_pa)) < 1e-4
    assert np.max(rel(got.density_kgpm3, s.density_kgpm3)) < 1e-4


def test_temperature_from_pressure_and_density():
    s = us76(LEVELS_M)
    atm = Atmosphere.from_profile(LEVELS_M, pressure_pa=s.pressure_pa,
                                  density_kgpm3=s.density_kgpm3)
    assert np.max(np.abs(atm.at(LEVELS_M).temperature_k - s.temperature_k)) < 1e-6


def test_warm_profile_blends_back_into_us76():
    z = LEVELS_M + 1000.0
    top = z[-1]
    atm = Atmosphere.from_profile(z, temperature_k=us76(z).temperature_k + 10.0,
                                  blend_m=5000.0)
    got = atm.at(z)
    np.testing.assert_allclose(got.temperature_k - us76(z).temperature_k, 10.0, atol=1e-9)
    # Pressure starts at the model's and grows relative to it in the warmer column.
    assert rel(got.pressure_pa[0], us76(z[0]).pressure_pa) < 1e-12
    assert np.all(np.diff(got.pressure_pa / us76(z).pressure_pa) > 0.0)
    # Half-way through the blend, half the offset; from top + blend up, the model.
    assert atm.at(top + 2500.0).temperature_k - us76(top + 2500.0).temperature_k == \
        pytest.approx(5.0, abs=1e-9)
    high = np.linspace(top + 5000.0, 150e3, 50)
    for name, a, b in zip(AtmosphereState._fields, atm.at(high), us76(high)):
        assert np.max(rel(a, b)) < 1e-12, name
    # Below the lowest level: the offset holds, pressure follows hydrostatically
    # (warmer air, so it rises more slowly than the model's going down).
    ground = np.array([-1000.0, 0.0])
    low = atm.at(ground)
    np.testing.assert_allclose(low.temperature_k - us76(ground).temperature_k, 10.0,
                               atol=1e-9)
    assert np.all(low.pressure_pa < us76(ground).pressure_pa)


def test_measured_density_is_kept():
    s = us76(LEVELS_M)
    rho = s.density_kgpm3 * 0.99
    atm = Atmosphere.from_profile(LEVELS_M, s.temperature_k, s.pressure_pa, rho)
    np.testing.assert_allclose(atm.at(LEVELS_M).density_kgpm3, rho, rtol=1e-12)


@pytest.mark.parametrize("kwargs, words", [
    (dict(altitude_m=[0.0, 100.0, 100.0, 300.0]), ["level 2", "100 m"]),
    (dict(altitude_m=[0.0, 100.0, 200.0, 150.0]), ["level 3", "150 m"]),
    (dict(altitude_m=[0.0, np.nan]), ["level 1", "nan"]),
    (dict(altitude_m=[0.0, 100.0], temperature_k=[280.0, -3.0]),
     ["level 1", "temperature_k", "-3.0"]),
    (dict(altitude_m=[0.0, 100.0], pressure_pa=[0.0, 1e5]), ["level 0", "pressure_pa"]),
    (dict(altitude_m=[0.0, 100.0], density_kgpm3=[1.2, np.inf]),
     ["level 1", "density_kgpm3", "inf"]),
    (dict(altitude_m=[0.0, 100.0], temperature_k=[280.0, 279.0, 278.0]),
     ["temperature_k", "2 levels"]),
    (dict(altitude_m=[], temperature_k=[]), ["non-empty"]),
    (dict(altitude_m=[0.0, 100.0], blend_m=0.0), ["blend_m"]),
])
def test_bad_profiles_are_rejected_by_level(kwargs, words):
    with pytest.raises(ValueError) as err:
        Atmosphere.from_profile(**kwargs)
    for word in words:
        assert word in str(err.value)


def test_cache_key_follows_the_profile():
    s = us76(LEVELS_M)
    key = Atmosphere.from_profile(LEVELS_M, s.temperature_k).cache_key()
    assert key == Atmosphere.from_profile(LEVELS_M, s.temperature_k).cache_key()
    assert key != Atmosphere.from_profile(LEVELS_M, s.temperature_k + 0.1).cache_key()
    assert key != Atmosphere.standard().cache_key()
    assert Atmosphere.standard().cache_key() == Atmosphere.standard().cache_key()
    assert len(key) == 16


def test_atmosphere_is_immutable():
    atm = Atmosphere.standard()
    with pytest.raises(AttributeError):
        atm._knot_m = np.zeros(1)  # noqa: SLF001 (the point of the test)


# ---- the lookup table --------------------------------------------------------------

@pytest.mark.parametrize("warm", [False, True])
def test_table_interpolates_like_at(warm):
    atm = Atmosphere.standard()
    if warm:
        atm = Atmosphere.from_profile(LEVELS_M, us76(LEVELS_M).temperature_k + 10.0)
    tab = atm.table()
    n = tab.temperature_k.size
    assert tab.h0_m == -2000.0 and tab.step_m == 20.0
    assert tab.h0_m + (n - 1) * tab.step_m >= 150e3
    columns = ("temperature_k", "log_pressure", "log_density", "speed_of_sound_mps",
               "dynamic_viscosity_pas")
    for name in columns:
        arr = getattr(tab, name)
        assert arr.dtype == np.float64 and arr.flags.c_contiguous and arr.shape == (n,)

    h = np.random.default_rng(76).uniform(-2000.0, 150e3, 500)
    grid = tab.h0_m + tab.step_m * np.arange(n)

    def lookup(name):
        return np.interp(h, grid, getattr(tab, name))

    truth = atm.at(h)
    assert np.max(rel(lookup("temperature_k"), truth.temperature_k)) < 1e-4
    assert np.max(rel(np.exp(lookup("log_pressure")), truth.pressure_pa)) < 1e-4
    assert np.max(rel(np.exp(lookup("log_density")), truth.density_kgpm3)) < 1e-4
    assert np.max(rel(lookup("speed_of_sound_mps"), truth.speed_of_sound_mps)) < 1e-4
    assert np.max(rel(lookup("dynamic_viscosity_pas"), truth.dynamic_viscosity_pas)) < 1e-4


def test_table_rejects_bad_ranges():
    with pytest.raises(ValueError):
        Atmosphere.standard().table(1000.0, 0.0)
    with pytest.raises(ValueError):
        Atmosphere.standard().table(step_m=0.0)
