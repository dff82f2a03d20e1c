"""The tracker's IIP against NESC check-case 9's six reference simulators (issue 28).

    .venv/bin/python bench/bench_tracking_nesc.py [--seeds 5] [--settle-s 2] [--json F]

Each reference's trajectory (test/data/nesc/case09_cannonball_eastward: the cannonball
shot eastward along the Equator, rotating WGS-84 with J2, US 1976, no wind) becomes a
fixes file with seeded noise of 5 m and 0.1 m/s per axis at 10 Hz
(test/nesc_tracking.py, which test/test_tracking_nesc.py uses too), goes through
``read_fixes``, ``track`` and ``iip_series`` with config/nesc/sphere_drag.yaml, and
each IIP from ``--settle-s`` on is scored against the reference's own crossing of the
impact surface (3,100 m, where the references end): its miss by the WGS-84 geodesic
(pyproj) as a share of the true range, and whether the 3-sigma ellipse (d^2 <= 9) holds
it; every second from ``--settle-s``, the IIP's fall from the filter's state flown to
30 s against the reference's last point (the look-ahead through the drag of Mach
1.27-0.59 that the IIPs near apogee see little of). Beside them, the IIP with drag of
the reference's own state every 2 s (no filter: the model's floor), and the spread of
the six references' crossings (the truth's own).
"""

from __future__ import annotations

import argparse
import json
import math
import platform
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "test"))
from nesc_tracking import (  # noqa: E402
    SIMS,
    SURFACE_M,
    VEHICLE,
    ellipse_cov,
    environment,
    miss_en_m,
    reference,
    true_range_m,
    write_fixes,
)

from sounding_ros.tracking.filter import iip_series, track  # noqa: E402
from sounding_ros.tracking.fixes import read_fixes  # noqa: E402
from sounding_ros.tracking.iip import TrackState, drag_fall, drag_iip  # noqa: E402
from sounding_ros.vehicle.rocket import load_rocket  # noqa: E402


def floor(ref, env, rocket) -> list[float]:
    """The IIP with drag of the reference's own states (every 2 s): the model's miss."""
    from sounding_ros.env.earth import geodetic_to_enu
    out = []
    for k in range(0, len(ref.time_s) - 5, 20):
        e, n, u = geodetic_to_enu(env.site_frame(), ref.latitude_deg[k],
                                  ref.longitude_deg[k], ref.altitude_m[k])
        # the velocity from the ball's local axes into the site's (both ENU on the
        # Equator near longitude 0: the rotation is the longitude's, under 0.07 deg)
        lo = math.radians(ref.longitude_deg[k])
        ve, vn, vu = ref.velocity_enu_mps[k]
        v_site = (ve * math.cos(lo) + vu * math.sin(lo), vn,
                  -ve * math.sin(lo) + vu * math.cos(lo))
        st = TrackState(float(ref.time_s[k]), (float(e), float(n), float(u)),
                        tuple(float(x) for x in v_site))
        p = drag_iip(rocket, st, env, ground_altitude_m=SURFACE_M)
        out.append(float(np.hypot(*miss_en_m(p.latitude_deg, p.longitude_deg, ref)))
                   / true_range_m(ref) if p.ok else math.nan)
    return out


def lookahead(res, ref, env, rocket, settle_s: float) -> list[float]:
    """Every second from ``settle_s``: the IIP's fall from the filter's state flown to
    the reference's last time (30 s), its miss of the reference's last point (3-D) as a
    share of that point's range from the launcher."""
    from pyproj import Geod
    geod = Geod(ellps="WGS84")
    t_end = float(ref.time_s[-1])
    end_range = float(geod.inv(0.0, 0.0, ref.longitude_deg[-1], ref.latitude_deg[-1])[2])
    out = []
    for est in res.estimates:
        t = est.state.time_s
        if t < settle_s or abs(t - round(t)) > 1e-6 or t_end - t < 1.0:
            continue
        _, fall = drag_fall(rocket, est.state, env, max_fall_s=t_end - t)
        lat, lon, h = env.enu_to_latlon(*fall.state[-1, 0:3])
        d = float(geod.inv(float(lon), float(lat), ref.longitude_deg[-1],
                           ref.latitude_deg[-1])[2])
        out.append(math.hypot(d, float(h) - ref.altitude_m[-1]) / end_range)
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=5, help="noise seeds per reference")
    ap.add_argument("--settle-s", type=float, default=2.0,
                    help="the IIPs scored start this long after the first fix, s")
    ap.add_argument("--json", type=Path, help="write the figures to this file too")
    a = ap.parse_args(argv)
    if a.seeds < 1:
        ap.error("--seeds must be at least 1")
    env, rocket = environment(), load_rocket(VEHICLE)
    refs = [reference(s) for s in SIMS]
    lat = np.array([r.impact_latitude_deg for r in refs])
    lon = np.array([r.impact_longitude_deg for r in refs])
    spread = max(float(np.hypot(*miss_en_m(lat[i], lon[i], refs[j])))
                 for i in range(6) for j in range(6))
    print(f"NESC case 9: six references cross {SURFACE_M:g} m within {spread:.2f} m of "
          f"each other; true range {true_range_m(refs[0]):.1f} m; Python "
          f"{platform.python_version()}, numpy {np.__version__}")
    print("| reference | seed | IIPs | median miss | max miss | 3-sigma holds | model "
          "floor (max) | fall to 30 s (max) |\n|---|---|---|---|---|---|---|---|")
    out, t0 = [], time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        for ref in refs:
            fl = floor(ref, env, rocket)
            for seed in range(1, a.seeds + 1):
                res = track(rocket, env, read_fixes(write_fixes(
                    ref, Path(tmp) / "fixes.csv", seed)))
                # the IIPs of the states above the surface (one under it is refused:
                # the ball rises through 3,100 m at 18.5 s and tops out at 3,260 m)
                rows = [r for r in iip_series(rocket, env, res, ground_altitude_m=SURFACE_M)
                        if r.time_s >= a.settle_s and r.drag.status.value != "below_surface"]
                sh, inside = [], 0
                for r in rows:
                    d = miss_en_m(r.drag.latitude_deg, r.drag.longitude_deg, ref)
                    sh.append(float(np.hypot(*d)) / true_range_m(ref))
                    c = ellipse_cov(r.sigma_major_m, r.sigma_minor_m, r.major_azimuth_deg)
                    inside += float(d @ np.linalg.solve(c, d)) <= 9.0
                ahead = lookahead(res, ref, env, rocket, a.settle_s)
                row = {"sim": ref.sim, "seed": seed, "iips": len(rows),
                       "lookahead_max_share": max(ahead),
                       "median_share": float(np.median(sh)), "max_share": float(max(sh)),
                       "contained": inside / len(rows), "floor_max_share": float(
                           np.nanmax(fl)), "rejected": len(res.rejected),
                       "reinitialisations": len(res.reinitialisations)}
                out.append(row)
                print(f"| {ref.sim} | {seed} | {len(rows)} | "
                      f"{100 * row['median_share']:.3f} % | {100 * row['max_share']:.3f} % |"
                      f" {100 * row['contained']:.1f} % | "
                      f"{100 * row['floor_max_share']:.4f} % | "
                      f"{100 * row['lookahead_max_share']:.3f} % |", flush=True)
    worst = max(r["max_share"] for r in out)
    ahead = max(r["lookahead_max_share"] for r in out)
    least = min(r["contained"] for r in out)
    print(f"\nall {len(out)} runs: worst IIP {100 * worst:.3f} % of range (EWR 127-1: 1 %; "
          f"the aim 0.5 %); least containment {100 * least:.1f} % (>= 95 %); "
          f"the fall to 30 s {100 * ahead:.3f} % at most; {time.perf_counter() - t0:.0f} s")
    if a.json:
        a.json.write_text(json.dumps({"runs": out, "reference_spread_m": spread}, indent=1))
    return 0 if worst <= 0.01 and least >= 0.95 and ahead <= 0.01 else 1


if __name__ == "__main__":
    sys.exit(main())
