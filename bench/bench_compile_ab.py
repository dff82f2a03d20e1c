"""The kernels' compile time of this tree against an older revision's, back to back.

    .venv/bin/python bench/bench_compile_ab.py REV [--rounds 2]

Issue 26 asks that the kernel package's split leave the set-up's compile time no longer.
Each round runs, in turn for the older revision (a ``git worktree`` of REV in a
temporary folder) and for this tree, the set-up's warm-up (``sounding_ros.app.warmup``:
every kernel) in a fresh process against an empty numba cache, then a mission in a new
process on that cache. The process runs with ``python -S`` and the tree first on
``PYTHONPATH``, so the editable install's finder does not put this tree in REV's place.
Timed in the child's CPU time (user + system, ``RUSAGE_CHILDREN``; the machine is shared:
its wall time moves with the load, its CPU time far less) and wall time. Prints a
Markdown table, the ratio new/old of each round and the machine.
"""

from __future__ import annotations

import argparse
import os
import platform
import resource
import site
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
WARMUP = "from sounding_ros.app.warmup import main; main()"
MISSION = """
from sounding_ros.sim.mission import simulate_mission
from sounding_ros.vehicle.rocket import load_rocket
from sounding_ros.io.winds import load_environment
from sounding_ros.env.site import LaunchSite
simulate_mission(load_rocket("paper"), load_environment("profile_a", LaunchSite.default()))
"""


def _run(tree: Path, code: str, cache: str) -> tuple[float, float]:
    """(CPU s, wall s) of ``code`` in a fresh process importing ``tree``."""
    paths = [str(tree)] + site.getsitepackages()
    env = dict(os.environ, NUMBA_CACHE_DIR=cache, PYTHONPATH=os.pathsep.join(paths))
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-S", "-c",
                    "import sounding_ros, sys; assert sounding_ros.__file__.startswith("
                    f"{str(tree)!r}), sounding_ros.__file__\n" + code],
                   check=True, env=env, stdout=subprocess.DEVNULL,
                   cwd=cache)      # not a tree's folder: -c puts the cwd first on sys.path
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return (after.ru_utime - before.ru_utime + after.ru_stime - before.ru_stime, wall)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("rev", help="the older revision (e.g. the commit before the split)")
    ap.add_argument("--rounds", type=int, default=2)
    args = ap.parse_args()
    if args.rounds < 1:
        ap.error(f"--rounds {args.rounds}: at least 1")
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        old = Path(tmp) / "old"
        subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "-f", "--detach",
                        str(old), args.rev], check=True, capture_output=True)
        try:
            for k in range(args.rounds):
                for label, tree in (("old", old), ("new", ROOT)):
                    with tempfile.TemporaryDirectory() as cache:
                        w = _run(tree, WARMUP, cache)
                        m = _run(tree, MISSION, cache)
                    rows.append((k + 1, label, w, m))
                    print(f"round {k + 1} {label}: warm-up {w[0]:.1f} s CPU "
                          f"({w[1]:.1f} s wall), mission {m[0]:.1f} s CPU", flush=True)
        finally:
            subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force",
                            str(old)], check=False, capture_output=True)
    print("\n| round | tree | warm-up, CPU s | warm-up, wall s | mission on its cache, "
          "CPU s |\n|---|---|---:|---:|---:|")
    for k, label, w, m in rows:
        tree = args.rev if label == "old" else "this tree"
        print(f"| {k} | {tree} | {w[0]:.1f} | {w[1]:.1f} | {m[0]:.1f} |")
    for k in range(1, args.rounds + 1):
        o, n = (next(r for r in rows if r[0] == k and r[1] == x) for x in ("old", "new"))
        print(f"round {k}: new/old warm-up CPU {n[2][0] / o[2][0]:.3f}, mission CPU "
              f"{n[3][0] / o[3][0]:.3f}")
    print(f"\n{platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
          f"Python {platform.python_version()}, load {os.getloadavg()[0]:.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
