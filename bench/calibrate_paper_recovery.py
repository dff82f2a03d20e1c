"""Table 1's deployment figures against the paper rocket's recovery values, and what a
fit of the deployment to them would give (docs/paper_rocket.md says which was kept).

The paper gives no parachute data. Table 1 gives, for separation at q = 20, 10, 5 Pa and
at apogee, the time, the deployment duration (separation to line stretch: 2.4619,
3.4341, 5.1208, 14.8537 s) and the minimum rocket-sonde distance (0.7472, 2.6960,
7.9060 m; at apogee it only grows). The lines-first deployment (eqs 9-11) draws the
cord out at a rate set mostly by the separation's relative velocity and the length to
line stretch. This prints Table 1's figures for config/rockets/paper.yaml as it is, then
fits those two values (``separation.relative_velocity_mps``, ``parachute.line_length_m``)
to the four durations by least squares on their relative residuals and prints the same
for the fitted values. Run on 18 Dec 2026: the fit (8.63 m/s, 7.65 m) takes the
durations' RMS residual from 2.8 % to 2.0 % but moves the three minimum distances from
-2..-19 % to -21..-35 % of the paper's: the two values cannot follow the durations'
pattern (+2, +5, +1, -1 %), so paper.yaml keeps the assumed 10 m/s and 8 m, and every
Table 1 deployment figure is a prediction of assumed values.

    .venv/bin/python bench/calibrate_paper_recovery.py            # both (~1 min)
    .venv/bin/python bench/calibrate_paper_recovery.py --check    # paper.yaml only
"""

from __future__ import annotations

import argparse
import dataclasses
import sys

import numpy as np
from scipy.optimize import least_squares

from sounding_ros.env.environment import Environment
from sounding_ros.env.site import LaunchSite
from sounding_ros.sim.mission import MissionOptions, simulate_mission
from sounding_ros.vehicle.recovery_system import Separation
from sounding_ros.vehicle.rocket import load_rocket

CONDITIONS = (("dynamic_pressure", 20.0), ("dynamic_pressure", 10.0),
              ("dynamic_pressure", 5.0), ("apogee", 0.0))
DURATIONS_S = np.array([2.4619, 3.4341, 5.1208, 14.8537])      # Table 1
MIN_DISTANCES_M = np.array([0.7472, 2.6960, 7.9060])           # Table 1 (q cases)
SITE = LaunchSite(latitude_deg=40.0, longitude_deg=100.0, altitude_m=1000.0)
ENV = Environment(site=SITE)                                    # US 1976, calm, WGS-84


def with_values(base, relative_velocity_mps: float, line_length_m: float):
    rec = base.recovery
    rec = dataclasses.replace(
        rec, separation=dataclasses.replace(rec.separation,
                                            relative_velocity_mps=relative_velocity_mps),
        parachute=dataclasses.replace(rec.parachute, line_length_m=line_length_m))
    return dataclasses.replace(base, recovery=rec)


def fly(rocket) -> tuple[np.ndarray, np.ndarray]:
    """(durations (4,), minimum distances (3,)) of Table 1's four conditions."""
    dur, dist = [], []
    v_rel = rocket.recovery.separation.relative_velocity_mps
    for key in CONDITIONS:
        s = simulate_mission(rocket, ENV, options=MissionOptions(
            separation=Separation(*key, relative_velocity_mps=v_rel))).summary()
        dur.append(s["deployment"]["duration_s"] or np.nan)
        if key[0] != "apogee":
            dist.append(s["deployment"]["min_distance_m"] or np.nan)
    return np.array(dur), np.array(dist)


def residuals(x, base) -> np.ndarray:
    dur, _ = fly(with_values(base, *x))
    r = dur / DURATIONS_S - 1.0
    return np.where(np.isfinite(r), r, 10.0)


def report(rocket, label: str) -> None:
    dur, dist = fly(rocket)
    rec = rocket.recovery
    print(f"{label}: relative velocity {rec.separation.relative_velocity_mps:.3f} m/s, "
          f"line length {rec.parachute.line_length_m:.3f} m")
    for (kind, value), d, p in zip(CONDITIONS, dur, DURATIONS_S):
        print(f"  {kind} {value:g}: deployment {d:.4f} s (paper {p:.4f} s, "
              f"{100 * (d / p - 1):+.1f} %)  [Table 1 duration]")
    for (kind, value), d, p in zip(CONDITIONS, dist, MIN_DISTANCES_M):
        print(f"  {kind} {value:g}: minimum distance {d:.4f} m (paper {p:.4f} m, "
              f"{100 * (d / p - 1):+.1f} %)  [Table 1 distance]")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--check", action="store_true", help="only the residuals of paper.yaml")
    args = ap.parse_args()
    base = load_rocket("paper")
    report(base, "paper.yaml")
    if args.check:
        return 0
    rec = base.recovery
    x0 = [rec.separation.relative_velocity_mps, rec.parachute.line_length_m]
    fit = least_squares(residuals, x0, args=(base,), diff_step=1e-3,
                        bounds=([2.0, 3.0], [30.0, 20.0]))
    report(with_values(base, *fit.x), "fitted")
    rms = [float(np.sqrt(np.mean((fly(r)[0] / DURATIONS_S - 1.0) ** 2)))
           for r in (base, with_values(base, *fit.x))]
    print(f"duration RMS residual: paper.yaml {100 * rms[0]:.1f} %, fitted "
          f"{100 * rms[1]:.1f} % (relative velocity {fit.x[0]:.2f} m/s, line length "
          f"{fit.x[1]:.2f} m)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
