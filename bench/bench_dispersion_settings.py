"""The dispersion's sample settings before and after the non-rolling frame, back to back.

    .venv/bin/python bench/bench_dispersion_settings.py [samples] [repeat]

Flies the same draws (paper rocket, 85 deg, profile A, seed 1, 2 workers) with the old
settings (body-axes ascent at rtol 1e-5, deployment at rtol 1e-9 with 0.01 s steps, the
rail at 0.5 ms) and with today's ``default_options()`` (since 23 Dec: non-rolling ascent
at rtol 1e-5, deployment at rtol 1e-6 with 0.1 s steps, the rail at 1 ms; on 18 Dec the
ascent was at 3e-6 and the deployment at 1e-7), alternating, and prints the wall time of
each run. Not part of CI; ``bench/bench_sample_accuracy.py`` measures what the settings
cost in accuracy.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
from sounding_ros.env.environment import Environment  # noqa: E402
from sounding_ros.env.site import LaunchSite  # noqa: E402
from sounding_ros.io.winds import load_wind  # noqa: E402
from sounding_ros.planning.dispersion import run_dispersion  # noqa: E402
from sounding_ros.planning.dispersion.runner import default_options  # noqa: E402
from sounding_ros.sim.ascent import FlightOptions  # noqa: E402
from sounding_ros.sim.mission import MissionOptions  # noqa: E402
from sounding_ros.vehicle.rocket import load_rocket  # noqa: E402

OLD = MissionOptions(
    flight=FlightOptions(rtol=1e-5, atol_position_m=1e-2, atol_velocity_mps=1e-4,
                         atol_quaternion=1e-6, atol_rate_radps=1e-5, observables=False,
                         nonrolling=False),
    close_approach_window_s=0.0, descent_model="point_mass")


def main() -> int:
    samples = int(sys.argv[1]) if len(sys.argv) > 1 else 1000
    repeat = int(sys.argv[2]) if len(sys.argv) > 2 else 2
    rocket = load_rocket("paper")
    env = Environment(site=LaunchSite.default(), wind=load_wind("profile_a"))
    new = default_options()
    run_dispersion(rocket, env, elevation_deg=85.0, samples=8, seed=1, workers=2,
                   options=new)            # the pool and the kernels, warm
    for _ in range(repeat):
        for name, options in (("old settings", OLD), ("default_options()", new)):
            t0 = time.perf_counter()
            res = run_dispersion(rocket, env, elevation_deg=85.0, samples=samples, seed=1,
                                 workers=2, options=options)
            wall = time.perf_counter() - t0
            print(f"{name:<18} {samples} samples in {wall:.1f} s "
                  f"({samples / wall:.1f} samples/s, {res.failed} failed)", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
