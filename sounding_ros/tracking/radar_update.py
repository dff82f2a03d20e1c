"""A radar measurement as an update of the tracker's EKF (``tracking/filter.py``;
docs/tracking.md, section 5, "Radar").

The measurement model is the station's own (:class:`~sounding_ros.tracking.radar.
RadarGeometry`): the predicted measurement ``h(x)`` is
:meth:`~sounding_ros.tracking.radar.RadarGeometry.measure_vector` at the predicted state,
the innovation ``z - h(x)`` has its azimuth wrapped into [-180, 180) deg
(:func:`~sounding_ros.tracking.radar.innovation`), ``H`` is the analytic Jacobian at the
predicted state and ``R`` the diagonal of the sigmas (the measurement's own, else the
station's). The rows are azimuth (deg), elevation (deg), range (m) and, when measured
and a sigma is known for it, range rate (m/s).

**Straight above the antenna** the azimuth is undefined and the elevation a cone's point:
the Jacobian's azimuth and elevation rows are NaN there. Near it they are finite but the
model bends on the scale of the horizontal distance ``rho``: the azimuth's second
derivative is ~ 1/rho^2, so the linearisation over the prediction's horizontal spread
``sigma_h`` is good only while ``sigma_h << rho``. Both rows are left out (the range and
the range rate kept, and the reason says so) where ``rho < VERTICAL_SIGMAS * sigma_h``.

**Why the update is iterated** (``filter._iterated_gain``: Gauss-Newton on the update's
cost, Bell & Cathey 1993; its first step is the EKF's): measured along a radar-only
track of the rehearsal's flight (test_tracking_radar), the model's second-order error
over the prediction's spread, in sigmas of the measurement, is under 0.001 in angle and
range and 0.02 in range rate in steady state (ranges 9-80 km, spreads 3-50 m): there one
EKF step is exact enough. It is not after a start or a restart, whose velocity prior is
300 m/s (3,000 at a restart): the first update's error is 1.8 sigma in azimuth and 26 in
range rate, after a restart 16 and 500. There the plain EKF lost the track again (a
forced 200 m/s divergence: 2 restarts, 8 outliers) where the iterated one recovers in
2.5 s (1 restart, 4 outliers). The iteration costs 2-3 analytic Jacobians (~50 us)
against the prediction's ~1 ms.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from sounding_ros.env.earth import geodetic_to_ecef
from sounding_ros.tracking.radar import (
    RadarGeometry,
    RadarMeasurement,
    RadarStation,
    innovation,
)

__all__ = ["RadarTerms", "radar_terms", "radar_relinearised", "station_offset_m", "radar_miss_text",
           "ROW_NAMES", "ROW_UNITS", "VERTICAL_SIGMAS", "STATION_TOLERANCE_M",
           "RADAR_SOURCE_PREFIX"]

#: the rows of a radar measurement, and their units
ROW_NAMES = ("azimuth", "elevation", "range", "range rate")
ROW_UNITS = ("deg", "deg", "m", "m/s")
#: the angles are left out where the predicted horizontal distance from the antenna is
#: under this many of the prediction's horizontal sigmas (assumed: the azimuth's
#: linearisation error over the spread is ~ (sigma_h / rho)^2 rad, 1e-2 of the spread's
#: own angle at 10 sigma; closer in, the angles would be linearised across their
#: singularity)
VERTICAL_SIGMAS = 10.0
#: a station's position in a message may differ from its station file's by this much
#: (m; assumed: a survey gives the antenna to centimetres; 1 m is 1e-5 deg of latitude,
#: the rounding of a position written to 5 decimals, and beyond it the message names
#: another survey or another station: at 10 km a 1 m offset is 0.006 deg of angle, half
#: the default 0.01 deg sigma)
STATION_TOLERANCE_M = 1.0
#: a radar measurement's filter source is this and the station's name
RADAR_SOURCE_PREFIX = "radar/"


@dataclass(frozen=True)
class RadarTerms:
    """A radar measurement's update terms at a predicted state: the rows used
    (``rows``, indices into :data:`ROW_NAMES`), the measured and the predicted vectors
    and the innovation (azimuth wrapped) in their units, ``h`` the Jacobian (rows x 6),
    ``r`` the measurement covariance, and ``note`` why a row was left out ("": none)."""

    rows: tuple[int, ...]
    rate: bool
    z: np.ndarray
    predicted: np.ndarray
    y: np.ndarray
    h: np.ndarray
    r: np.ndarray
    note: str = ""


def _horizontal_sigma_m(geo: RadarGeometry, p_pred: np.ndarray) -> float:
    """The prediction's largest 1-sigma in the station's horizontal plane (m)."""
    c = geo.axes.T @ np.asarray(p_pred, float)[:3, :3] @ geo.axes
    return float(math.sqrt(max(np.linalg.eigvalsh(0.5 * (c[:2, :2] + c[:2, :2].T))[-1],
                               0.0)))


def radar_terms(geo: RadarGeometry, m: RadarMeasurement, x_pred: np.ndarray,
                p_pred: np.ndarray) -> RadarTerms:
    """The update terms of ``m`` at the predicted state (module notes).

    Parameters
    ----------
    geo : RadarGeometry
        The station placed in the filter's Environment; its station's sigmas stand in
        for those ``m`` does not state.
    m : RadarMeasurement
        The measurement (azimuth, elevation in deg, range in m, range rate in m/s or
        NaN).
    x_pred : numpy.ndarray
        The predicted state (site ENU position, m, and velocity, m/s).
    p_pred : numpy.ndarray
        Its 6x6 covariance.

    Returns
    -------
    RadarTerms
        The rows used, vectors, Jacobian and covariance, and why a row was left out.

    Raises
    ------
    ValueError
        The predicted position is at the antenna (no direction to measure).
    """
    station = geo.station
    sig = m.sigmas(station)
    notes = []
    rate = m.has_range_rate
    if rate and not (math.isfinite(sig[3]) and sig[3] > 0.0):
        rate = False
        notes.append(f"its range rate has no sigma (neither its own nor station "
                     f"{station.name!r}'s): not used")
    z = m.vector(rate)
    zp = geo.measure_vector(x_pred, rate)
    h = geo.jacobian(x_pred, rate)
    r = m.covariance(station, rate)
    y = innovation(z, zp)
    rows = list(range(z.size))
    d = geo.relative(np.asarray(x_pred, float)[:3])
    rho = math.hypot(float(d[0]), float(d[1]))
    sigma_h = _horizontal_sigma_m(geo, p_pred)
    if not np.all(np.isfinite(h[:2])) or rho < VERTICAL_SIGMAS * sigma_h:
        rows = rows[2:]
        notes.append(f"straight above station {station.name!r} (predicted horizontal "
                     f"distance {rho:,.1f} m, under {VERTICAL_SIGMAS:g} x its "
                     f"{sigma_h:,.1f} m sigma): azimuth and elevation not used, "
                     + ("range and range rate" if rate else "range") + " only")
    k = np.array(rows)
    return RadarTerms(tuple(rows), rate, z[k], zp[k], y[k], h[k], r[np.ix_(k, k)],
                      "; ".join(notes))


def radar_relinearised(geo: RadarGeometry, m: RadarMeasurement, terms: RadarTerms,
                       x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The residual ``z - h(x)`` (azimuth wrapped) and the Jacobian ``H(x)`` at another
    state ``x``, on the rows of ``terms`` (an iterated update's relinearisation).

    Parameters
    ----------
    geo : RadarGeometry
        The station in the filter's Environment.
    m : RadarMeasurement
        The measurement.
    terms : RadarTerms
        Its terms at the predicted state (the rows and whether the rate is used).
    x : numpy.ndarray
        The state to linearise at (site ENU position, m, and velocity, m/s).

    Returns
    -------
    tuple of numpy.ndarray
        (residual, Jacobian) on the rows used.
    """
    k = np.array(terms.rows)
    y = innovation(m.vector(terms.rate), geo.measure_vector(x, terms.rate))
    return y[k], geo.jacobian(x, terms.rate)[k]


def radar_miss_text(terms: RadarTerms) -> str:
    """The innovation in the measured units: ``azimuth +0.512 deg, range -1,203.4 m``."""
    fmt = {0: "+.4f", 1: "+.4f", 2: "+,.1f", 3: "+,.2f"}
    return ", ".join(f"{ROW_NAMES[i]} {format(float(v), fmt[i])} {ROW_UNITS[i]}"
                     for i, v in zip(terms.rows, terms.y))


def station_offset_m(a: RadarStation, b: RadarStation) -> float:
    """The distance between two stations' antennas (m), by their WGS-84 ECEF points
    (whatever Earth a filter flies: the question is whether both name one point).

    Parameters
    ----------
    a, b : RadarStation
        The stations.

    Returns
    -------
    float
        The straight-line distance between the antenna positions, m.
    """
    pa = np.array(geodetic_to_ecef(math.radians(a.latitude_deg),
                                   math.radians(a.longitude_deg), a.altitude_m))
    pb = np.array(geodetic_to_ecef(math.radians(b.latitude_deg),
                                   math.radians(b.longitude_deg), b.altitude_m))
    return float(np.linalg.norm(pa - pb))
