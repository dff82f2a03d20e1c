"""Compile every compiled kernel once, so that the first command after set-up starts at
once (numba keeps what it compiles in ``__pycache__`` beside the modules).

``python -m sounding_ros.app.warmup`` (the set-up runs it as its last step) flies what
the commands and nodes fly: the ascent to apogee and to a separation trigger, the whole
mission with both descent models on both Earths, a compensation evaluation and one
dispersion sample, for the paper's rocket and Calisto. Each line says what it compiled
and how long it took.
"""

from __future__ import annotations

import sys
import time


def main() -> int:
    from sounding_ros.env.environment import Environment
    from sounding_ros.env.site import LaunchSite
    from sounding_ros.io.winds import load_wind
    from sounding_ros.planning.compensation import CompensationSettings, LocalEvaluator
    from sounding_ros.planning.dispersion import run_dispersion
    from sounding_ros.sim.ascent import FlightOptions, simulate
    from sounding_ros.sim.mission import MissionOptions, simulate_mission
    from sounding_ros.vehicle.rocket import load_rocket

    t_all = time.perf_counter()
    paper, calisto = load_rocket("paper"), load_rocket("calisto")
    site = LaunchSite.default()
    windy = Environment(site=site).with_wind(load_wind("profile_a"))

    def step(what: str, fn) -> None:
        t0 = time.perf_counter()
        fn()
        print(f"[warmup] {what}: {time.perf_counter() - t0:.1f} s", flush=True)

    for earth in ("wgs84", "flat"):
        env = windy.with_earth(earth)
        step(f"ascent to apogee ({earth})",
             lambda env=env: simulate(paper, env, options=FlightOptions(stop="apogee")))
        step(f"ascent to a separation trigger ({earth})", lambda env=env: simulate(
            paper, env, options=FlightOptions(stop="apogee",
                                              separation_trigger="dynamic_pressure",
                                              separation_value=10.0)))
        for model in ("point_mass", "two_body"):
            step(f"mission, {model} descent ({earth})", lambda env=env, model=model:
                 simulate_mission(paper, env, options=MissionOptions(descent_model=model)))
    step("Calisto to impact", lambda: simulate(calisto, Environment(site=site),
                                               options=FlightOptions(stop="impact")))
    step("compensation evaluation", lambda: LocalEvaluator(
        paper, CompensationSettings()).at_target_q(85.0, 0.0, windy))
    step("one dispersion sample", lambda: run_dispersion(paper, windy, samples=1,
                                                         workers=1))
    print(f"[warmup] every kernel compiled in {time.perf_counter() - t_all:.1f} s",
          flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
