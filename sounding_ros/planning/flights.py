"""The flights a run shows: the compensated mission and its two references.

A run folder (``sounding_ros.report``) draws the mission flown at the launcher's
(compensated) setting, the trajectory of the no-wind setting in the same wind (what
would have happened uncompensated) and the no-wind setting in calm air. They are flown
here, once, and handed to the report as results: the report never simulates.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

from sounding_ros.env.environment import Environment
from sounding_ros.sim.ascent import FlightResult, simulate
from sounding_ros.sim.mission import MissionOptions, MissionResult, simulate_mission
from sounding_ros.vehicle.rocket import Rocket

__all__ = ["RunFlights", "fly_run"]


@dataclass(frozen=True)
class RunFlights:
    """The mission at the setting, the uncompensated and the calm no-wind ascents (to
    apogee, with the target q among their crossings), and the setting they were flown
    at."""

    mission: MissionResult
    uncompensated: FlightResult
    calm: FlightResult
    elevation_deg: float
    azimuth_deg: float
    nominal_elevation_deg: float
    nominal_azimuth_deg: float
    target_q_pa: float


def fly_run(rocket: Rocket, env: Environment, *, elevation_deg: float,
            azimuth_deg: float, nominal_elevation_deg: float, nominal_azimuth_deg: float,
            target_q_pa: float = 10.0, options: MissionOptions | None = None) -> RunFlights:
    """Fly the run's three flights in ``env`` (the calm one with its wind removed)."""
    opts = options or MissionOptions()
    mission = simulate_mission(rocket, env, elevation_deg=elevation_deg,
                               azimuth_deg=azimuth_deg, options=opts)
    qs = tuple(sorted(set(opts.flight.q_crossings_pa) | {target_q_pa}, reverse=True))
    fopts = dataclasses.replace(opts.flight, stop="apogee", separation_trigger=None,
                                separation_value=math.nan, q_crossings_pa=qs)
    unc = simulate(rocket, env, elevation_deg=nominal_elevation_deg,
                   azimuth_deg=nominal_azimuth_deg, options=fopts)
    calm = simulate(rocket, env.with_wind(None), elevation_deg=nominal_elevation_deg,
                    azimuth_deg=nominal_azimuth_deg, options=fopts)
    return RunFlights(mission, unc, calm, float(elevation_deg), float(azimuth_deg),
                      float(nominal_elevation_deg), float(nominal_azimuth_deg),
                      float(target_q_pa))

