"""The flight tracker's work, without ROS: the filter at every measurement, the IIP with
drag computed at a bounded rate off the update path and carried to every update, the
vacuum IIP and the range-safety status at every update (docs/tracking.md, section 9).

Why the IIP with drag is *carried* rather than added to the vacuum IIP as a held drag
correction: the IIP with drag is an invariant of the coasting flow (a vehicle coasting
on the model's trajectory keeps the impact point it had), while the vacuum IIP is not
(the drag moves it, at kilometres a second over the ground just after burnout: J times a
drag deceleration of tens of m/s^2, J ~ the time of flight), so a correction held for
half a second is kilometres off, and a carried fall is not. At each update the fall of
state x_w (time t_w: the 6-DoF ``drag_iip``, on the worker) is carried to the estimate x
at t by

    IIP(x) ~ IIP(x_w) + V(x) - V(x_c(t)),

x_c(t) the coast of x_w to t (the process model with the motor cut at t_w, RK4: what the
fall assumes) and V the bare vacuum IIP (the Kepler conic, under a millisecond). To
first order that is J (x - x_c), J the vacuum IIP's Jacobian; the difference of the
conics keeps what the linearisation loses when x - x_c is not small (a fall seconds old,
a draw of the motor tens of m/s off the model's) and J is of another time than x. In a
coast x - x_c holds only the filter's corrections since t_w (metres, cm/s); under thrust
it holds the thrust's velocity gain since t_w. Past the burnout a fall of the powered
flight is carried as the fall of its *predicted burnout state* (the worker flies both,
the process model taking the state to the burnout), so the thrust's gain is in the fall,
not the carry. ``drag_fall_age_s`` says how old the estimate behind the fall is.
"""

from __future__ import annotations

import math
import threading
from dataclasses import dataclass, replace

import numpy as np

from sounding_ros.env.earth import WGS84_A_M, WGS84_E2
from sounding_ros.env.environment import EarthModel, Environment
from sounding_ros.tracking.fall_spread import FallSpread
from sounding_ros.tracking.filter import (
    MAX_STEP_S,
    FilterSettings,
    Measurement,
    OnlineFilter,
    Outcome,
    PointMassModel,
    SeparatedBody,
    UpdateResult,
    local_to_site_axes,
)
from sounding_ros.tracking.iip import (
    GroundEllipse,
    ImpactPoint,
    TrackState,
    cut_motor,
    ground_ellipse,
    vacuum_iip,
)
from sounding_ros.tracking.range_safety import RangeFile, RangeGeometry, RangeSafety
from sounding_ros.tracking.worker_kernel import DragFall, compute_fall
from sounding_ros.vehicle.rocket import Rocket

__all__ = ["DragFall", "TrackerCore", "TrackerUpdate", "compute_fall"]


@dataclass(frozen=True)
class TrackerUpdate:
    """What one used measurement gives: the filter's result, the IIP with drag (carried,
    or the vacuum IIP before the first fall: ``method`` says which), its ellipse and
    ground velocity, the vacuum IIP and its ground velocity, the range-safety status."""

    result: UpdateResult
    state: TrackState
    covariance: np.ndarray
    iip: ImpactPoint
    ellipse: GroundEllipse | None
    ground_velocity_en_mps: tuple[float, float]
    vacuum: ImpactPoint
    vacuum_ground_velocity_en_mps: tuple[float, float]
    safety: RangeSafety
    fall_age_s: float
    #: how old the fall model's spread in the ellipse is (s; NaN: none yet, the ellipse
    #: is the state's alone)
    spread_age_s: float = math.nan
    #: the carry's own error, 1 sigma (m, both axes; in the ellipse): ``carry_sigma``
    carry_sigma_m: float = 0.0


def _offset_latlon(lat_deg: float, lon_deg: float, de: float, dn: float,
                   h_m: float) -> tuple[float, float]:
    """(lat, lon) moved by (de, dn) m in the local axes (the WGS-84 meridian and
    prime-vertical radii at the height: exact to first order in the offset)."""
    s = math.sin(math.radians(lat_deg))
    w = 1.0 - WGS84_E2 * s * s
    m_r = WGS84_A_M * (1.0 - WGS84_E2) / w ** 1.5 + h_m
    n_r = WGS84_A_M / math.sqrt(w) + h_m
    return (lat_deg + math.degrees(dn / m_r),
            lon_deg + math.degrees(de / (n_r * math.cos(math.radians(lat_deg)))))


def _moved(env: Environment, p: ImpactPoint, d_en: np.ndarray, method: str) -> ImpactPoint:
    """``p`` moved by ``d_en`` (east, north, m, local axes at it)."""
    de, dn = float(d_en[0]), float(d_en[1])
    if env.earth.model is EarthModel.FLAT:
        e, n = p.east_m + de, p.north_m + dn
        return replace(p, method=method, east_m=e, north_m=n, range_m=math.hypot(e, n))
    h = env.site.altitude_m
    lat, lon = _offset_latlon(p.latitude_deg, p.longitude_deg, de, dn, h)
    site = local_to_site_axes(env, p.latitude_deg, p.longitude_deg) @ np.array([de, dn, 0.0])
    e, n = p.east_m + float(site[0]), p.north_m + float(site[1])
    from sounding_ros.env.site import geodesic_distance_m
    rng = geodesic_distance_m(env.site.latitude_deg, env.site.longitude_deg, lat, lon) \
        if env.earth.model is EarthModel.WGS84 else p.range_m + float(
            np.dot([de, dn], [p.east_m, p.north_m]) / max(p.range_m, 1e-9))
    return replace(p, method=method, latitude_deg=lat, longitude_deg=lon, east_m=e,
                   north_m=n, range_m=rng)


class _Carry:
    """A fall carried along its coast: the coast model and the coast's state x_c on a
    grid of ``MAX_STEP_S`` anchored at the fall's time (``k``: the last grid point
    flown). ``to(t)`` flies the grid up to t and a last partial step from there, so
    x_c(t) is a function of the fall and t alone, whenever the fall was set and
    whichever updates came before (what lets a replay give it bit for bit). Flown by
    the update's thread alone; a new fall brings a new one."""

    __slots__ = ("fall", "coast", "k", "x")

    def __init__(self, fall: DragFall, coast: PointMassModel) -> None:
        self.fall, self.coast = fall, coast
        self.k, self.x = 0, fall.state.vector

    def _grid(self, k: int) -> float:
        return self.fall.time_s + k * MAX_STEP_S

    def to(self, t: float) -> np.ndarray:
        k_t = math.floor((t - self.fall.time_s) / MAX_STEP_S + 1e-9)
        while self.k < k_t:
            self.x = self.coast.propagate(self._grid(self.k), self.x, self._grid(self.k + 1))
            self.k += 1
        t_k = self._grid(self.k)
        return self.x if t == t_k else self.coast.propagate(t_k, self.x, t)


def _offset_en(env: Environment, a: ImpactPoint, b: ImpactPoint) -> np.ndarray:
    """From ``b`` to ``a`` in the local axes at ``b`` (east, north, m; the inverse of
    ``_offset_latlon``, exact to first order in the offset)."""
    if env.earth.model is EarthModel.FLAT:
        return np.array([a.east_m - b.east_m, a.north_m - b.north_m])
    s = math.sin(math.radians(b.latitude_deg))
    w = 1.0 - WGS84_E2 * s * s
    h = env.site.altitude_m
    m_r = WGS84_A_M * (1.0 - WGS84_E2) / w ** 1.5 + h
    n_r = WGS84_A_M / math.sqrt(w) + h
    dlon = (a.longitude_deg - b.longitude_deg + 180.0) % 360.0 - 180.0
    return np.array([math.radians(dlon) * n_r * math.cos(math.radians(b.latitude_deg)),
                     math.radians(a.latitude_deg - b.latitude_deg) * m_r])


def carry_sigma(fall: DragFall, d_en: np.ndarray) -> float:
    """The carry's own error, 1 sigma (m): the carry moves the fall by the vacuum IIP's
    change ``d_en``, and the drag's part of that change is not known; it is taken as
    the drag's share of the fall itself, |IIP with drag - vacuum IIP| / vacuum range
    (an assumption, checked against the falls of true states of dispersed flights:
    bench/carry_error.py, docs/tracking.md section 9), times |d_en|."""
    v, dr = fall.vacuum_bare, fall.drag
    if not (v.ok and dr.ok) or not v.range_m > 0.0:
        return 0.0
    # (at most 1: the drag cannot take away more than the whole change)
    share = min(1.0, math.hypot(dr.east_m - v.east_m, dr.north_m - v.north_m) / v.range_m)
    return float(share * math.hypot(float(d_en[0]), float(d_en[1])))


def _carried_offset(env: Environment, x_c: np.ndarray, st: TrackState,
                    bare: ImpactPoint, jac: np.ndarray | None) -> np.ndarray | None:
    """What the fall's IIP is moved by: the vacuum IIP of the estimate less its coast
    state's, both at the estimate's time (J (x - x_c) to first order, but without J's
    linearisation, which misses by a kilometre on a 40 m/s difference carried 15 s);
    J (x - x_c) when a vacuum IIP fails; None without either."""
    ref = vacuum_iip(TrackState.from_vector(st.time_s, x_c), env, j2=False)
    if bare.ok and ref.ok:
        return _offset_en(env, bare, ref)
    return None if jac is None else jac @ (st.vector - x_c)


class TrackerCore:
    """The filter, the last fall and its carry, the range geometry. ``update`` runs on
    the measurement path; ``compute_fall``/``set_fall`` on the worker. One lock guards
    the swap of the fall and of the environment."""

    def __init__(self, rocket: Rocket, env: Environment, rng: RangeFile,
                 settings: FilterSettings | None = None, *,
                 future_tolerance_s: float | None = None,
                 launcher_deg: tuple[float, float] | None = None) -> None:
        kw = {} if future_tolerance_s is None else {"future_tolerance_s": future_tolerance_s}
        self.rocket = rocket
        self.filter = OnlineFilter(rocket, env, settings, launcher_deg=launcher_deg, **kw)
        self.range = rng
        self.geometry = RangeGeometry(rng, env)
        self._lock = threading.Lock()
        self.fall: DragFall | None = None
        self._carried: _Carry | None = None      # the fall's
        self._burnout: _Carry | None = None      # its predicted burnout state's
        #: the filter's last re-initialisation (s since lift-off): a fall of a state
        #: before it is of the lost track, and is not taken
        self._restart_s = -math.inf
        #: the fall model's spread (tracking/fall_spread.py), added to the ellipse
        self.spread: FallSpread | None = None

    @property
    def env(self) -> Environment:
        return self.filter.env

    def set_separated(self, body: SeparatedBody | None) -> None:
        """The tracked body after the separation, for the process model (and the
        coast of the fall's carry)."""
        with self._lock:
            self.filter.set_separated(body)
            self._recarry()

    def _recarry(self) -> None:
        """Each coast flown again from its fall's state in the environment and body now
        (under the lock)."""
        self._carried, self._burnout = (None if c is None else self._carry_of(
            c.fall, self.filter.time_s, self.env, self.filter.separated)
            for c in (self._carried, self._burnout))

    def set_launcher(self, launcher_deg: tuple[float, float]) -> bool:
        """The launcher's (elevation, azimuth) for the process model's rail axis, taken
        only before the filter has started (False: it has, the setting is kept)."""
        with self._lock:
            f = self.filter
            if f.started:
                return False
            self.filter = OnlineFilter(self.rocket, f.env, f.settings,
                                       future_tolerance_s=f.future_tolerance_s,
                                       launcher_deg=launcher_deg,
                                       stations=f.stations.values(),
                                       station_tolerance_m=f.station_tolerance_m)
            self.filter.set_separated(f.separated)
            return True

    def set_environment(self, env: Environment) -> None:
        with self._lock:
            self.filter.set_environment(env)
            self.geometry = RangeGeometry(self.range, env)
            self._recarry()

    def latest_state(self) -> TrackState | None:
        with self._lock:            # not half-way through an update
            est = self.filter.estimate()
        return None if est is None else est.state

    def _carry_of(self, fall: DragFall, t_now: float, env: Environment,
                  separated: SeparatedBody | None) -> _Carry:
        """The fall's coast (the process model with the motor cut at its time, in
        ``env``, ``separated`` the body after the separation), its grid flown to
        ``t_now`` when that is later."""
        c = _Carry(fall, PointMassModel.of(cut_motor(self.rocket, fall.time_s), env,
                                           separated=separated))
        if math.isfinite(t_now) and t_now > fall.time_s:
            c.to(t_now)
        return c

    def _carries_of(self, fall: DragFall, t_now: float, env: Environment,
                    separated: SeparatedBody | None) -> tuple[_Carry, _Carry | None]:
        """The carries of a fall and of its burnout state's fall (None: none)."""
        return (self._carry_of(fall, t_now, env, separated),
                None if fall.burnout is None
                else self._carry_of(fall.burnout, t_now, env, separated))

    def set_fall(self, fall: DragFall) -> None:
        """A new fall from the worker (with its predicted burnout state's, under
        thrust); each coast is flown to the filter's present time here (on the worker's
        thread, off the update path)."""
        for _ in range(3):
            # the environment and the body of now; flown again if either changed while
            # the coasts were flown (a wind profile taken meanwhile: set_environment)
            env, sep, t_now = self.env, self.filter.separated, self.filter.time_s
            carried, burnout = self._carries_of(fall, t_now, env, sep)
            with self._lock:
                if fall.time_s < self._restart_s:
                    return
                if self.fall is not None and fall.time_s <= self.fall.time_s:
                    return
                if self.env is not env or self.filter.separated is not sep:
                    continue
                self.fall, self._carried, self._burnout = fall, carried, burnout
                return
        with self._lock:                    # still changing: flown under the lock
            if fall.time_s >= self._restart_s and (
                    self.fall is None or fall.time_s > self.fall.time_s):
                self.fall = fall
                self._carried, self._burnout = self._carries_of(
                    fall, self.filter.time_s, self.env, self.filter.separated)

    def set_spread(self, spread: FallSpread | None) -> None:
        """A new spread of the fall's model from the worker (one of a state before the
        last re-initialisation is of the lost track, and is not taken)."""
        with self._lock:
            if spread is None or spread.time_s >= self._restart_s:
                self.spread = spread

    def update(self, m: Measurement, now_s: float | None = None) -> UpdateResult | TrackerUpdate:
        """One measurement: the filter's result alone when it was not used, else the
        whole update."""
        with self._lock:
            res = self.filter.update(m, now_s)
            if res.outcome is Outcome.REINITIALISED:
                # the fall, its carry and its spread are of the lost track: dropped
                self.fall = self._carried = self._burnout = self.spread = None
                self._restart_s = res.time_s
            carried, burnout, spread = self._carried, self._burnout, self.spread
        if not res.used or res.estimate is None:
            return res
        st, p = res.estimate.state, res.estimate.covariance
        env = self.env
        x, t = st.vector, st.time_s
        bare = vacuum_iip(st, env, j2=False)
        f_vec, thrust, drag = self.filter.model.forces(t, x[:3], x[3:])
        net = thrust - drag
        axis = f_vec / net if abs(net) > 1e-12 else np.zeros(3)
        # past the burnout a fall of the powered flight is carried as its predicted
        # burnout state's (the thrust's gain since is then in the fall, not the carry);
        # as itself when that fall failed
        c = burnout if (burnout is not None and carried is not None
                        and carried.fall.carried_at(t) is burnout.fall) else carried
        fall = None if c is None else c.fall
        jac = None if fall is None else fall.jacobian
        d = None if c is None or not c.fall.drag.ok or t < c.fall.time_s else _carried_offset(
            env, c.to(t), st, bare, jac)
        s_c = 0.0 if c is None or d is None else carry_sigma(c.fall, d)
        ellipse = None
        gv = vgv = (math.nan, math.nan)
        if jac is not None:
            # the state's uncertainty through the Jacobian, the fall model's own, the
            # carry's (the replay adds the same terms in the same order: track_replay)
            model = spread.covariance_en_m2 if spread is not None else np.zeros((2, 2))
            ellipse = ground_ellipse(jac @ (0.5 * (p + p.T)) @ jac.T + model
                                     + (s_c * s_c) * np.eye(2))
            g = jac[:, 3:] @ (thrust * axis)
            vg = jac[:, 3:] @ f_vec
            gv, vgv = (float(g[0]), float(g[1])), (float(vg[0]), float(vg[1]))
        vacuum = bare
        if fall is not None and bare.ok and fall.vacuum_j2.ok and fall.vacuum_bare.ok:
            # the J2 correction of the worker's state, carried as an offset (it changes
            # on the flight's time scale: tens of seconds)
            off = np.array([fall.vacuum_j2.east_m - fall.vacuum_bare.east_m,
                            fall.vacuum_j2.north_m - fall.vacuum_bare.north_m])
            rot = local_to_site_axes(env, bare.latitude_deg, bare.longitude_deg)[:2, :2]
            vacuum = _moved(env, bare, np.linalg.solve(rot, off), "vacuum_kepler_j2_carried")
            vacuum = replace(vacuum, impact_time_s=bare.impact_time_s + (
                fall.vacuum_j2.impact_time_s - fall.vacuum_bare.impact_time_s))
        age = math.nan
        if c is not None and d is not None:
            iip = replace(_moved(env, c.fall.drag, d, "drag_carried"), time_s=t)
            if c is burnout:
                iip = replace(iip, reason="the fall of the burnout state predicted from "
                              f"the estimate at {c.fall.source_time_s:.2f} s")
            age = t - c.fall.source_time_s
        elif fall is not None and not fall.drag.ok:
            iip = replace(fall.drag, time_s=t)
            age = t - fall.source_time_s
        else:
            iip = replace(vacuum, reason="no fall with drag yet: the vacuum IIP")
        judged = iip if iip.ok else vacuum
        safety = self.geometry.status(judged.latitude_deg, judged.longitude_deg,
                                      judged.east_m, judged.north_m,
                                      gv if iip.ok else vgv)
        return TrackerUpdate(res, st, p, iip, ellipse, gv, vacuum, vgv, safety, age,
                             math.nan if spread is None else t - spread.time_s, s_c)
