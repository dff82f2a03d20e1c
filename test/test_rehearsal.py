"""``sounding mission --rehearse``: the main job flies the true flight of its seed
(tracking_simulator) and tracks it (flight_tracker) in its graph, and writes
rehearsal.csv (the session's rehearsal, with a radar station: conftest.rehearsal_run,
which test_track_replay.py replays). Checked against an independent truth: the tracked
body's landing of the same draw computed here by the library (tracking.truth.true_flight
of the solution's setting), the distances by pyproj's geodesic (not the project's)."""

from __future__ import annotations

import csv
import json

import pytest


@pytest.mark.slow
def test_the_main_job_rehearses_the_flight_and_writes_rehearsal_csv(rehearsal_run):
    import pyproj

    from sounding_ros.env.site import LaunchSite
    from sounding_ros.io.winds import load_environment
    from sounding_ros.sim.mission import simulate_mission
    from sounding_ros.tracking.iip import TrackState, drag_iip
    from sounding_ros.tracking.landing import PlannedSequence, separated_iip
    from sounding_ros.tracking.truth import true_flight
    from sounding_ros.vehicle.rocket import load_rocket
    out, r = rehearsal_run.out, rehearsal_run.result
    assert r.returncode == 0, (r.stdout + r.stderr)[-3000:]
    assert "rehearsal: the IIP at burnout + 5 s" in r.stdout, r.stdout[-2000:]
    sol = json.loads((out / "summary.json").read_text())["launch_solution"]
    rocket = load_rocket("paper")
    env = load_environment("profile_a", LaunchSite.default())
    truth = true_flight(rocket, env, elevation_deg=sol["elevation_deg"],
                        azimuth_deg=sol["azimuth_deg"], seed=1)
    land, _ = truth.landings[truth.tracked_body]
    with open(out / "rehearsal.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert rows and float(rows[-1]["time_since_liftoff_s"]) >= land.time_s - 30.0
    geod = pyproj.Geod(ellps="WGS84")
    late = [x for x in rows if x["status"] == "ok"
            and float(x["time_since_liftoff_s"]) >= rocket.burn_time_s + 5.0]
    assert len(late) >= 20
    for x in late[::10]:
        _, _, d = geod.inv(float(x["iip_longitude_deg"]), float(x["iip_latitude_deg"]),
                           land.longitude_deg, land.latitude_deg)
        # the job's own distance to the truth it was published, against this one
        assert abs(d - float(x["miss_m"])) <= 1.0 + 1e-4 * d, (x, d)
    # after burnout the IIP with drag is where a perfect tracker's would be (drag_iip of
    # the true state at that time, the nominal rocket: what the tracker cannot know of
    # the draw, its drag and wind, it cannot see either), within 4 of its sigma_major
    # (a 2-D Gaussian lies beyond with probability under exp(-8)); the tracker's clock
    # counts from the lift-off it found, a few hundredths of a second off the true one,
    # which moves the IIP with drag by nothing in the coast (it is the coast's invariant)
    # (after the planned separation the perfect tracker's IIP is the tracked motor's
    # planned fall from the true state: what the tracker's worker flies then)
    plan = PlannedSequence.of(simulate_mission(
        rocket, env, elevation_deg=sol["elevation_deg"], azimuth_deg=sol["azimuth_deg"]))
    carried = [x for x in late if x["method"] == "drag_carried"
               and float(x["time_since_liftoff_s"]) <= 120.0]
    assert len(carried) >= 20
    for x in carried[::20]:
        t = float(x["time_since_liftoff_s"])
        pos, vel = truth.history.state_at([t])
        st = TrackState(t, tuple(pos[0]), tuple(vel[0]))
        # a fall of the state the IIP carries (its age: the worker's last) decides
        # which fall it is: the separation between them makes the other one
        age = float(x["drag_fall_age_s"])
        t_w = t - (age if age == age else 0.0)
        own = (separated_iip(rocket, plan, "motor", st, env) if t_w >= plan.separation_s
               else drag_iip(rocket, st, env))
        if (t_w >= plan.separation_s) != (t >= plan.separation_s):
            continue             # the carried fall is of the other side of the separation
        _, _, off = geod.inv(float(x["iip_longitude_deg"]), float(x["iip_latitude_deg"]),
                             own.longitude_deg, own.latitude_deg)
        assert off <= 4.0 * float(x["sigma_major_m"]), (t, off, x["sigma_major_m"], age)
    # ... and at the end, the IIP of the last fixes is the true impact: within 1 % of its
    # range (the figure; measured: a few metres of ~46 km)
    end = rows[-1]
    _, _, d = geod.inv(float(end["iip_longitude_deg"]), float(end["iip_latitude_deg"]),
                       land.longitude_deg, land.latitude_deg)
    assert d <= 0.01 * float(end["iip_range_m"]), (end, d)
    assert {x["inside_safety_area"] for x in rows} <= {"0", "1", ""}
    assert "rehearsal: the IIP at the end" in r.stdout and " alarms" in r.stdout
