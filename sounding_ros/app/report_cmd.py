"""``sounding report``: the HTML report of a run folder, from the command line."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from sounding_ros.report.html import ReportError, render_report, write_run


def add_report_parser(subparsers) -> argparse.ArgumentParser:
    """Add ``report RUN_DIR [--title T]`` to an argparse subparsers object."""
    p = subparsers.add_parser("report", help="draw the figures and write report.html of "
                              "a run folder (from sounding_ros.report.html.write_run)")
    p.add_argument("run_dir", help="the run folder")
    p.add_argument("--title", default=None, help="the page title")
    p.set_defaults(func=cmd_report)
    return p


def cmd_report(args) -> int:
    try:
        path = render_report(args.run_dir, title=args.title)
    except ReportError as exc:
        print(f"sounding report: {exc}", file=sys.stderr)
        return 2
    print(f"report written to {path}")
    return 0


def main_demo(run_dir: str | Path, *, dispersion=None, title: str | None = None,
              wind: str = "profile_a", use_cache: bool = True) -> Path:
    """A complete run of the paper's rocket in wind profile A, rendered; -> report.html.

    Compensates with ``CompensationSettings()`` (q = 10 Pa at 66 km), flies the mission
    at the compensated setting and writes and renders the run folder. ``dispersion``:
    a dispersion summary dict to include (none by default).
    """
    from sounding_ros.planning.compensation import (
        CompensationSettings,
        compensate,
        weighting_curve,
    )
    from sounding_ros.planning.flights import fly_run
    from sounding_ros.vehicle.rocket import load_rocket
    from sounding_ros.env.site import LaunchSite
    from sounding_ros.io.winds import load_environment

    rocket = load_rocket("paper")
    env = load_environment(wind, LaunchSite.default())
    settings = CompensationSettings()
    comp = compensate(rocket, env, settings, use_cache=use_cache)
    curve = weighting_curve(rocket, env, settings, use_cache=use_cache)
    flights = fly_run(rocket, env, elevation_deg=comp.elevation_deg,
                      azimuth_deg=comp.azimuth_deg,
                      nominal_elevation_deg=comp.nominal_elevation_deg,
                      nominal_azimuth_deg=comp.nominal_azimuth_deg,
                      target_q_pa=comp.target_q_pa)
    write_run(run_dir, rocket=rocket, env=env, flights=flights, compensation=comp,
              weighting=curve, dispersion=dispersion)
    return render_report(run_dir, title=title)


def main(argv: list[str] | None = None) -> int:
    """``python -m sounding_ros.app.report_cmd RUN_DIR [--title T] [--demo]``."""
    p = argparse.ArgumentParser(prog="python -m sounding_ros.app.report_cmd",
                                description="render the report of a run folder")
    p.add_argument("run_dir")
    p.add_argument("--title", default=None)
    p.add_argument("--demo", action="store_true",
                   help="first write the demo run (paper rocket, profile A) there")
    args = p.parse_args(argv)
    if args.demo:
        path = main_demo(args.run_dir, title=args.title)
        print(f"report written to {path}")
        return 0
    return cmd_report(args)


if __name__ == "__main__":
    raise SystemExit(main())
