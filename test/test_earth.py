"""Tests of ``sounding_ros.env.earth`` against PROJ (pyproj) and WGS-84 normal gravity.

pyproj is the independent reference for the geodetic conversions; the ENU reference
frame is built here from pyproj's geodetic->ECEF alone (finite differences along the
longitude and the height, which are exact for those two directions).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from pyproj import Transformer

from sounding_ros.env import earth

_TO_ECEF = Transformer.from_crs("EPSG:4979", "EPSG:4978", always_xy=True)
_TO_GEODETIC = Transformer.from_crs("EPSG:4978", "EPSG:4979", always_xy=True)

#: Sites (lat_deg, lon_deg, h_m): equator, mid-latitudes, both hemispheres, near-poles.
SITES = [(0.0, 0.0, 0.0), (67.89, 21.1, 330.0), (-37.8, 144.9, 50.0),
         (28.5, -80.6, 3.0), (45.0, 179.9, 9000.0), (89.9, -45.0, 2800.0),
         (-89.9, 130.0, 100.0)]

#: WGS-84 normal field's J4 (NIMA TR8350.2, table 3.3): the first zonal term past J2.
NORMAL_J4 = -2.37091222e-6

#: Magnitude of (J2 gravitation + centrifugal) - Somigliana on the ellipsoid. Measured
#: up to 1.18e-4 m/s^2 at the poles and 4.4e-5 at the equator: the J4 term of the
#: normal field, 5 |J4| g P4(sin lat), which a J2-only model truncates (the bound of
#: 2e-5 one might hope for is not reachable without J4; see the J4-corrected test).
J2_TRUNCATION_MAGNITUDE_MPS2 = 1.3e-4
#: Horizontal component of the J2 plumb line in ENU on the ellipsoid: measured up to
#: 6.3e-5 m/s^2 (latitude 66 deg), again J4's latitudinal derivative.
J2_TRUNCATION_HORIZONTAL_MPS2 = 7e-5
#: After adding the normal field's J4 here, what is left (J6, ~6e-9, and round-off)
#: measured 4.3e-7 m/s^2 in magnitude and 2.3e-7 horizontally.
J4_CORRECTED_MPS2 = 1e-6


def _ecef_pyproj(lat_deg, lon_deg, h_m) -> np.ndarray:
    return np.stack(_TO_ECEF.transform(lon_deg, lat_deg, h_m), axis=-1)


def _enu_basis_pyproj(lat_deg: float, lon_deg: float, h_m: float) -> np.ndarray:
    """R_enu_to_ecef from pyproj alone: up = d(ECEF)/dh (exactly linear in h), east =
    the chord along a parallel (a circle: the central chord is parallel to its tangent),
    north = up x east."""
    dh_m, dlon_deg = 1.0e4, 0.5
    up = (_ecef_pyproj(lat_deg, lon_deg, h_m + dh_m)
          - _ecef_pyproj(lat_deg, lon_deg, h_m - dh_m))
    east = (_ecef_pyproj(lat_deg, lon_deg + dlon_deg, h_m)
            - _ecef_pyproj(lat_deg, lon_deg - dlon_deg, h_m))
    up /= np.linalg.norm(up)
    east /= np.linalg.norm(east)
    return np.column_stack((east, np.cross(up, east), up))


def _ground_errors_m(lat_deg, lon_deg, h_m, ref_lat_deg, ref_lon_deg, ref_h_m):
    """Errors in metres: along the meridian, along the parallel, in height."""
    dlon = (np.asarray(lon_deg) - ref_lon_deg + 180.0) % 360.0 - 180.0
    return (np.abs(np.radians(lat_deg - ref_lat_deg)) * earth.WGS84_A_M,
            np.abs(np.radians(dlon) * np.cos(np.radians(ref_lat_deg))) * earth.WGS84_A_M,
            np.abs(h_m - ref_h_m))


def _assert_geodetic_matches_pyproj(lat_deg, lon_deg, h_m, ecef_m):
    """Our geodetic coordinates of the ECEF points ``ecef_m`` (n x 3), checked twice.

    * Exactly: pyproj's closed-form geodetic->ECEF of our result gives the point back
      within 1 mm (measured: 1e-8 m).
    * Against pyproj's own ECEF->geodetic, within 1 mm below 200 km. PROJ's inverse is
      a single Bowring step: it drifts by itself (measured: 0.1 mm at 100 km, 1.5 mm at
      400 km, 7.8 mm at 1000 km in a pyproj round trip), so higher up the bound is
      PROJ's error, 2 cm, not ours.
    """
    assert np.abs(_ecef_pyproj(lat_deg, lon_deg, h_m) - ecef_m).max() < 1e-3
    ref_lon, ref_lat, ref_h = _TO_GEODETIC.transform(*np.asarray(ecef_m).T)
    low = ref_h < 2e5
    assert low.sum() > 10
    for err in _ground_errors_m(lat_deg, lon_deg, h_m, ref_lat, ref_lon, ref_h):
        assert err[low].max() < 1e-3
        assert err.max() < 2e-2


def _random_geodetic(seed: int, n: int):
    rng = np.random.default_rng(seed)
    lat = np.concatenate((rng.uniform(-89.9, 89.9, n), [89.9, -89.9, 0.0]))
    lon = np.concatenate((rng.uniform(-180.0, 180.0, n), [12.0, -170.0, 180.0]))
    h = np.concatenate((rng.uniform(-1.0e4, 1.0e6, n), [1.0e6, -1.0e4, 0.0]))
    return lat, lon, h


def _rotation(site: np.ndarray) -> np.ndarray:
    i = earth.SITE_R_ENU_TO_ECEF
    return site[i:i + 9].reshape(3, 3)


def _origin(site: np.ndarray) -> np.ndarray:
    i = earth.SITE_ORIGIN_ECEF
    return site[i:i + 3]


def _plumb_enu(lat_deg: float, lon_deg: float = 10.0) -> np.ndarray:
    """Gravitation + centrifugal (ENU) at a site on the ellipsoid."""
    site = earth.site_frame(lat_deg, lon_deg, 0.0)
    return (np.array(earth.gravity_enu_kernel(site, 0.0, 0.0, 0.0))
            + np.array(earth.centrifugal_enu_kernel(site, 0.0, 0.0, 0.0)))


def _j4_gravitation_ecef(r_ecef: np.ndarray) -> np.ndarray:
    """Gradient of the J4 term of the potential, by central differences (1 m)."""
    def potential(r):
        rn = np.linalg.norm(r)
        s = r[2] / rn
        p4 = (35.0 * s ** 4 - 30.0 * s ** 2 + 3.0) / 8.0
        return -earth.GM_M3PS2 / rn * NORMAL_J4 * (earth.WGS84_A_M / rn) ** 4 * p4
    steps = np.eye(3)
    return np.array([(potential(r_ecef + d) - potential(r_ecef - d)) / 2.0 for d in steps])


# --- constants -----------------------------------------------------------------------


def test_derived_constants():
    assert earth.WGS84_B_M == pytest.approx(6356752.314245, abs=1e-6)
    assert earth.WGS84_E2 == pytest.approx(6.69437999014e-3, rel=1e-11)
    assert earth.WGS84_EP2 == pytest.approx(6.73949674228e-3, rel=1e-11)
    assert earth.J2 == pytest.approx(-math.sqrt(5.0) * -4.84166774985e-4, rel=1e-8)


# --- geodetic <-> ECEF ---------------------------------------------------------------


def test_geodetic_to_ecef_matches_pyproj():
    lat, lon, h = _random_geodetic(seed=1, n=2000)
    ours = np.array([earth.geodetic_to_ecef(math.radians(a), math.radians(b), c)
                     for a, b, c in zip(lat, lon, h)])
    assert np.abs(ours - _ecef_pyproj(lat, lon, h)).max() < 1e-3


def test_ecef_to_geodetic_matches_pyproj():
    lat, lon, h = _random_geodetic(seed=2, n=2000)
    ecef = _ecef_pyproj(lat, lon, h)
    ours = np.array([earth.ecef_to_geodetic(*p) for p in ecef])
    _assert_geodetic_matches_pyproj(np.degrees(ours[:, 0]), np.degrees(ours[:, 1]),
                                    ours[:, 2], ecef)
    # Against the generating coordinates too: measured 3e-16 rad and 4e-9 m.
    assert np.abs(ours[:, 0] - np.radians(lat)).max() < 1e-12
    assert np.abs(ours[:, 2] - h).max() < 1e-6


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_ecef_to_geodetic_on_the_axis(sign):
    lat, lon, h = earth.ecef_to_geodetic(0.0, 0.0, sign * (earth.WGS84_B_M + 1234.5))
    assert lat == sign * math.pi / 2 and lon == 0.0
    assert h == pytest.approx(1234.5, abs=1e-8)


# --- the site frame and ENU --------------------------------------------------------------


@pytest.mark.parametrize("lat_deg, lon_deg, h_m", SITES)
def test_site_frame_matches_pyproj(lat_deg, lon_deg, h_m):
    site = earth.site_frame(lat_deg, lon_deg, h_m)
    assert site.shape == (earth.SITE_SIZE,) and site.dtype == np.float64
    rot = _rotation(site)
    np.testing.assert_allclose(rot.T @ rot, np.eye(3), atol=1e-15)
    assert np.linalg.det(rot) == pytest.approx(1.0, abs=1e-15)
    np.testing.assert_allclose(rot, _enu_basis_pyproj(lat_deg, lon_deg, h_m), atol=1e-12)
    np.testing.assert_allclose(_origin(site), _ecef_pyproj(lat_deg, lon_deg, h_m),
                               rtol=0, atol=1e-6)
    assert site[earth.SITE_LAT_RAD] == math.radians(lat_deg)
    assert site[earth.SITE_LON_RAD] == math.radians(lon_deg)
    assert site[earth.SITE_H_M] == h_m


def _random_enu(seed: int, n: int) -> np.ndarray:
    """ENU points up to 1000 km downrange and 1000 km up (and a little below)."""
    rng = np.random.default_rng(seed)
    return np.column_stack((rng.uniform(-1e6, 1e6, n), rng.uniform(-1e6, 1e6, n),
                            rng.uniform(-1e4, 1e6, n)))


@pytest.mark.parametrize("lat_deg, lon_deg, h_m", SITES)
def test_enu_to_geodetic_matches_pyproj(lat_deg, lon_deg, h_m):
    enu = _random_enu(seed=3, n=300)
    ref_ecef = (_ecef_pyproj(lat_deg, lon_deg, h_m)
                + enu @ _enu_basis_pyproj(lat_deg, lon_deg, h_m).T)
    site = earth.site_frame(lat_deg, lon_deg, h_m)
    lat, lon, h = earth.enu_to_geodetic(site, *enu.T)
    _assert_geodetic_matches_pyproj(lat, lon, h, ref_ecef)

    kernel = np.array([earth.enu_to_geodetic_kernel(site, *p) for p in enu])
    np.testing.assert_allclose(np.degrees(kernel[:, 0]), lat, rtol=0, atol=1e-13)
    np.testing.assert_allclose(kernel[:, 2], h, rtol=0, atol=1e-9)


@pytest.mark.parametrize("lat_deg, lon_deg, h_m", SITES)
def test_enu_round_trips(lat_deg, lon_deg, h_m):
    site = earth.site_frame(lat_deg, lon_deg, h_m)
    enu = _random_enu(seed=4, n=300)
    geodetic = earth.enu_to_geodetic(site, *enu.T)
    back = np.column_stack(earth.geodetic_to_enu(site, *geodetic))
    assert np.abs(back - enu).max() < 1e-3
    for p in enu[:20]:
        ecef = earth.enu_to_ecef_kernel(site, *p)
        np.testing.assert_allclose(earth.ecef_to_enu_kernel(site, *ecef), p,
                                   rtol=0, atol=1e-6)
    # The origin maps to the site itself.
    lat, lon, h = earth.enu_to_geodetic(site, 0.0, 0.0, 0.0)
    assert lat.shape == ()
    for err in _ground_errors_m(lat, lon, h, lat_deg, lon_deg, h_m):
        assert err < 1e-6


def test_vectorised_helpers_broadcast():
    site = earth.site_frame(45.0, 7.0, 100.0)
    east = np.linspace(-1e5, 1e5, 6).reshape(2, 3)
    lat, lon, h = earth.enu_to_geodetic(site, east, 0.0, [[0.0], [1e3]])
    assert lat.shape == lon.shape == h.shape == (2, 3)
    e, n, u = earth.geodetic_to_enu(site, lat, lon, h)
    np.testing.assert_allclose(e, east, rtol=0, atol=1e-6)
    np.testing.assert_allclose(n, 0.0, atol=1e-6)
    np.testing.assert_allclose(u, [[0.0] * 3, [1e3] * 3], atol=1e-6)


# --- gravity -------------------------------------------------------------------------


def test_j2_gravitation_is_the_gradient_of_its_potential():
    def potential(r):
        rn = np.linalg.norm(r)
        s = r[2] / rn
        return earth.GM_M3PS2 / rn * (1.0 - earth.J2 * (earth.WGS84_A_M / rn) ** 2
                                      * (3.0 * s * s - 1.0) / 2.0)
    lat, lon, h = _random_geodetic(seed=5, n=30)
    for r in _ecef_pyproj(lat, lon, h):
        numeric = [(potential(r + d) - potential(r - d)) / 2.0 for d in np.eye(3)]
        np.testing.assert_allclose(earth.gravity_j2_ecef(*r), numeric, rtol=0, atol=1e-6)


def test_surface_gravity_matches_somigliana_up_to_j2_truncation():
    lats = np.linspace(-90.0, 90.0, 361)
    total = np.array([_plumb_enu(lat) for lat in lats])
    magnitude_err = np.abs(np.linalg.norm(total, axis=1) - earth.normal_gravity_mps2(lats))
    assert magnitude_err.max() < J2_TRUNCATION_MAGNITUDE_MPS2
    assert np.hypot(total[:, 0], total[:, 1]).max() < J2_TRUNCATION_HORIZONTAL_MPS2
    assert (total[:, 2] < 0.0).all()


def test_surface_gravity_with_normal_j4_matches_somigliana():
    """The J2 truncation bounds above are J4 indeed: adding it closes the gap."""
    for lat in np.linspace(-90.0, 90.0, 73):
        site = earth.site_frame(lat, 10.0, 0.0)
        total = _plumb_enu(lat) + _rotation(site).T @ _j4_gravitation_ecef(_origin(site))
        magnitude_err = abs(np.linalg.norm(total) - earth.normal_gravity_mps2(lat))
        assert magnitude_err < J4_CORRECTED_MPS2
        assert np.hypot(total[0], total[1]) < J4_CORRECTED_MPS2


@pytest.mark.parametrize("lat_deg, somigliana_mps2", [
    (0.0, earth.SOMIGLIANA_GE_MPS2), (45.0, 9.806197769), (90.0, earth.SOMIGLIANA_GP_MPS2)])
def test_surface_gravity_magnitudes(lat_deg, somigliana_mps2):
    assert earth.normal_gravity_mps2(lat_deg) == pytest.approx(somigliana_mps2, abs=1e-9)
    assert np.linalg.norm(_plumb_enu(lat_deg)) == pytest.approx(
        somigliana_mps2, abs=J2_TRUNCATION_MAGNITUDE_MPS2)


@pytest.mark.parametrize("lat_deg", [0.0, 45.0, 90.0])
def test_gravitation_falls_off_as_inverse_square(lat_deg):
    h_m = 1.0e5
    g0 = np.linalg.norm(earth.gravity_j2_ecef(*earth.geodetic_to_ecef(
        math.radians(lat_deg), 0.0, 0.0)))
    gh = np.linalg.norm(earth.gravity_j2_ecef(*earth.geodetic_to_ecef(
        math.radians(lat_deg), 0.0, h_m)))
    inverse_square = g0 * (earth.WGS84_A_M / (earth.WGS84_A_M + h_m)) ** 2
    assert gh == pytest.approx(inverse_square, rel=3e-3)


@pytest.mark.parametrize("h_m", [0.0, 3e3, 1e4])
def test_gravity_aloft_matches_free_air_normal_gravity(h_m):
    for lat in (0.0, 30.0, 60.0, 90.0):
        site = earth.site_frame(lat, 0.0, h_m)
        total = (np.array(earth.gravity_enu_kernel(site, 0.0, 0.0, 0.0))
                 + np.array(earth.centrifugal_enu_kernel(site, 0.0, 0.0, 0.0)))
        assert np.linalg.norm(total) == pytest.approx(
            earth.normal_gravity_mps2(lat, h_m), abs=J2_TRUNCATION_MAGNITUDE_MPS2)


@pytest.mark.parametrize("lat_deg, lon_deg, h_m", SITES)
def test_gravitation_at_the_origin_points_down(lat_deg, lon_deg, h_m):
    """Gravitation alone is tilted from the ellipsoid normal (geodetic vs geocentric):
    at most 0.017 m/s^2 horizontally, at 45 deg, and only ever towards the equator."""
    site = earth.site_frame(lat_deg, lon_deg, h_m)
    ge, gn, gu = earth.gravity_enu_kernel(site, 0.0, 0.0, 0.0)
    assert abs(ge) < 1e-12 and abs(gn) < 2e-2 and gu < -9.7
    assert gn * lat_deg >= 0.0
    rot = _rotation(site)
    np.testing.assert_allclose(
        (ge, gn, gu), rot.T @ earth.gravity_j2_ecef(*_origin(site)), rtol=0, atol=1e-14)


@pytest.mark.parametrize("lat_deg, lon_deg, h_m", SITES)
def test_centrifugal_and_earth_rate(lat_deg, lon_deg, h_m):
    site = earth.site_frame(lat_deg, lon_deg, h_m)
    omega_enu = np.array(earth.earth_rate_enu(math.radians(lat_deg)))
    assert np.linalg.norm(omega_enu) == pytest.approx(earth.OMEGA_EARTH_RADPS, rel=1e-15)
    np.testing.assert_allclose(_rotation(site) @ omega_enu,
                               [0.0, 0.0, earth.OMEGA_EARTH_RADPS], atol=1e-19)
    for p in _random_enu(seed=6, n=10):
        r_enu = _rotation(site).T @ _origin(site) + p  # from the Earth's centre, ENU axes
        expected = -np.cross(omega_enu, np.cross(omega_enu, r_enu))
        np.testing.assert_allclose(earth.centrifugal_enu_kernel(site, *p), expected,
                                   rtol=0, atol=1e-12)


def test_site_frame_rejects_bad_coordinates():
    for bad in ((90.5, 0.0, 0.0), (0.0, math.nan, 0.0), (0.0, 0.0, math.inf)):
        with pytest.raises(ValueError):
            earth.site_frame(*bad)


def test_gravity_flat():
    assert earth.gravity_flat(0.0) == earth.G0_MPS2
    assert earth.gravity_flat(earth.MEAN_RADIUS_M) == pytest.approx(earth.G0_MPS2 / 4.0)
    assert earth.gravity_flat(1e5) == pytest.approx(9.505897, abs=1e-6)


def test_kernels_compose_in_compiled_code():
    """The simulator's right-hand side calls the kernels from its own njit code."""
    from numba import njit

    @njit
    def apparent_gravity_and_height(site, e, n, u):
        ge, gn, gu = earth.gravity_enu_kernel(site, e, n, u)
        ce, cn, cu = earth.centrifugal_enu_kernel(site, e, n, u)
        _, _, h = earth.enu_to_geodetic_kernel(site, e, n, u)
        wx, wy, wz = earth.earth_rate_enu(site[earth.SITE_LAT_RAD])
        return ge + ce, gn + cn, gu + cu, h, wx + wy + wz - earth.gravity_flat(h)

    site = earth.site_frame(30.0, 20.0, 0.0)
    *g, h, _ = apparent_gravity_and_height(site, 0.0, 0.0, 1000.0)
    assert h == pytest.approx(1000.0, abs=1e-6)
    assert np.linalg.norm(g) == pytest.approx(earth.normal_gravity_mps2(30.0, 1000.0),
                                              abs=J2_TRUNCATION_MAGNITUDE_MPS2)
