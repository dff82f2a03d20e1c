"""Where each body would land under the planned sequence, from the tracked state (issue
28; docs/tracking.md, section 10).

The recovery crew needs the payload's landing while it is still in the air, and the
range the motor's. From a tracked state (position and velocity; no attitude: the axis
taken along the velocity through the air, as for the IIP with drag), the forecast flies
the rest of the planned mission:

* **while the vehicle is whole** (before the planned separation): the whole mission from
  the state (``sim.mission.simulate_mission_from_state``): the motor on its own clock,
  the separation (eqs 23-25), the sonde's deployment, inflation and descent (eqs 9-22),
  the spent motor's fall, each jettisoned stage. A separation the flight from the state
  no longer reaches is flown as such and its descent mode says so;
* **after the separation**, the tracked body flown on from its state
  (``sim.mission.simulate_body_from_state``): the spent motor its planned fall (or drag
  devices), the sonde once its canopy is open (after the plan's opening) its descent
  under the canopy; the bodies no longer tracked keep the forecast of the last state
  before the separation, marked ``held`` with the time it is from;
* **a sonde between the planned separation and the canopy's opening** is in its
  deployment and inflation, which a point without attitude cannot fly: every body keeps
  its last forecast, ``held``, and says so.

No forecast is dropped: a flight that fails gives ``failed`` with its reason for every
body.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace
from enum import Enum

import numpy as np

from sounding_ros.env.environment import Environment
from sounding_ros.errors import ConfigError, FlightError
from sounding_ros.sim.mission import (
    MissionOptions,
    MissionResult,
    simulate_body_from_state,
    simulate_mission_from_state,
)
from sounding_ros.sim.phases import BodyState
from sounding_ros.tracking.filter import SeparatedBody
from sounding_ros.tracking.iip import (
    IipStatus,
    ImpactPoint,
    TrackState,
    ground_impact,
    zero_aoa_state,
)
from sounding_ros.vehicle.recovery_system import RecoverySystem
from sounding_ros.vehicle.rocket import Rocket

__all__ = ["LandingStatus", "BodyLanding", "LandingForecast", "PlannedSequence",
           "forecast_landings", "separated_iip", "STEADY_PHASES"]

#: the phases of a sonde's chain under its open canopy (``sim.mission``'s nominal chain)
STEADY_PHASES = ("quasi_steady_descent", "two_body_descent")


class LandingStatus(str, Enum):
    """How a body's forecast was had."""

    OK = "ok"                   # flown from this state
    HELD = "held"               # not flown from this state: an earlier state's forecast
    NO_LANDING = "no_landing"   # flown, and the body does not reach the ground
    FAILED = "failed"           # the flight failed (the reason says why)

    def __str__(self) -> str:
        return self.value


@dataclass(frozen=True)
class BodyLanding:
    """One body's forecast landing: when (s since lift-off) and where (ENU about the
    launcher, m; WGS-84, deg), its descent mode, and ``from_time_s`` the time of the
    tracked state it was flown from (earlier than the forecast's for ``held``)."""

    body: str
    status: LandingStatus
    reason: str
    mode: str
    from_time_s: float
    landing_time_s: float = math.nan
    east_m: float = math.nan
    north_m: float = math.nan
    latitude_deg: float = math.nan
    longitude_deg: float = math.nan

    @property
    def ok(self) -> bool:
        return self.status in (LandingStatus.OK, LandingStatus.HELD) and \
            math.isfinite(self.latitude_deg)


@dataclass(frozen=True)
class LandingForecast:
    """The forecast of every body at the tracked state of ``time_s``."""

    time_s: float
    bodies: tuple[BodyLanding, ...]
    reason: str
    compute_s: float = math.nan

    def body(self, name: str) -> BodyLanding | None:
        return next((b for b in self.bodies if b.body == name), None)


@dataclass(frozen=True)
class PlannedSequence:
    """The planned mission's timeline the forecast switches on (s since lift-off; NaN:
    the mission has none): the separation (or the handover to the drag devices of a
    vehicle recovered whole) and the start of the tracked sonde's steady descent; and
    the planned mission itself (its separation record flies a body on from a state)."""

    separation_s: float
    canopy_open_s: float
    bodies: tuple[str, ...]
    mission: MissionResult | None = None

    def separated_body(self, rocket: Rocket, body: str) -> SeparatedBody | None:
        """The tracked body after the separation as the filter's process model flies
        it: the spent motor from the planned separation (its mass from the plan's
        separation record, its tumbling drag area), the sonde from its canopy's opening
        (sonde and pack; the canopy's drag area and the sonde's, as the quasi-steady
        descent flies them).

        Parameters
        ----------
        rocket : Rocket
            The vehicle the plan flew.
        body : str
            ``"motor"`` or ``"sonde"``.

        Returns
        -------
        SeparatedBody or None
            None where the plan has no such body to fly: a vehicle recovered whole, no
            separation, a motor under drag devices (their drag changes as they open).
        """
        rec = rocket.recovery
        m = self.mission
        if not isinstance(rec, RecoverySystem) or m is None or \
                m.separation.time_s is None or m.separation.motor_mass_kg is None:
            return None
        if body == "motor" and not rec.motor_devices:
            return SeparatedBody("motor", m.separation.time_s, m.separation.motor_mass_kg,
                                 rec.motor_tumbling_drag_area_m2)
        if body == "sonde" and math.isfinite(self.canopy_open_s):
            return SeparatedBody("sonde", self.canopy_open_s, rec.system_mass_kg,
                                 rec.parachute.drag_area_m2 + rec.sonde_drag_area_m2)
        return None

    @classmethod
    def of(cls, mission: MissionResult) -> PlannedSequence:
        """The timeline of a planned (nominal) mission.

        Parameters
        ----------
        mission : MissionResult
            The plan, flown from the rail at the launch solution's setting.

        Returns
        -------
        PlannedSequence
        """
        sep = mission.separation.time_s
        if sep is None and mission.recovered_whole:
            apogee = mission.apogee()
            sep = None if apogee is None else apogee.time_s
        steady = next((float(sg.time_s[0]) for sg in mission.segments.get("sonde", ())
                       if sg.phase in STEADY_PHASES and len(sg.time_s)), math.nan)
        return cls(math.nan if sep is None else float(sep), steady,
                   tuple(mission.bodies), mission)


def _landed(name: str, mission: MissionResult, from_s: float) -> BodyLanding:
    mode = mission.mode(name).value
    ld = mission.landing(name)
    if ld is None:
        return BodyLanding(name, LandingStatus.NO_LANDING, f"{name} does not reach the "
                           f"ground ({mission.failure_reason or 'its flight ended'})",
                           mode, from_s)
    return BodyLanding(name, LandingStatus.OK, "", mode, from_s, ld.time_s, ld.east_m,
                       ld.north_m, ld.latitude_deg, ld.longitude_deg)


def _held(previous: LandingForecast | None, names: tuple[str, ...],
          why: str) -> list[BodyLanding]:
    out = []
    for name in names:
        old = None if previous is None else previous.body(name)
        if old is None or old.status is LandingStatus.FAILED:
            out.append(BodyLanding(name, LandingStatus.FAILED, f"{why}; and no earlier "
                                   "forecast to hold", "", math.nan))
        else:
            out.append(replace(old, status=LandingStatus.HELD, reason=(
                f"{why}: the forecast from the state of {old.from_time_s:.2f} s")))
    return out


def forecast_landings(rocket: Rocket, env: Environment, state: TrackState,
                      plan: PlannedSequence, *, previous: LandingForecast | None = None,
                      tracked_body: str = "sonde",
                      options: MissionOptions | None = None) -> LandingForecast:
    """Each body's landing under the planned sequence from the tracked state.

    Parameters
    ----------
    rocket : Rocket
        The vehicle as planned (whole).
    env : Environment
        The current environment (the latest wind).
    state : TrackState
        The tracked state (time since lift-off, site-ENU position and velocity).
    plan : PlannedSequence
        The planned mission's timeline.
    previous : LandingForecast, optional
        The last forecast: what the bodies not flown from this state keep.
    tracked_body : str, default "sonde"
        The body carrying the tracked receiver after the separation.
    options : MissionOptions, optional
        The mission's tolerances and descent model.

    Returns
    -------
    LandingForecast
        One entry per body of the plan, each with its status and reason.
    """
    t0 = time.perf_counter()
    t = state.time_s
    names = plan.bodies
    sep, opened = plan.separation_s, plan.canopy_open_s
    p = np.asarray(state.position_enu_m, float)
    alt = float(env.enu_to_latlon(p[0], p[1], p[2])[2])
    ground = env.site.altitude_m if options is None or \
        options.flight.ground_altitude_m is None else options.flight.ground_altitude_m
    if alt < ground:
        why = (f"the state of {t:.2f} s is {ground - alt:.1f} m under the ground "
               f"({ground:g} m): no flight from it")
        return LandingForecast(t, tuple(BodyLanding(n, LandingStatus.FAILED, why, "", t)
                                        for n in names), why, time.perf_counter() - t0)
    try:
        if not (t >= sep):                 # whole (NaN: the plan has no separation)
            mission = simulate_mission_from_state(rocket, env, zero_aoa_state(state, env),
                                                  options=options)
            bodies = [_landed(n, mission, t) for n in names]
            reason = "the planned mission flown from the tracked state"
        elif plan.mission is not None and tracked_body in names and isinstance(
                rocket.recovery, RecoverySystem) and (tracked_body == "motor" or t >= opened):
            track = simulate_body_from_state(rocket, plan.mission, tracked_body, BodyState(
                t, p, np.asarray(state.velocity_enu_mps, float), alt), options=options)
            bodies = _held(previous, tuple(n for n in names if n != tracked_body),
                           f"not tracked since the separation (planned {sep:.1f} s)")
            bodies.insert(names.index(tracked_body),
                          _body_landing(env, tracked_body, track, t))
            reason = (f"the {tracked_body} flown on from the tracked state"
                      + (f" (its canopy open since the planned {opened:.1f} s)"
                         if tracked_body == "sonde" else "") + "; the other bodies held")
        else:
            why = (f"at {t:.2f} s, between the planned separation ({sep:.1f} s) and the "
                   f"canopy's opening ({opened:.1f} s), the tracked state is of a body in "
                   "its deployment" if math.isfinite(opened) else
                   f"at {t:.2f} s, after the planned separation ({sep:.1f} s), the "
                   f"tracked body ({tracked_body}) has no descent this forecast can fly")
            bodies = _held(previous, names, why)
            reason = why
    except (FlightError, ConfigError, ValueError, RuntimeError) as exc:
        bodies = [BodyLanding(n, LandingStatus.FAILED, f"the forecast failed: {exc}", "",
                              t) for n in names]
        reason = f"the forecast from {t:.2f} s failed: {exc}"
    return LandingForecast(t, tuple(bodies), reason, time.perf_counter() - t0)


def separated_iip(rocket: Rocket, plan: PlannedSequence, body: str, state: TrackState,
                  env: Environment, *,
                  options: MissionOptions | None = None) -> ImpactPoint:
    """The IIP with drag of the tracked body after the separation: its planned descent
    from the state (it has no thrust: where it lands is where it would come down).

    Parameters
    ----------
    rocket : Rocket
        The vehicle the plan flew.
    plan : PlannedSequence
        The planned mission (``mission`` flown).
    body : str
        The tracked body, ``"motor"`` or ``"sonde"``.
    state : TrackState
        The tracked state, after the separation.
    env : Environment
        The current environment.
    options : MissionOptions, optional
        The tolerances.

    Returns
    -------
    ImpactPoint
        Method ``drag_<body>``; ``failed`` with the reason when it cannot be flown.
    """
    if plan.mission is None:
        return ImpactPoint(IipStatus.FAILED, "no planned mission", f"drag_{body}",
                           state.time_s)
    p = np.asarray(state.position_enu_m, float)
    alt = float(env.enu_to_latlon(p[0], p[1], p[2])[2])
    try:
        track = simulate_body_from_state(rocket, plan.mission, body, BodyState(
            state.time_s, p, np.asarray(state.velocity_enu_mps, float), alt),
            options=options, env=env)
    except (FlightError, ConfigError, ValueError, RuntimeError) as exc:
        return ImpactPoint(IipStatus.FAILED, f"the {body}'s fall failed: {exc}",
                           f"drag_{body}", state.time_s)
    if not track.landed:
        return ImpactPoint(IipStatus.FAILED, f"the {body}'s fall did not reach the "
                           "ground", f"drag_{body}", state.time_s)
    return ground_impact(env, state.time_s, float(track.time_s[-1]),
                         track.position_enu_m[-1], f"drag_{body}")


def _body_landing(env: Environment, body: str, track, from_s: float) -> BodyLanding:
    if not track.landed:
        return BodyLanding(body, LandingStatus.NO_LANDING, f"the {body}'s descent from "
                           "the state does not reach the ground", "nominal", from_s)
    p = track.position_enu_m[-1]
    lat, lon, _ = env.enu_to_latlon(p[0], p[1], p[2])
    return BodyLanding(body, LandingStatus.OK, "", "nominal", from_s,
                       float(track.time_s[-1]), float(p[0]), float(p[1]), float(lat),
                       float(lon))
