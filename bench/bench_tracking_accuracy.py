"""The tracker's IIP against an independent truth: RocketPy's Calisto without parachutes.

    .venv/bin/python bench/bench_tracking_accuracy.py [--seed 1] [--settle-s 2]
        [--spread-every-s 2] [--as-released] [--truth FILE.json] [--output DIR]

Issue 28's accuracy figure (bench/README.md):

1. ``bench/peer_calisto_truth.py`` (RocketPy 1.13, the peer venv, by subprocess) flies
   RocketPy's Calisto with its parachutes removed, at 85 deg towards north from its site,
   in the matched environment (flat Earth: constant g, no rotation; standard atmosphere)
   and the veering wind of the recovery peer check (``peer_recovery_rocketpy.WIND``), to
   the ground; RocketPy with its issue #1186 corrected unless ``--as-released``. Its
   trajectory at 10 Hz and its impact point go to ``DIR/peer_calisto_truth.json``.
2. The trajectory becomes GNSS fixes from t = 0 to the impact at 10 Hz: seeded Gaussian
   noise of 5 m per axis (east/north/up, then latitude, longitude and height by the
   Environment's own conversion) and 0.1 m/s per axis of the local east/north/up
   velocity; ``DIR/fixes.csv`` in the columns of docs/tracking.md section 6, with the
   sigmas given.
3. ``tracking.filter.track`` and ``iip_series`` with ``config/rockets/calisto.yaml``
   (recovery removed) in the same air: ``Environment(site, earth="flat", wind=the same
   points, above_top=hold)``, as ``peer_recovery_compare.py`` builds it.
4. From burnout + ``--settle-s`` to the impact: each IIP's miss from RocketPy's impact as
   a share of the true impact's range from the launcher (max, median, 95th percentile),
   the share of fixes whose 3-sigma ellipse (``iip_series``: J P J^T, the vacuum
   Jacobian) holds the true impact (squared Mahalanobis distance d^2 <= 9 in the
   ellipse's own axes), the same for the vacuum IIP; every ``--spread-every-s`` s the
   ellipse with the fall model's spread added (``fall_spread``: 16 seeded draws of the
   uncertainty model's fall inputs and wind), and the drag IIP of RocketPy's own state
   at that time (the model's floor: what a perfect filter would give).

Prints a Markdown table and the machine, writes ``DIR/tracking_accuracy.json``.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import os
import statistics
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "bench"))
from peer_compare import machine  # noqa: E402
from peer_recovery_compare import environment as peer_environment  # noqa: E402

from sounding_ros.tracking.fall_spread import fall_spread  # noqa: E402
from sounding_ros.tracking.filter import iip_series, track  # noqa: E402
from sounding_ros.tracking.fixes import read_fixes  # noqa: E402
from sounding_ros.tracking.iip import TrackState, drag_iip  # noqa: E402
from sounding_ros.vehicle.rocket import load_rocket  # noqa: E402

CALISTO_YAML = ROOT / "config" / "rockets" / "calisto.yaml"
PEER_PY = Path(os.environ.get("PEER_VENV", ROOT / "build" / "peer-venv")) / "bin" / "python"
DEFAULT_OUT = ROOT / "build" / "bench" / "tracking_accuracy"
SIGMA_POS_M = 5.0
SIGMA_VEL_MPS = 0.1
RATE_HZ = 10.0
D2_3SIGMA = 9.0
COLUMNS = ("time_s", "latitude_deg", "longitude_deg", "altitude_m", "east_mps",
           "north_mps", "up_mps", "sigma_position_m", "sigma_velocity_mps")


def run_peer(out: Path, as_released: bool) -> dict:
    if not PEER_PY.is_file():
        sys.exit(f"error: {PEER_PY} is missing: bash bench/setup_peer.sh first")
    cmd = [str(PEER_PY), str(ROOT / "bench" / "peer_calisto_truth.py"), "--output",
           str(out), "--rate-hz", str(RATE_HZ)] + (["--as-released"] if as_released else [])
    subprocess.run(cmd, check=True)
    return json.loads(out.read_text())


def write_fixes(truth: dict, env, seed: int, path: Path) -> int:
    """The truth as noisy fixes (seeded); the number of rows."""
    rng = np.random.default_rng(seed)
    t = np.asarray(truth["time_s"])
    site_h = float(env.site.altitude_m)
    # RocketPy's z is above sea level; on the flat Earth the site frame's up is from the
    # site, so up = z - site height (the site frame's tangent plane: env.enu_to_latlon)
    enu = np.column_stack([truth["east_m"], truth["north_m"],
                           np.asarray(truth["altitude_m"]) - site_h])
    vel = np.column_stack([truth["east_mps"], truth["north_mps"], truth["up_mps"]])
    enu_n = enu + rng.normal(0.0, SIGMA_POS_M, enu.shape)
    vel_n = vel + rng.normal(0.0, SIGMA_VEL_MPS, vel.shape)
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(COLUMNS)
        for i in range(t.size):
            lat, lon, h = (float(c) for c in env.enu_to_latlon(*enu_n[i]))
            w.writerow([f"{t[i]:.3f}", f"{lat:.9f}", f"{lon:.9f}", f"{h:.3f}",
                        *(f"{c:.4f}" for c in vel_n[i]), SIGMA_POS_M, SIGMA_VEL_MPS])
    return int(t.size)


def ellipse_cov(major: float, minor: float, az_deg: float) -> np.ndarray:
    """The 2x2 east/north covariance of a 1-sigma ellipse (azimuth from north)."""
    a = math.radians(az_deg)
    u = np.array([math.sin(a), math.cos(a)])
    v = np.array([math.cos(a), -math.sin(a)])
    return major ** 2 * np.outer(u, u) + minor ** 2 * np.outer(v, v)


def d2(miss: np.ndarray, cov: np.ndarray) -> float:
    try:
        return float(miss @ np.linalg.solve(cov, miss))
    except np.linalg.LinAlgError:
        return math.inf


def stats(values: list[float]) -> dict:
    a = np.asarray(values, float)
    return {"max": float(a.max()), "median": float(np.median(a)),
            "p95": float(np.percentile(a, 95)), "n": int(a.size)}


def truth_state(truth: dict, env, t: float) -> TrackState:
    ts = np.asarray(truth["time_s"])
    i = int(np.argmin(np.abs(ts - t)))
    site_h = float(env.site.altitude_m)
    x = np.array([truth["east_m"][i], truth["north_m"][i], truth["altitude_m"][i] - site_h,
                  truth["east_mps"][i], truth["north_mps"][i], truth["up_mps"][i]])
    return TrackState.from_vector(float(ts[i]), x)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=1, help="the fixes' noise seed")
    ap.add_argument("--settle-s", type=float, default=2.0,
                    help="the filter's settling time after burnout (s)")
    ap.add_argument("--spread-every-s", type=float, default=2.0,
                    help="the fall spread every this many seconds of flight (0: none)")
    ap.add_argument("--as-released", action="store_true",
                    help="RocketPy as released (default: its issue #1186 corrected)")
    ap.add_argument("--truth", type=Path, default=None,
                    help="reuse a truth JSON written by peer_calisto_truth.py")
    ap.add_argument("--output", type=Path, default=DEFAULT_OUT)
    args = ap.parse_args()
    args.output.mkdir(parents=True, exist_ok=True)
    t_start = time.perf_counter()

    truth = (json.loads(args.truth.read_text()) if args.truth is not None
             else run_peer(args.output / "peer_calisto_truth.json", args.as_released))
    env = peer_environment(truth, wind=True)
    rocket = replace(load_rocket(CALISTO_YAML), recovery=None)
    true_en = np.array([truth["impact_east_m"], truth["impact_north_m"]])
    true_range = float(np.hypot(*true_en))
    fixes_csv = args.output / "fixes.csv"
    n_fixes = write_fixes(truth, env, args.seed, fixes_csv)
    fixes = read_fixes(fixes_csv)

    t0 = time.perf_counter()
    result = track(rocket, env, fixes)
    t_track = time.perf_counter() - t0
    t0 = time.perf_counter()
    rows = iip_series(rocket, env, result)
    t_iip = time.perf_counter() - t0

    burnout = float(rocket.burn_time_s)
    t_from = burnout + args.settle_s
    by_time = {e.state.time_s: e for e in result.estimates}
    miss_pct, vac_pct, d2s, vac_d2s, pos_err, vel_err = [], [], [], [], [], []
    failed = 0
    per_fix = []
    for r in rows:
        if r.time_s < t_from - 1e-9:
            continue
        if not (r.drag.ok and r.vacuum.ok and math.isfinite(r.sigma_major_m)):
            failed += 1
            continue
        cov = ellipse_cov(r.sigma_major_m, r.sigma_minor_m, r.major_azimuth_deg)
        m = np.array([r.drag.east_m, r.drag.north_m]) - true_en
        mv = np.array([r.vacuum.east_m, r.vacuum.north_m]) - true_en
        miss_pct.append(100.0 * float(np.hypot(*m)) / true_range)
        vac_pct.append(100.0 * float(np.hypot(*mv)) / true_range)
        d2s.append(d2(m, cov))
        vac_d2s.append(d2(mv, cov))
        est = by_time[r.time_s]
        ts_true = truth_state(truth, env, r.time_s)
        if abs(ts_true.time_s - r.time_s) < 1e-6:
            dx = est.state.vector - ts_true.vector
            pos_err.append(float(np.linalg.norm(dx[:3])))
            vel_err.append(float(np.linalg.norm(dx[3:])))
        per_fix.append({"time_s": r.time_s, "miss_m": float(np.hypot(*m)),
                        "miss_pct": miss_pct[-1], "vacuum_miss_m": float(np.hypot(*mv)),
                        "sigma_major_m": r.sigma_major_m, "sigma_minor_m": r.sigma_minor_m,
                        "major_azimuth_deg": r.major_azimuth_deg, "d2": d2s[-1]})

    # the subsample: the ellipse with the fall model's spread; the model's floor
    spread_rows = []
    t_spread = 0.0
    if args.spread_every_s > 0:
        t0 = time.perf_counter()
        next_t = t_from
        for r in rows:
            if r.time_s < next_t - 1e-9 or not (r.drag.ok and math.isfinite(r.sigma_major_m)):
                continue
            next_t = r.time_s + args.spread_every_s
            est = by_time[r.time_s]
            cov = ellipse_cov(r.sigma_major_m, r.sigma_minor_m, r.major_azimuth_deg)
            m = np.array([r.drag.east_m, r.drag.north_m]) - true_en
            fs = fall_spread(rocket, est.state, env, r.drag)
            cov_s = cov + fs.covariance_en_m2 if fs is not None else None
            floor = drag_iip(rocket, truth_state(truth, env, r.time_s), env)
            floor_m = (float(np.hypot(floor.east_m - true_en[0], floor.north_m - true_en[1]))
                       if floor.ok else math.nan)
            spread_rows.append({
                "time_s": r.time_s, "miss_m": float(np.hypot(*m)),
                "sigma_major_m": r.sigma_major_m, "d2": d2(m, cov),
                "spread_sigma_m": (float(np.sqrt(np.linalg.eigvalsh(
                    fs.covariance_en_m2)).max()) if fs is not None else math.nan),
                "d2_with_spread": d2(m, cov_s) if cov_s is not None else math.nan,
                "floor_miss_m": floor_m})
        t_spread = time.perf_counter() - t0

    mach = machine()
    inside = sum(d <= D2_3SIGMA for d in d2s)
    vac_inside = sum(d <= D2_3SIGMA for d in vac_d2s)
    sp_ok = [s for s in spread_rows if math.isfinite(s["d2_with_spread"])]
    sp_inside = sum(s["d2_with_spread"] <= D2_3SIGMA for s in sp_ok)
    sp_bare_inside = sum(s["d2"] <= D2_3SIGMA for s in sp_ok)
    floor = [s["floor_miss_m"] for s in spread_rows if math.isfinite(s["floor_miss_m"])]
    summary = {
        "truth": {k: truth[k] for k in ("rocketpy_version", "variant", "site",
                                          "elevation_deg", "azimuth_deg", "wind_profile",
                                          "burnout_time_s", "apogee_time_s",
                                          "apogee_altitude_m", "impact_time_s",
                                          "impact_east_m", "impact_north_m")},
        "true_impact_range_m": true_range, "seed": args.seed, "fixes": n_fixes,
        "sigma_position_m": SIGMA_POS_M, "sigma_velocity_mps": SIGMA_VEL_MPS,
        "rate_hz": RATE_HZ, "burnout_time_s_ours": burnout, "settle_s": args.settle_s,
        "evaluated_from_s": t_from, "estimates": len(result.estimates),
        "rejected": len(result.rejected), "reinitialisations": len(result.reinitialisations),
        "iip_failures_after_settle": failed,
        "drag_miss_pct": stats(miss_pct), "vacuum_miss_pct": stats(vac_pct),
        "ellipse_3sigma_contains": {"inside": inside, "n": len(d2s),
                                    "share": inside / len(d2s),
                                    "d2_median": float(np.median(d2s))},
        "vacuum_ellipse_3sigma_contains": {"inside": vac_inside, "n": len(vac_d2s),
                                           "share": vac_inside / len(vac_d2s)},
        "subsample_every_s": args.spread_every_s,
        "subsample_bare_contains": {"inside": sp_bare_inside, "n": len(sp_ok)},
        "subsample_with_spread_contains": {"inside": sp_inside, "n": len(sp_ok)},
        "floor_miss_m": stats(floor) if floor else None,
        "filter_position_error_m": stats(pos_err), "filter_velocity_error_mps": stats(vel_err),
        "wall_s": {"track": t_track, "iip_series": t_iip, "spread_and_floor": t_spread,
                   "total": time.perf_counter() - t_start},
        "machine": mach, "per_fix": per_fix, "subsample": spread_rows,
    }
    (args.output / "tracking_accuracy.json").write_text(json.dumps(summary, indent=1))

    dm, vm, el = summary["drag_miss_pct"], summary["vacuum_miss_pct"], \
        summary["ellipse_3sigma_contains"]
    print(f"\nRocketPy {truth['rocketpy_version']} Calisto, no parachutes, peer wind, "
          f"{truth['variant']}: impact {truth['impact_time_s']:.2f} s at "
          f"({true_en[0]:.1f} E, {true_en[1]:.1f} N) m, range {true_range:.1f} m")
    print(f"fixes: {n_fixes} at {RATE_HZ:g} Hz, noise {SIGMA_POS_M:g} m / "
          f"{SIGMA_VEL_MPS:g} m/s per axis, seed {args.seed}; estimates "
          f"{len(result.estimates)}, rejected {len(result.rejected)}, restarts "
          f"{len(result.reinitialisations)}; evaluated from burnout {burnout:.2f} s + "
          f"{args.settle_s:g} s = {t_from:.2f} s to impact ({len(d2s)} IIPs, "
          f"{failed} failed)\n")
    print("| quantity | drag IIP | vacuum IIP |")
    print("|---|---|---|")
    print(f"| miss, % of the true impact's range: max | {dm['max']:.3f} | {vm['max']:.2f} |")
    print(f"| median | {dm['median']:.3f} | {vm['median']:.2f} |")
    print(f"| 95th percentile | {dm['p95']:.3f} | {vm['p95']:.2f} |")
    print(f"| miss, m: max / median | {dm['max'] * true_range / 100:.1f} / "
          f"{dm['median'] * true_range / 100:.1f} | {vm['max'] * true_range / 100:.0f} / "
          f"{vm['median'] * true_range / 100:.0f} |")
    print(f"| 3-sigma ellipse (J P J^T) holds the true impact | {el['inside']}/{el['n']} "
          f"({100 * el['share']:.1f} %), median d^2 {el['d2_median']:.1f} | "
          f"{vac_inside}/{len(vac_d2s)} ({100 * vac_inside / len(vac_d2s):.1f} %) |")
    if sp_ok:
        print(f"| every {args.spread_every_s:g} s: J P J^T alone / + fall spread | "
              f"{sp_bare_inside}/{len(sp_ok)} / {sp_inside}/{len(sp_ok)} | |")
    if floor:
        print(f"| drag IIP of RocketPy's own state (model floor), miss m: max / median | "
              f"{max(floor):.1f} / {statistics.median(floor):.1f} | |")
    pe, ve = summary["filter_position_error_m"], summary["filter_velocity_error_mps"]
    print(f"| filter error vs truth, position m / velocity m/s (median) | "
          f"{pe['median']:.2f} / {ve['median']:.3f} | |")
    if spread_rows:
        print("\n| t, s | miss, m | sigma_major (J P J^T), m | d^2 | fall spread sigma, m "
              "| d^2 with spread | floor miss, m |")
        print("|---|---|---|---|---|---|---|")
        for s in spread_rows:
            print(f"| {s['time_s']:.1f} | {s['miss_m']:.1f} | {s['sigma_major_m']:.1f} | "
                  f"{s['d2']:.1f} | {s['spread_sigma_m']:.1f} | {s['d2_with_spread']:.2f} | "
                  f"{s['floor_miss_m']:.1f} |")
    print(f"\nwall: track {t_track:.1f} s, iip_series {t_iip:.1f} s, spread + floor "
          f"{t_spread:.1f} s, total {summary['wall_s']['total']:.1f} s")
    print(f"machine: {mach['cpu']}, {mach['nproc']} cores, Python {mach['python']}, numpy "
          f"{mach['numpy']}, numba {mach['numba']}, {mach['platform']}")
    print(f"wrote {args.output / 'tracking_accuracy.json'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
