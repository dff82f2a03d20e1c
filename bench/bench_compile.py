"""What the compiled kernels cost to compile, by what a process flies.

    .venv/bin/python bench/bench_compile.py

Each row runs in a fresh process against an empty numba cache (a temporary
``NUMBA_CACHE_DIR``, so the project's own cache is left alone): an ascent only (what
the compensator's evaluations fly: the rigid body), then the whole mission in the same
cache (what the ascent did not compile: the point masses' phases), then the whole
set-up warm-up (``sounding_ros.app.warmup``) in another empty cache. The last row loads
that cache in a new process and flies a mission (what every command after the set-up
pays). Prints a Markdown table and the machine.
"""

from __future__ import annotations

import os
import platform
import subprocess
import sys
import tempfile
import time

ASCENT = """
from sounding_ros.sim.ascent import FlightOptions, simulate
from sounding_ros.vehicle.rocket import load_rocket
from sounding_ros.io.winds import load_environment
from sounding_ros.env.site import LaunchSite
simulate(load_rocket("paper"), load_environment("profile_a", LaunchSite.default()),
         options=FlightOptions(stop="apogee"))
"""

MISSION = """
from sounding_ros.sim.mission import simulate_mission
from sounding_ros.vehicle.rocket import load_rocket
from sounding_ros.io.winds import load_environment
from sounding_ros.env.site import LaunchSite
simulate_mission(load_rocket("paper"), load_environment("profile_a", LaunchSite.default()))
"""


def _run(code: str, cache: str) -> float:
    env = dict(os.environ, NUMBA_CACHE_DIR=cache)
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-c", code], check=True, env=env)
    return time.perf_counter() - t0


def main() -> int:
    rows = []
    with tempfile.TemporaryDirectory() as a:
        rows.append(("ascent to apogee, empty cache (compiles the rigid body and the "
                     "integrator)", _run(ASCENT, a)))
        rows.append(("the whole mission after it (compiles what the ascent did not)",
                     _run(MISSION, a)))
    with tempfile.TemporaryDirectory() as b:
        rows.append(("the set-up's warm-up, empty cache (every kernel)",
                     _run("from sounding_ros.app.warmup import main; main()", b)))
        rows.append(("a mission in a new process, warm cache (import, cache load, "
                     "flight)", _run(MISSION, b)))
    print("| process | wall time, s |\n|---|---:|")
    for what, t in rows:
        print(f"| {what} | {t:.1f} |")
    print(f"\n{platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
          f"Python {platform.python_version()}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
