"""Everything after the payload leaves the rocket: the full phase model of a mission.

``simulate_mission(rocket, env, ...)`` flies rail -> free flight
(``sounding_ros.sim.ascent``) -> separation, then each body along its own chain of phases
(``sounding_ros.sim.phases``) to the ground:

* the **spent rocket**: a point mass with its tumbling drag area from separation to
  impact (its q crossings and apogee are still reported);
* the **sonde**: lines-first deployment (paper eqs 9-11, two variable-mass bodies, until
  line stretch), inflation (eqs 12-15: filling time from the deployment velocity, drag
  area growing with the inflation index, optional reefing stages; the opening load is
  the peak riser force on the sonde), the opening transient as a full point mass, then
  the steady descent under the canopy to the ground: the reduced point mass
  (``descent_model="point_mass"``: the wind plus the local terminal rate, quasi-steady)
  or the 9-DoF parachute-sonde system of eqs 16-22 (``descent_model="two_body"``).

A vehicle recovered **whole** (``recovery.devices``: a drogue and a main, RocketPy's
Calisto) flies the 6-DoF ascent to apogee, then comes down as one body, the
``"rocket"``, a point mass under its drag devices (``sim.phases.DeviceDescent``:
triggers, lags, inflation, reefing, releases). Its landing is also the spent motor's
(``landing("motor")``: the motor is inside it); there is no sonde. Drag devices on the
spent motor of the sonde system (``recovery.motor_devices``) fly the same phase after
the separation.

The separation condition (eqs 23-25): the canopy can fill only if its drag exceeds the
weight of the parachute system, D = k_s (CA)_s q >= G_s, i.e. q >= q_min = G_s/(k_s
(CA)_s) (eq 25), v >= v_min = sqrt(2 G_s/(k_s rho (CA)_s)) (eq 24). A plan whose
separation point fails it is a failure (``condition_ok`` false, ``FailureKind.
INFLATION_CONDITION``), and the sonde is flown to the ground the way it then comes
down: in a **failure mode** (:class:`DescentMode`), never under the canopy that cannot
have opened. The failure modes, each flown to the ground (``MissionResult.modes``, the
summary's ``descent_modes``):

* ``canopy_not_filled`` (eq 25 fails, or forced): the lines-first deployment (eqs
  9-11) to line stretch, then the sonde with the canopy trailing unfilled, a point mass
  of the system's mass with the sonde's, the pilot chute's and the streamered canopy's
  drag areas (``RecoverySystem.streamered_drag_area_m2``; the canopy's is the YAML's
  ``recovery.parachute.streamer_drag_area_m2``, 0 when not given: said in the
  warnings);
* ``parachute_not_deployed`` (forced only): the sonde with its pack closed, a point
  mass with its own drag area, from the separation;
* ``separation_not_reached`` (the trigger never came, or forced): the stack comes down
  whole, its 6-DoF ballistic flight (eqs 3-8) to the ground; the sonde and the motor
  land where it lands.

A forced mode comes from ``MissionOptions.failure_mode`` (``FailureKind.FORCED``); the
failure's message says what was flown instead.

``failure_mode="stage_not_ignited"`` (:data:`STAGE_FAILURE_MODES`, a multi-stage
vehicle's only; refused otherwise) is no descent mode: the upper stage does not light
(``sim.staging.not_ignited``), the stack coasts on from the separation below it with
the upper stage's full propellant, and everything after (its recovery sequence, each
body's descent mode) follows from that flight as the physics gives it; the mission's
warnings say so.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from enum import Enum
from typing import TypedDict, TypeVar

import numpy as np

from sounding_ros.env.environment import Environment
from sounding_ros.env.site import LaunchSite
from sounding_ros.errors import ConfigError
from sounding_ros.sim.ascent import (
    FlightContext,
    FlightOptions,
    FlightResult,
    InitialState,
    dcm_from_quaternions,
    simulate,
    simulate_from_state,
)
from sounding_ros.sim.events import Event
from sounding_ros.sim.kernels import core
from sounding_ros.sim.phases import (
    BodyState,
    DeploymentRecord,
    DeviceDescent,
    DeviceRecord,
    Inflation,
    InflationRecord,
    LinesFirstDeployment,
    OpeningTransient,
    Phase,
    QuasiSteadyDescent,
    Segment,
    Track,
    TumblingFall,
    TwoBodyDescent,
    TwoBodyRecord,
    fly_chain,
)
from sounding_ros.sim.rigid import flight_context
from sounding_ros.sim.staging import STAGE_NOT_IGNITED, not_ignited
from sounding_ros.vehicle.recovery_system import (
    DeviceRecovery,
    RecoverySystem,
    Separation,
    q_min_pa,
    v_min_mps,
)
from sounding_ros.vehicle.rocket import Rocket

__all__ = ["MissionOptions", "MissionResult", "MissionStatus", "FailureKind", "Failure",
           "Landing", "SeparationRecord", "Track", "simulate_mission",
           "simulate_mission_from_state", "simulate_body_from_state", "DESCENT_MODELS",
           "DescentMode", "FAILURE_MODES", "STAGE_FAILURE_MODES"]

DESCENT_MODELS = ("point_mass", "two_body")


class DescentMode(str, Enum):
    """How a body came down: as planned, or in a failure mode flown to the ground."""

    NOMINAL = "nominal"
    CANOPY_NOT_FILLED = "canopy_not_filled"            # eq 25 failed (or forced)
    PARACHUTE_NOT_DEPLOYED = "parachute_not_deployed"  # forced: the pack stays closed
    SEPARATION_NOT_REACHED = "separation_not_reached"  # the stack came down whole

    def __str__(self) -> str:
        return self.value


#: the modes ``MissionOptions.failure_mode`` can force
FAILURE_MODES = tuple(m.value for m in DescentMode if m is not DescentMode.NOMINAL)

#: the failure modes of the stage sequence ``MissionOptions.failure_mode`` also takes (a
#: multi-stage vehicle's): the upper stage does not light (``sim.staging``)
STAGE_FAILURE_MODES = (STAGE_NOT_IGNITED,)


@dataclass(frozen=True)
class MissionOptions:
    """The ascent's FlightOptions, the separation override and the descent model."""

    flight: FlightOptions = field(default_factory=FlightOptions)
    separation: Separation | None = None      # None: the rocket's recovery.separation
    descent_model: str = "point_mass"
    close_approach_step_s: float = 0.01       # step bound while the bodies are close
    close_approach_window_s: float = 40.0     # ... for this long after separation
    transient_s: float = 120.0                # full point mass after the opening
    descent_rtol: float = 1e-6
    # the lines-first deployment and the inflation (eqs 9-15): tight, for Table 1's
    # figures; their steps are bounded by close_approach_step_s
    deployment_rtol: float = 1e-9
    # the inflation's steps per filling stage (its opening load is the peak at the steps)
    inflation_steps: int = 200
    # a failure mode to fly whatever the physics gives (one of FAILURE_MODES, or of
    # STAGE_FAILURE_MODES: the upper stage does not light; None: the sonde comes down the
    # way the separation condition, eq 25, lets it)
    failure_mode: DescentMode | str | None = None

    def __post_init__(self) -> None:
        if self.failure_mode is not None:
            if self.failure_mode in STAGE_FAILURE_MODES:
                object.__setattr__(self, "failure_mode", str(self.failure_mode))
            elif self.failure_mode not in FAILURE_MODES:
                raise ValueError(f"failure_mode = {self.failure_mode!r}: must be one of "
                                 f"{FAILURE_MODES + STAGE_FAILURE_MODES} or None")
            else:
                object.__setattr__(self, "failure_mode", DescentMode(self.failure_mode))
        if not (isinstance(self.inflation_steps, int) and self.inflation_steps >= 1):
            raise ValueError(f"inflation_steps = {self.inflation_steps!r}: must be a whole "
                             "number >= 1")
        if self.descent_model not in DESCENT_MODELS:
            raise ValueError(f"descent_model = {self.descent_model!r}: must be one of "
                             f"{DESCENT_MODELS}")

    @property
    def forced_mode(self) -> DescentMode | None:
        """``failure_mode`` as a DescentMode (``__post_init__`` made it one; None: none
        forced)."""
        if self.failure_mode is None or self.stage_not_ignited:
            return None
        return DescentMode(self.failure_mode)

    @property
    def stage_not_ignited(self) -> bool:
        """Whether the upper stage is forced not to light (``stage_not_ignited``)."""
        return self.failure_mode == STAGE_NOT_IGNITED


class MissionStatus(str, Enum):
    OK = "ok"
    FAILED = "failed"     # the reason is MissionResult.failure

    def __str__(self) -> str:
        return self.value


class FailureKind(str, Enum):
    """Why a mission failed (the phases are still flown where they can be)."""

    SEPARATION_NOT_REACHED = "separation_not_reached"   # came down unseparated
    INFLATION_CONDITION = "inflation_condition"         # eq 25: q below q_min
    DESCENT_INCOMPLETE = "descent_incomplete"           # a body did not reach the ground
    FORCED = "forced"                                   # MissionOptions.failure_mode

    def __str__(self) -> str:
        return self.value


@dataclass(frozen=True)
class Failure:
    kind: FailureKind
    message: str


@dataclass(frozen=True)
class Landing:
    """Where and when a body reached the ground (ENU about the launcher, WGS-84)."""

    time_s: float
    east_m: float
    north_m: float
    latitude_deg: float
    longitude_deg: float

    def to_json(self) -> dict:
        return {"time_s": self.time_s, "east_m": self.east_m, "north_m": self.north_m,
                "lat_deg": self.latitude_deg, "lon_deg": self.longitude_deg}


_NO_LANDING = {"time_s": None, "east_m": None, "north_m": None, "lat_deg": None,
               "lon_deg": None}


@dataclass(frozen=True)
class SeparationRecord:
    """The separation (eqs 23-25): when and where, q against q_min, the bodies' masses.
    ``time_s`` is None when the trigger was never reached."""

    trigger: str
    trigger_value: float
    q_min_pa: float
    condition_ok: bool = False
    time_s: float | None = None
    altitude_m: float | None = None
    dynamic_pressure_pa: float | None = None
    v_min_mps: float | None = None
    velocity_mps: float | None = None
    flight_path_deg: float | None = None
    heading_deg: float | None = None
    motor_mass_kg: float | None = None
    system_mass_kg: float | None = None

    def to_json(self) -> dict:
        return {k: getattr(self, k) for k in (
            "time_s", "altitude_m", "dynamic_pressure_pa", "q_min_pa", "v_min_mps",
            "velocity_mps", "condition_ok", "flight_path_deg", "heading_deg", "trigger",
            "trigger_value", "motor_mass_kg", "system_mass_kg")}


@dataclass(frozen=True)
class MissionResult:
    """The ascent, the separation, each body's track and phases, and what they measured.
    ``summary()`` is its JSON form (the one place the dict is made)."""

    ascent: FlightResult
    environment: Environment
    recovery: RecoverySystem | DeviceRecovery | None     # the rocket's (None: none)
    separation: SeparationRecord
    motor: Track | None
    sonde: Track | None
    deployment: DeploymentRecord
    inflation: InflationRecord
    distance_time_s: np.ndarray       # since separation
    distance_m: np.ndarray            # rocket to sonde
    motor_events: tuple[Event, ...]
    descent_model: str
    failure: Failure | None
    wall_time_s: float
    two_body: TwoBodyRecord | None = None
    segments: dict[str, tuple[Segment, ...]] = field(default_factory=dict, repr=False)
    devices: dict[str, tuple[DeviceRecord, ...]] = field(default_factory=dict)
    warnings: tuple[str, ...] = ()
    # a multi-stage vehicle's jettisoned stages, by stage name, from their separation
    stages: dict[str, Track] = field(default_factory=dict)
    # how each body came down (a body not named: nominal)
    modes: dict[str, DescentMode] = field(default_factory=dict)

    @property
    def recovered_whole(self) -> bool:
        """The vehicle came down in one piece (no separation): under its devices, or
        ballistic when it has no recovery (a multi-stage vehicle's upper stage)."""
        return self.recovery is None or isinstance(self.recovery, DeviceRecovery)

    @property
    def bodies(self) -> dict[str, Track]:
        """The bodies that came down, by name: "rocket" (a vehicle recovered whole), or
        "sonde" and "motor"."""
        if self.recovered_whole:
            out = {} if self.motor is None else {"rocket": self.motor}
        else:
            out = {k: v for k, v in (("sonde", self.sonde), ("motor", self.motor))
                   if v is not None}
        return {**out, **self.stages}

    @property
    def site(self) -> LaunchSite:
        return self.environment.site

    @property
    def status(self) -> MissionStatus:
        return MissionStatus.FAILED if self.failure is not None else MissionStatus.OK

    @property
    def failure_reason(self) -> str:
        """The failure's message ("" when the mission succeeded)."""
        return "" if self.failure is None else self.failure.message

    def mode(self, body: str) -> DescentMode:
        """How ``body`` came down (nominal unless it flew a failure mode)."""
        if self.recovered_whole and body == "motor":
            body = "rocket"
        return self.modes.get(body, DescentMode.NOMINAL)

    @property
    def descent_mode(self) -> DescentMode:
        """The mission's failure mode (the first body's that is not nominal), else
        nominal."""
        return next((m for m in self.modes.values() if m is not DescentMode.NOMINAL),
                    DescentMode.NOMINAL)

    def phases(self, body: str) -> list[str]:
        """The phases a body flew ("motor", "sonde"), in order."""
        if self.recovered_whole and body in ("motor", "rocket"):
            body = "rocket"
        return [s.phase for s in self.segments.get(body, ())]

    def landing(self, body: str) -> Landing | None:
        """Where ``body`` ("motor", "sonde", "rocket", a stage's name) landed; None when
        it did not."""
        if body not in ("motor", "sonde", "rocket") and body not in self.stages:
            return None      # a stage that was never jettisoned (or no such body)
        track = {"motor": self.motor, "sonde": self.sonde, "rocket": (
            self.motor if self.recovered_whole else None), **self.stages}[body]
        if track is None or not track.landed:
            return None
        p = track.position_enu_m[-1]
        lat, lon, _ = self.environment.enu_to_latlon(p[0], p[1], p[2])
        return Landing(float(track.time_s[-1]), float(p[0]), float(p[1]), float(lat),
                       float(lon))

    def apogee(self) -> Event | None:
        """The apogee: the ascent's, else (separated on the way up) the spent motor's."""
        ev = self.ascent.event("apogee")
        if ev is None:
            ev = next((e for e in self.motor_events if e.name == "apogee"), None)
        return ev

    def summary(self) -> dict:
        s = self.ascent.summary()
        q = list(s["q_crossings"])
        apo = self.apogee()
        s["apogee_time_s"] = None if apo is None else apo.time_s
        s["apogee_altitude_m"] = None if apo is None else apo.altitude_m
        for ev in self.motor_events:
            if ev.name.startswith("q_"):
                q.append({"q_pa": ev.value, "time_s": ev.time_s, "altitude_m": ev.altitude_m})
        s["q_crossings"] = sorted(q, key=lambda c: c["time_s"])
        s["separation"] = self.separation.to_json()
        s["deployment"] = self.deployment.to_json()
        s["inflation"] = self.inflation.to_json()
        s["descent_model"] = self.descent_model
        s["phases"] = {body: self.phases(body) for body in ("motor", "sonde",
                                                             *self.stages)}
        s["bodies"] = list(self.bodies)
        s["recovered_whole"] = self.recovered_whole
        s["devices"] = {body: [d.to_json() for d in recs]
                        for body, recs in self.devices.items()}
        s["warnings"] = list(self.warnings)
        if self.two_body is not None:
            s["two_body_descent"] = self.two_body.to_json()
        for body in ("sonde", "motor"):
            land = self.landing(body)
            s[f"{body}_landing"] = dict(_NO_LANDING) if land is None else land.to_json()
        if self.recovered_whole:
            land = self.landing("rocket")
            s["rocket_landing"] = dict(_NO_LANDING) if land is None else land.to_json()
        s["landings"] = {}
        for name in self.bodies:
            land = self.landing(name)
            s["landings"][name] = dict(_NO_LANDING) if land is None else land.to_json()
        s["stage_landings"] = {}
        for name in self.stages:
            land = self.landing(name)
            s["stage_landings"][name] = dict(_NO_LANDING) if land is None \
                else land.to_json()
        s["impact"] = s["motor_landing"]
        s["failure_reason"] = self.failure_reason
        s["failure_kind"] = None if self.failure is None else self.failure.kind.value
        s["descent_mode"] = self.descent_mode.value
        s["descent_modes"] = {name: self.mode(name).value for name in self.bodies}
        s["status"] = self.status.value
        s["wall_time_s"] = self.wall_time_s
        return s


def simulate_mission(rocket: Rocket, env: Environment, *, elevation_deg: float = 85.0,
                     azimuth_deg: float = 0.0,
                     options: MissionOptions | None = None) -> MissionResult:
    """Fly the whole mission: the ascent, the separation and every body to the ground.

    Rail and free flight (eqs 1-8), the separation condition (eqs 23-25), then each
    body along its chain of phases: the lines-first deployment (eqs 9-11), inflation
    (eqs 12-15) and the descent (eqs 16-22, or the point-mass descent) for the sonde,
    the motor's fall; or a vehicle recovered whole under its devices. All of it on the
    environment's one Earth, atmosphere and wind. A nominal sequence that cannot finish
    is flown to the ground in the mode physics then gives (``DescentMode``), never
    dropped.

    Parameters
    ----------
    rocket : Rocket
        The vehicle; it needs a recovery section, or lower stages.
    env : Environment
        Site, Earth, atmosphere and wind.
    elevation_deg : float, default 85.0
        Launcher elevation above the horizontal, degrees, in (0, 90].
    azimuth_deg : float, default 0.0
        Launcher azimuth, degrees clockwise from north.
    options : MissionOptions, optional
        Flight and descent tolerances, the descent model, the separation trigger and a
        forced failure mode (defaults: ``MissionOptions()``).

    Returns
    -------
    MissionResult
        The ascent, the separation record, each body's track, phases and landing (with
        its descent mode), and ``status``; ``summary()`` is its JSON form.

    Raises
    ------
    ConfigError
        The rocket has no recovery section, or a failure mode that does not apply to it
        (``stage_not_ignited`` on a single-stage rocket).
    ValueError
        As :func:`~sounding_ros.sim.ascent.simulate`.
    FlightError
        As :func:`~sounding_ros.sim.ascent.simulate`.
    """
    def fly(vehicle: Rocket, opts: FlightOptions) -> FlightResult:
        return simulate(vehicle, env, elevation_deg=elevation_deg, azimuth_deg=azimuth_deg,
                        options=opts)
    return _mission(rocket, env, fly, options)


def simulate_mission_from_state(rocket: Rocket, env: Environment, state: InitialState, *,
                                options: MissionOptions | None = None) -> MissionResult:
    """Fly the rest of the mission from a free-flight state: the planned sequence (the
    motor burning on its own clock, the separation, each body to the ground) as
    :func:`simulate_mission` flies it from the rail.

    The flight tracker's landing forecast (issue 28): ``state.time_s`` is the time since
    lift-off; a separation whose trigger the flight from the state never reaches (a
    state already past apogee, for the apogee trigger) is flown as
    ``separation_not_reached``, as from the rail.

    Parameters
    ----------
    rocket : Rocket
        The vehicle, whole (before any separation); it needs a recovery section, or
        lower stages.
    env : Environment
        Site, Earth, atmosphere and wind.
    state : InitialState
        The free-flight state to start from (no rail).
    options : MissionOptions, optional
        As :func:`simulate_mission`.

    Returns
    -------
    MissionResult
        As :func:`simulate_mission`; its ascent starts at ``state.time_s``.

    Raises
    ------
    ConfigError
        As :func:`simulate_mission`.
    ValueError
        As :func:`~sounding_ros.sim.ascent.simulate_from_state`.
    """
    def fly(vehicle: Rocket, opts: FlightOptions) -> FlightResult:
        return simulate_from_state(vehicle, state, env, options=opts)
    return _mission(rocket, env, fly, options)


def simulate_body_from_state(rocket: Rocket, plan: MissionResult, body: str,
                             state: BodyState, *,
                             options: MissionOptions | None = None,
                             env: Environment | None = None) -> Track:
    """One body of a flown (planned) mission to the ground from a state of its own after
    the separation: the spent motor's phases as the plan flies them (its fall, or its
    drag devices on the plan's clock), or the sonde under its open canopy (the
    quasi-steady point mass of the nominal chain's last phase).

    Parameters
    ----------
    rocket : Rocket
        The vehicle the plan flew.
    plan : MissionResult
        The planned mission of a sonde system, flown with a separation: its separation
        record gives the motor's mass, its environment the air and wind.
    body : str
        ``"motor"`` or ``"sonde"``.
    state : BodyState
        The body's time since lift-off (after the plan's separation), ENU position and
        velocity, altitude.
    options : MissionOptions, optional
        The tolerances (``descent_rtol``) and the flight's ground altitude.
    env : Environment, optional
        The air and wind to fly it in (default: the plan's); the site must be the
        plan's.

    Returns
    -------
    Track
        The descent; ``landed`` says whether it reached the ground.

    Raises
    ------
    ConfigError
        The plan has no sonde system, or no separation.
    ValueError
        Another body, or a sonde state before the plan's canopy is open (a body in its
        deployment and inflation has no state a point can fly from).
    """
    options = options or MissionOptions()
    rec = plan.recovery
    if not isinstance(rec, RecoverySystem) or plan.separation.time_s is None:
        raise ConfigError("the plan has no sonde system with a separation: no body of it "
                          "to fly on from a state")
    fo = options.flight
    if env is None:
        env, kernel = plan.environment, _kernel(plan.ascent)
    else:
        kernel = flight_context(rocket, env)
    ground = env.site.altitude_m if fo.ground_altitude_m is None else fo.ground_altitude_m
    if body == "motor":
        phases = _motor_phases(rec, kernel, options, plan.separation, ground,
                               _burnout_s(plan.ascent, rocket))
    elif body == "sonde":
        opened = next((float(sg.time_s[0]) for sg in plan.segments.get("sonde", ())
                       if sg.phase in ("quasi_steady_descent", "two_body_descent")),
                      math.inf)
        if state.time_s < opened:
            raise ValueError(f"the sonde at {state.time_s:.2f} s: its canopy opens at "
                             f"{opened:.2f} s in the plan; before, it is in its "
                             "deployment and inflation")
        phases = [QuasiSteadyDescent(kernel, rec, ground, options.descent_rtol)]
    else:
        raise ValueError(f"body {body!r}: motor or sonde")
    return fly_chain(phases, state, env)[0]


#: how a mission's ascent is flown (the vehicle, after any forced failure mode, and the
#: flight options): from the rail at a launcher setting, or from a state
AscentFlier = Callable[[Rocket, FlightOptions], FlightResult]


def _mission(rocket: Rocket, env: Environment, fly: AscentFlier,
             options: MissionOptions | None) -> MissionResult:
    """The mission of :func:`simulate_mission` with its ascent flown by ``fly``."""
    t_start = time.perf_counter()
    options = options or MissionOptions()
    if rocket.recovery is None and not rocket.staged:
        raise ConfigError(f"rocket {rocket.name!r} has no recovery section")
    rec = rocket.recovery
    if options.stage_not_ignited:       # refused (naming failure_mode) unless staged
        rocket = not_ignited(rocket)
    forced = options.forced_mode
    if forced is not None and not isinstance(rec, RecoverySystem):
        raise ValueError(f"failure_mode = {forced.value!r}: the failure modes "
                         "are the sonde system's (a separation, a parachute); rocket "
                         f"{rocket.name!r} has none")
    if rec is None:
        if options.separation is not None:
            raise ValueError(f"rocket {rocket.name!r} has no recovery: no separation to "
                             "override")
        result = _mission_ballistic(rocket, env, fly, options, t_start)
    elif isinstance(rec, DeviceRecovery):
        if options.separation is not None:
            raise ValueError(f"rocket {rocket.name!r} is recovered whole under its drag "
                             "devices: it has no separation to override")
        result = _mission_whole(rocket, rec, env, fly, options, t_start)
    else:
        result = _mission_sonde(rocket, rec, env, fly, options, t_start)
    if not result.ascent.staging:
        return result
    return _with_spent_stages(result, env, options, t_start)


def _mission_sonde(rocket: Rocket, rec: RecoverySystem, env: Environment,
                   fly: AscentFlier, options: MissionOptions, t_start: float) -> MissionResult:
    """The paper's sonde system (``rec``, the rocket's recovery): separation, the
    sonde's chain (nominal or the failure mode the separation leaves it,
    :func:`_sonde_mode`), the spent motor's; without a separation, the stack's fall
    (:func:`_mission_unseparated`)."""
    plan = options.separation or rec.separation
    fo = options.flight
    forced = options.forced_mode
    joined = forced is DescentMode.SEPARATION_NOT_REACHED
    ascent = fly(rocket, replace(fo, separation_trigger=None if joined else plan.trigger,
                                 separation_value=math.nan if joined else plan.value,
                                 stop="impact"))
    ground = env.site.altitude_m if fo.ground_altitude_m is None else fo.ground_altitude_m
    ev = None if joined else ascent.event("separation") or (
        ascent.event("apogee") if plan.trigger == "apogee" else None)
    if ev is None:
        return _mission_unseparated(rec, env, ascent, plan, options, t_start)
    kernel = _kernel(ascent)       # the kernels' view of (rocket, env), compiled once
    sep, motor0, sonde0 = _separate(rec, kernel, env, ev, plan)
    t_sep = _separated(sep)[0]
    mode, failure, mode_warnings = _sonde_mode(rec, sep, forced)
    motor, motor_segs = fly_chain(_motor_phases(rec, kernel, options, sep, ground,
                                                _burnout_s(ascent, rocket)), motor0, env)
    sonde, sonde_segs = fly_chain(_sonde_phases(rec, kernel, options, sep, ground, mode),
                                  sonde0, env)
    win_end = t_sep + options.close_approach_window_s
    grid, dist = _distance(sonde, motor, min(sonde.time_s[-1], motor.time_s[-1], win_end))
    flown = _last_record(sonde_segs, DeploymentRecord)
    deployment = replace(DeploymentRecord(None, None, math.nan) if flown is None else flown,
                         min_distance_m=_min_after_opening(dist))
    inflation = _last_record(sonde_segs, InflationRecord)
    motor_devices = next((seg.record for seg in motor_segs
                          if isinstance(seg.record, tuple)), ())
    return MissionResult(
        ascent=ascent, environment=env, recovery=rec, separation=sep, motor=motor,
        sonde=sonde, deployment=deployment,
        inflation=InflationRecord(None, None) if inflation is None else inflation,
        distance_time_s=grid - t_sep, distance_m=dist,
        motor_events=tuple(e for s in motor_segs for e in s.events),
        descent_model=options.descent_model, failure=failure,
        wall_time_s=time.perf_counter() - t_start,
        two_body=_last_record(sonde_segs, TwoBodyRecord),
        segments={"motor": tuple(motor_segs), "sonde": tuple(sonde_segs)},
        devices={"motor": motor_devices} if motor_devices else {},
        warnings=mode_warnings + _unfinished("sonde", sonde_segs)
        + _unfinished("motor", motor_segs)
        + _devices_too_late("motor", motor_devices, motor),
        modes={"sonde": mode, "motor": DescentMode.NOMINAL})


def _sonde_mode(rec: RecoverySystem, sep: SeparationRecord, forced: DescentMode | None
                ) -> tuple[DescentMode, Failure | None, tuple[str, ...]]:
    """How the sonde comes down after the separation ``sep``: the forced mode, else
    under its canopy when eq 25 holds (q >= q_min), else with the canopy trailing
    unfilled; the failure (its message says what is flown instead) and the warnings
    that state what the failure mode's fall assumes."""
    short = None if sep.condition_ok else (
        f"separation at q = {sep.dynamic_pressure_pa:.2f} Pa is below q_min = "
        f"{sep.q_min_pa:.2f} Pa (eq 25, k_s = {rec.parachute.k_s:.4f}): the canopy cannot "
        "fill")
    mode = forced or (DescentMode.NOMINAL if short is None else
                      DescentMode.CANOPY_NOT_FILLED)
    if mode is DescentMode.NOMINAL:
        return mode, None, ()
    if mode is DescentMode.CANOPY_NOT_FILLED:
        flown = ("the lines-first deployment (eqs 9-11) to line stretch, then the canopy "
                 "did not fill: " + rec.streamered_drag_area_note())
    else:
        flown = (f"the parachute was not deployed: the sonde fell with its pack closed, "
                 f"a point mass of {rec.system_mass_kg:.4g} kg (sonde and pack) under its "
                 f"own drag area {rec.sonde_drag_area_m2:.4g} m^2 "
                 "(recovery.sonde_drag_area_m2)")
    if forced is None:
        return mode, Failure(FailureKind.INFLATION_CONDITION,
                             f"{short}; flown instead: {flown}"), (flown,)
    also = "" if short is None else f"; the plan also fails eq 25 ({short})"
    return mode, Failure(FailureKind.FORCED, (
        f"failure mode {mode.value} forced (MissionOptions.failure_mode); flown instead: "
        f"{flown}{also}")), (flown,)


def _mission_unseparated(rec: RecoverySystem, env: Environment, ascent: FlightResult,
                         plan: Separation, options: MissionOptions,
                         t_start: float) -> MissionResult:
    """No separation (its trigger never came, or forced): the stack comes down whole,
    its 6-DoF flight (eqs 3-8) to the ground (the ascent already flew there, stop
    "impact"); the sonde and the spent motor land where it lands."""
    track, segs = _rigid_track(ascent)
    segs = [replace(sg, phase="unseparated_fall") for sg in segs]
    forced = options.failure_mode is DescentMode.SEPARATION_NOT_REACHED
    why = ("the separation was forced to fail (MissionOptions.failure_mode "
           "separation_not_reached)" if forced else
           f"the separation trigger ({plan.trigger} {plan.value:g}) was never reached")
    flown = ("the rocket came down unseparated with the sonde inside: both land where "
             "the stack's 6-DoF ballistic flight (eqs 3-8, the rocket's own "
             "aerodynamics) lands" if track.landed else
             f"the rocket came down unseparated, and the stack did not reach the ground "
             f"({ascent.status}): no landing")
    return MissionResult(
        ascent, env, rec, SeparationRecord(plan.trigger, plan.value, q_min_pa(rec)),
        track, track, DeploymentRecord(None, None, math.nan),
        InflationRecord(None, None), np.zeros(0), np.zeros(0), (),
        options.descent_model, Failure(
            FailureKind.FORCED if forced else FailureKind.SEPARATION_NOT_REACHED,
            f"{why}: {flown}"), time.perf_counter() - t_start,
        segments={"motor": tuple(segs), "sonde": tuple(segs)}, warnings=(flown,),
        modes={"sonde": DescentMode.SEPARATION_NOT_REACHED,
               "motor": DescentMode.SEPARATION_NOT_REACHED})


def _devices_too_late(body: str, records, track: Track | None) -> tuple[str, ...]:
    """A warning for each device of a body that landed before the device opened: its
    trigger fired, but trigger time + lag came after the landing, so the body came down
    without it (the descent is right; the recovery sequence is not what was meant)."""
    if track is None or not track.landed or not records:
        return ()
    t_land = float(track.time_s[-1])
    out = []
    for r in records:
        if r.triggered_s is None or r.opened_s is None or r.opened_s <= t_land + 1e-9:
            continue
        if r.released_s is not None and r.released_s <= t_land + 1e-9:
            continue          # cut away before it opened: the sequence meant it
        out.append(f"{body} device {r.name!r} ({r.trigger}) never opened: triggered at "
                   f"t {r.triggered_s:.2f} s ({r.triggered_altitude_m:,.0f} m), its lag "
                   f"of {r.opened_s - r.triggered_s:g} s puts the opening at t "
                   f"{r.opened_s:.2f} s, after the {body} landed at t {t_land:.2f} s: "
                   f"the {body} came down without it")
    return tuple(out)


def _unfinished(body: str, segs) -> tuple[str, ...]:
    """A warning when a body's chain stopped at a phase it could not finish (e.g. the
    deployment's cord flipping taut and slack ``MAX_CORD_SWITCHES`` times): the body has
    no landing."""
    last = segs[-1] if segs else None
    if last is None or last.completed or last.landed:
        return ()
    return (f"the {body}'s {last.phase} did not finish ({last.status}): the {body} has no "
            "landing",)


def _separate(rec: RecoverySystem, kernel: FlightContext, env: Environment, ev: Event,
              plan: Separation) -> tuple[SeparationRecord, BodyState, BodyState]:
    """Eqs 23-25 at the separation event, and the two bodies pushed apart along the axis
    by the ejection velocity, momentum conserved."""
    o = core.observe(core.MODEL_6DOF, np.array([ev.time_s]), ev.state[None, :],
                     kernel.tables())[0]
    q_sep = float(o[core.OBS_Q])
    rho_sep = float(env.atmosphere.at(ev.altitude_m).density_kgpm3)
    g = 9.80665
    qmin = q_min_pa(rec, g)
    c = dcm_from_quaternions(ev.state[None, 6:10])[0]
    axis, v, pos = c[:, 0], c @ ev.state[3:6], ev.state[0:3].copy()
    m_total = float(o[core.OBS_MASS])
    m_sys = rec.system_mass_kg
    m_motor = m_total - m_sys
    if m_motor <= 0.0:
        raise ConfigError(f"sonde and parachute ({m_sys:g} kg) outweigh the rocket at "
                          f"separation ({m_total:g} kg)")
    dv = plan.relative_velocity_mps
    record = SeparationRecord(
        trigger=plan.trigger, trigger_value=plan.value, q_min_pa=qmin,
        condition_ok=bool(q_sep >= qmin), time_s=ev.time_s, altitude_m=ev.altitude_m,
        dynamic_pressure_pa=q_sep, v_min_mps=v_min_mps(rec, rho_sep, g),
        velocity_mps=float(np.linalg.norm(v)),
        flight_path_deg=math.degrees(math.atan2(v[2], math.hypot(v[0], v[1]))),
        heading_deg=math.degrees(math.atan2(v[0], v[1])) % 360.0,
        motor_mass_kg=m_motor, system_mass_kg=m_sys)
    motor = BodyState(ev.time_s, pos, v - (m_sys / m_total) * dv * axis, ev.altitude_m)
    sonde = BodyState(ev.time_s, pos, v + (m_motor / m_total) * dv * axis, ev.altitude_m)
    return record, motor, sonde


def body_drag_area_m2(rocket: Rocket) -> float:
    """A whole vehicle's own drag area as a point mass after apogee: the YAML's
    ``recovery.body_drag_area_m2``, else its power-off axial force coefficient at the
    lowest Mach of its table times the reference area (the body falling along its axis:
    the least drag it can have)."""
    rec = rocket.recovery
    if isinstance(rec, DeviceRecovery) and rec.body_drag_area_m2 is not None:
        return rec.body_drag_area_m2
    return float(rocket.aero.axial_power_off[0]) * rocket.reference_area_m2


def _mission_whole(rocket: Rocket, rec: DeviceRecovery, env: Environment,
                   fly: AscentFlier, options: MissionOptions, t_start: float) -> MissionResult:
    """The vehicle recovered whole (``rec``, the rocket's recovery): the 6-DoF ascent to
    apogee, then one body under its drag devices to the ground."""
    fo = options.flight
    ascent = fly(rocket, replace(fo, separation_trigger="apogee",
                                 separation_value=math.nan, stop="impact"))
    ground = env.site.altitude_m if fo.ground_altitude_m is None else fo.ground_altitude_m
    no_sep = SeparationRecord("none", math.nan, math.nan)
    ev = ascent.event("apogee")
    empty = _NoSonde(deployment=DeploymentRecord(None, None, math.nan),
                     inflation=InflationRecord(None, None), distance_time_s=np.zeros(0),
                     distance_m=np.zeros(0))
    if ev is None:
        return MissionResult(
            ascent, env, rec, no_sep, None, None, motor_events=(),
            descent_model=options.descent_model, failure=Failure(
                FailureKind.SEPARATION_NOT_REACHED, "the ascent never reached apogee: "
                "no drag device was deployed"),
            wall_time_s=time.perf_counter() - t_start, **empty)
    kernel = _kernel(ascent)
    o = core.observe(core.MODEL_6DOF, np.array([ev.time_s]), ev.state[None, :],
                     kernel.tables())[0]
    c = dcm_from_quaternions(ev.state[None, 6:10])[0]
    start = BodyState(ev.time_s, ev.state[0:3].copy(), c @ ev.state[3:6], ev.altitude_m)
    refs = (("liftoff", 0.0), ("burnout", _burnout_s(ascent, rocket)), ("apogee", ev.time_s),
            ("handover", ev.time_s))
    phase = DeviceDescent(kernel, rec.devices, float(o[core.OBS_MASS]),
                          body_drag_area_m2(rocket), ground, env.site.altitude_m,
                          t_max_s=fo.t_max_s + ev.time_s, rtol=options.descent_rtol,
                          ref_times=refs)
    track, segs = fly_chain([phase], start, env)
    last = segs[-1].record          # a DeviceDescent's: each device's record
    records = last if isinstance(last, tuple) else ()
    warnings = tuple(
        f"device {r.name!r}: its trigger ({r.trigger}) already held at apogee, where the "
        "descent begins: it deployed there; a deployment on the way up is not modelled "
        "(the ascent is flown without devices)"
        for r in records if r.immediate and r.trigger != "at apogee")
    warnings += _devices_too_late("rocket", records, track)
    if rec.body_drag_area_m2 is None:
        warnings += (f"body drag area after apogee assumed: the power-off axial force "
                     f"coefficient at the lowest Mach times the reference area, "
                     f"{body_drag_area_m2(rocket):.4g} m^2 (recovery.body_drag_area_m2 "
                     "not given)",)
    if options.descent_model == "two_body":
        warnings += ("descent_model two_body is the sonde's 9-DoF parachute-sonde model "
                     "(eqs 16-22): a vehicle under its drag devices descends as a point "
                     "mass",)
    failure = None if track.landed else Failure(
        FailureKind.DESCENT_INCOMPLETE,
        f"the descent under the drag devices did not reach the ground "
        f"({segs[-1].status})")
    return MissionResult(
        ascent=ascent, environment=env, recovery=rec, separation=no_sep, motor=track,
        sonde=None, motor_events=tuple(e for s in segs for e in s.events),
        descent_model="point_mass", failure=failure,
        wall_time_s=time.perf_counter() - t_start, segments={"rocket": tuple(segs)},
        devices={"rocket": tuple(records)}, warnings=warnings, **empty)


def _mission_ballistic(rocket: Rocket, env: Environment, fly: AscentFlier,
                       options: MissionOptions, t_start: float) -> MissionResult:
    """A multi-stage vehicle without recovery: its upper stage flies the 6-DoF ascent to
    the ground (the "rocket"), and each jettisoned stage its own fall."""
    fo = options.flight
    ascent = fly(rocket, replace(fo, separation_trigger=None, stop="impact"))
    track, segs = _rigid_track(ascent)
    failure = None if track.landed else Failure(
        FailureKind.DESCENT_INCOMPLETE, f"the upper stage did not reach the ground "
        f"({ascent.status})")
    return MissionResult(
        ascent=ascent, environment=env, recovery=None,
        separation=SeparationRecord("none", math.nan, math.nan), motor=track, sonde=None,
        deployment=DeploymentRecord(None, None, math.nan),
        inflation=InflationRecord(None, None), distance_time_s=np.zeros(0),
        distance_m=np.zeros(0), motor_events=(), descent_model="none", failure=failure,
        wall_time_s=time.perf_counter() - t_start, segments={"rocket": tuple(segs)},
        warnings=("no recovery: the upper stage comes down ballistic, in 6-DoF, with "
                  "its aerodynamics",))


class _NoSonde(TypedDict):
    """The MissionResult fields of a mission without a sonde (nothing deployed)."""

    deployment: DeploymentRecord
    inflation: InflationRecord
    distance_time_s: np.ndarray
    distance_m: np.ndarray


def _kernel(ascent: FlightResult) -> FlightContext:
    """The kernels' context the ascent was flown with (``simulate`` always keeps it)."""
    if ascent.context is None:
        raise RuntimeError("the ascent has no kernel context (FlightResult.context is "
                           "None): the phases after it need the one sim.ascent.simulate "
                           "keeps")
    return ascent.context


def _separated(sep: SeparationRecord) -> tuple[float, float, float]:
    """(time, spent motor's mass, dynamic pressure) of a separation that was flown: the
    phases after it are built from :func:`_separate`'s record, which has them all."""
    if sep.time_s is None or sep.motor_mass_kg is None or sep.dynamic_pressure_pa is None:
        missing = [k for k in ("time_s", "motor_mass_kg", "dynamic_pressure_pa")
                   if getattr(sep, k) is None]
        raise RuntimeError(f"the separation record has no {', '.join(missing)}: the "
                           "phases after a separation need one that was flown")
    return sep.time_s, sep.motor_mass_kg, sep.dynamic_pressure_pa


_R = TypeVar("_R")


def _last_record(segs: Sequence[Segment], kind: type[_R]) -> _R | None:
    """The last record of type ``kind`` among a chain's segments (None: no phase made
    one)."""
    found = [sg.record for sg in segs if isinstance(sg.record, kind)]
    return found[-1] if found else None


def _burnout_s(ascent: FlightResult, rocket: Rocket) -> float:
    """The (upper stage's) burnout time since lift-off."""
    ev = ascent.event("burnout")
    if ev is not None:
        return ev.time_s
    # the flight ended before it (a staged upper stage's motor is lit at PAR_TIGN)
    return float(_kernel(ascent).par[core.PAR_TIGN]) + rocket.burn_time_s


def _motor_phases(rec: RecoverySystem, kernel: FlightContext, o: MissionOptions,
                  sep: SeparationRecord, ground: float, t_burnout: float) -> list[Phase]:
    t_sep, m_motor, q_sep = _separated(sep)
    if rec.motor_devices:
        return [DeviceDescent(
            kernel, rec.motor_devices, m_motor, rec.motor_tumbling_drag_area_m2,
            ground, kernel.par[core.PAR_HSITE], t_max_s=o.flight.t_max_s + t_sep,
            rtol=o.descent_rtol, ref_times=(
                ("liftoff", 0.0), ("burnout", t_burnout),
                ("separation", t_sep), ("handover", t_sep)),
            close_until_s=t_sep + o.close_approach_window_s,
            close_step_s=o.close_approach_step_s,
            q_crossings_pa=tuple(q for q in o.flight.q_crossings_pa if q < q_sep))]
    return [TumblingFall(kernel, m_motor, rec.motor_tumbling_drag_area_m2, ground,
                         close_until_s=t_sep + o.close_approach_window_s,
                         close_step_s=o.close_approach_step_s,
                         t_max_s=o.flight.t_max_s + t_sep, rtol=o.descent_rtol,
                         q_crossings_pa=tuple(q for q in o.flight.q_crossings_pa
                                              if q < q_sep))]


def _sonde_phases(rec: RecoverySystem, kernel: FlightContext, o: MissionOptions,
                  sep: SeparationRecord, ground: float,
                  mode: DescentMode = DescentMode.NOMINAL) -> list[Phase]:
    """Deployment, inflation, the opening transient (the full point mass until the rocket
    is away and ``transient_s`` after the opening), then the steady descent; in a
    failure mode, the fall it gives (:func:`_failed_sonde_phases`)."""
    win_end = _separated(sep)[0] + o.close_approach_window_s
    if mode is not DescentMode.NOMINAL:
        return _failed_sonde_phases(rec, kernel, o, sep, ground, mode)
    steady: Phase = (TwoBodyDescent(kernel, rec, ground) if o.descent_model == "two_body"
                     else QuasiSteadyDescent(kernel, rec, ground, o.descent_rtol))
    return [LinesFirstDeployment(kernel, rec, ground, o.close_approach_step_s,
                                 rtol=o.deployment_rtol),
            Inflation(kernel, rec, ground, o.close_approach_step_s, rtol=o.deployment_rtol,
                      steps_per_stage=o.inflation_steps),
            OpeningTransient(kernel, rec, ground, win_end, o.close_approach_step_s,
                             o.transient_s, o.descent_rtol),
            steady]


#: the longest fall of a sonde in a failure mode after separation (s): the canopy's
#: quasi-steady descent's bound; a fall that takes longer has no landing (said)
FAILED_FALL_MAX_S = 4 * 86400.0


def _failed_sonde_phases(rec: RecoverySystem, kernel: FlightContext, o: MissionOptions,
                         sep: SeparationRecord, ground: float,
                         mode: DescentMode) -> list[Phase]:
    """The sonde's chain in a failure mode: ``canopy_not_filled``, the lines-first
    deployment (eqs 9-11) then a point mass (sonde and pack) under the streamered drag
    area; ``parachute_not_deployed``, a point mass under the sonde's own drag area from
    the separation. Each falls with the full point mass (gravity, drag in the local
    wind) to the ground."""
    t_sep = _separated(sep)[0]
    win_end = t_sep + o.close_approach_window_s

    def fall(area: float, name: str) -> TumblingFall:
        return TumblingFall(kernel, rec.system_mass_kg, area, ground,
                            close_until_s=win_end, close_step_s=o.close_approach_step_s,
                            t_max_s=t_sep + FAILED_FALL_MAX_S, rtol=o.descent_rtol,
                            name=name)
    if mode is DescentMode.PARACHUTE_NOT_DEPLOYED:
        return [fall(rec.sonde_drag_area_m2, "pack_closed_fall")]
    return [LinesFirstDeployment(kernel, rec, ground, o.close_approach_step_s,
                                 rtol=o.deployment_rtol),
            fall(rec.streamered_drag_area_m2, "streamer_fall")]


def _distance(sonde: Track, motor: Track, t_end: float) -> tuple[np.ndarray, np.ndarray]:
    """The rocket-sonde distance (Figure 9) on the union of both tracks' times."""
    grid = np.unique(np.concatenate([sonde.time_s[sonde.time_s <= t_end],
                                     motor.time_s[motor.time_s <= t_end]]))
    ps = np.column_stack([np.interp(grid, sonde.time_s, sonde.position_enu_m[:, k])
                          for k in range(3)])
    pm = np.column_stack([np.interp(grid, motor.time_s, motor.position_enu_m[:, k])
                          for k in range(3)])
    return grid, np.linalg.norm(ps - pm, axis=1)


def _min_after_opening(dist: np.ndarray) -> float | None:
    """Closest approach after the bodies first separated (None if they only recede)."""
    if dist.size < 3:
        return None
    # skip the initial rise from zero: start at the first local maximum
    rising = np.where(np.diff(dist) < 0)[0]
    if rising.size == 0:
        return None
    i0 = rising[0]
    return float(np.min(dist[i0:]))


# -- the jettisoned stages of a multi-stage vehicle ------------------------------------------

def _with_spent_stages(result: MissionResult, env: Environment, options: MissionOptions,
                       t_start: float) -> MissionResult:
    """``result`` with each jettisoned stage flown from its separation to the ground
    (``sounding_ros.vehicle.stages.SpentStage``: tumbling or under drag devices as a
    point mass, or rigid in 6-DoF), and the ascent's staging warnings."""
    ascent = result.ascent
    fo = options.flight
    ground = env.site.altitude_m if fo.ground_altitude_m is None else fo.ground_altitude_m
    tracks, segments, devices = {}, dict(result.segments), dict(result.devices)
    warnings = list(result.warnings) + list(ascent.warnings)
    for jet in ascent.jettisoned:
        track, segs = _spent_stage(jet, ascent, env, options, ground)
        tracks[jet.name], segments[jet.name] = track, tuple(segs)
        recs = [sg.record for sg in segs if isinstance(sg.record, tuple)]
        if recs:
            devices[jet.name] = recs[-1]
        if not track.landed:
            warnings.append(f"spent stage {jet.name!r} did not reach the ground "
                            f"({segs[-1].status}): no impact point")
    return replace(result, stages=tracks, segments=segments, devices=devices,
                   warnings=tuple(warnings), wall_time_s=time.perf_counter() - t_start)


def _spent_stage(jet, ascent: FlightResult, env: Environment, options: MissionOptions,
                 ground: float) -> tuple[Track, list[Segment]]:
    """One jettisoned stage to the ground."""
    from sounding_ros.vehicle.rocket import MassProperties, Rail

    st, fo = jet.stage, options.flight
    c = dcm_from_quaternions(jet.y[None, 6:10])[0]
    v_enu = c @ jet.y[3:6]
    t_max = fo.t_max_s + jet.time_s
    if st.spent.model == "rigid":
        mp = st.mass
        body = Rocket(name=st.name, length_m=st.aft_end_from_nose_m,
                      diameter_m=st.spent.diameter_m,
                      reference_area_m2=st.spent.reference_area_m2,
                      mass=MassProperties(mp.mass_burnout_kg, mp.mass_burnout_kg,
                                          mp.cm_burnout_from_nose_m,
                                          mp.cm_burnout_from_nose_m,
                                          mp.inertia_burnout_kgm2, mp.inertia_burnout_kgm2),
                      aero=st.spent.aero, rail=Rail(length_m=0.0))
        flight = simulate_from_state(body, InitialState(
            jet.time_s, tuple(jet.y[0:3]), tuple(v_enu), tuple(jet.y[6:10]),
            tuple(jet.y[10:13])), env, options=replace(
                fo, stop="impact", separation_trigger=None, q_crossings_pa=(),
                observables=True,
                t_max_s=t_max, ground_altitude_m=ground))
        return _rigid_track(flight)
    kernel = _kernel(ascent)
    alt = float(core.observe(core.MODEL_6DOF, np.array([jet.time_s]), jet.y[None, :],
                             kernel.tables())[0, core.OBS_ALT])
    start = BodyState(jet.time_s, jet.y[0:3].copy(), v_enu, alt)
    phase: Phase
    if st.spent.devices:
        phase = DeviceDescent(kernel, st.spent.devices, jet.mass_kg, st.spent.drag_area_m2,
                              ground, env.site.altitude_m, t_max_s=t_max,
                              rtol=options.descent_rtol, ref_times=(
                                  ("liftoff", 0.0),
                                  ("burnout", jet.time_s - st.separation.after_burnout_s),
                                  ("separation", jet.time_s), ("handover", jet.time_s)))
    else:
        phase = TumblingFall(kernel, jet.mass_kg, st.spent.drag_area_m2, ground,
                             close_until_s=jet.time_s + 1.0, close_step_s=0.1,
                             t_max_s=t_max, rtol=options.descent_rtol)
    return fly_chain([phase], start, env)


def _rigid_track(flight: FlightResult) -> tuple[Track, list[Segment]]:
    """A rigid body's flight as a track of one segment, "rigid_fall" (all of it: the
    upper stage without recovery is a track from lift-off)."""
    v = flight.velocity_enu_mps
    landed = flight.event("impact") is not None
    end = BodyState(float(flight.time_s[-1]), flight.state[-1, 0:3].copy(), v[-1].copy(),
                    float(flight.altitude_m[-1]))
    seg = Segment("rigid_fall", flight.time_s, flight.state[:, 0:3], v, flight.altitude_m,
                  end, landed, landed, flight.status)
    phase = np.full(flight.time_s.size, "falling", dtype=object)
    if landed:
        phase[-1] = "landed"
    return Track(flight.time_s, flight.state[:, 0:3], v, phase.astype(str),
                 flight.altitude_m), [seg]
