"""RocketPy's Calisto without parachutes, in the peer wind, to impact: the truth of
``bench_tracking_accuracy.py`` (runs in the PEER venv).

    build/peer-venv/bin/python bench/peer_calisto_truth.py \
        [--output build/bench/peer_calisto_truth.json] [--rate-hz 10] [--as-released]

RocketPy 1.13's Calisto example (``rocketpy_models.calisto()``: no parachutes), launched
at 85 deg towards north from its Spaceport America site, in the matched environment
(standard atmosphere, constant g, no Earth rotation, exact speed of sound;
``rocketpy_models.environment``) and the veering wind of the recovery peer check
(``peer_recovery_rocketpy.WIND``: east and north against height above sea level, linear
between the points, held above the last), flown ballistically to the ground. By default
RocketPy with the sign of its CM offset corrected (issue #1186, PR #1196 applied in
memory: ``rocketpy_models.correct_issue_1186``); ``--as-released`` flies it as released.

Writes its trajectory sampled every 1/rate s from t = 0 (RocketPy's ignition, which is
also the time origin of ours and of the tracker) to the impact: time, east, north (m
from the launcher, RocketPy's x and y), altitude above sea level (its z), the velocity
east/north/up (m/s; the matched Earth does not turn, so these are Earth-relative), and
the impact (time, east, north; at the site's elevation), the burnout and apogee.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
import warnings
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import peer_recovery_rocketpy as pr  # noqa: E402
import rocketpy_models as rm  # noqa: E402

DEFAULT_OUT = rm.ROOT / "build" / "bench" / "peer_calisto_truth.json"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--output", type=Path, default=DEFAULT_OUT)
    ap.add_argument("--rate-hz", type=float, default=10.0)
    ap.add_argument("--as-released", action="store_true",
                    help="RocketPy as released (default: issue #1186 corrected)")
    args = ap.parse_args()
    rm.data_dir()
    warnings.simplefilter("ignore")
    from rocketpy import Flight

    env = pr.environment(wind=True)
    rocket = rm.calisto()                       # the example without its parachutes
    if not args.as_released:
        rocket = rm.correct_issue_1186(rocket)
    t0 = time.perf_counter()
    f = Flight(rocket=rocket, environment=env, rail_length=rm.CALISTO_RAIL_M,
               inclination=pr.ELEVATION_DEG, heading=pr.AZIMUTH_DEG, max_time=3600)
    wall = time.perf_counter() - t0
    t_end = float(f.t_final)
    t = np.arange(0.0, t_end, 1.0 / args.rate_hz)
    out = {
        "rocketpy_version": rm.rocketpy_version(), "numpy": np.__version__,
        "variant": "as released" if args.as_released else "issue #1186 corrected",
        "site": rm.CALISTO_SITE, "rail_length_m": rm.CALISTO_RAIL_M,
        "elevation_deg": pr.ELEVATION_DEG, "azimuth_deg": pr.AZIMUTH_DEG,
        "wind_profile": [list(w) for w in pr.WIND], "rate_hz": args.rate_hz,
        "burnout_time_s": float(rocket.motor.burn_out_time),
        "apogee_time_s": float(f.apogee_time), "apogee_altitude_m": float(f.apogee),
        "impact_time_s": t_end, "impact_east_m": float(f.x_impact),
        "impact_north_m": float(f.y_impact),
        "impact_velocity_mps": float(f.impact_velocity),
        "flight_wall_s": wall,
        "time_s": t.tolist(),
        "east_m": [float(f.x(ti)) for ti in t],
        "north_m": [float(f.y(ti)) for ti in t],
        "altitude_m": [float(f.z(ti)) for ti in t],
        "east_mps": [float(f.vx(ti)) for ti in t],
        "north_mps": [float(f.vy(ti)) for ti in t],
        "up_mps": [float(f.vz(ti)) for ti in t],
    }
    args.output.parent.mkdir(parents=True, exist_ok=True)
    args.output.write_text(json.dumps(out))
    print(f"[peer] calisto without parachutes, wind, {out['variant']}: apogee "
          f"{out['apogee_altitude_m']:.0f} m at {out['apogee_time_s']:.1f} s, impact "
          f"{t_end:.2f} s at ({out['impact_east_m']:.1f}, {out['impact_north_m']:.1f}) m; "
          f"{len(t)} samples; wrote {args.output}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
