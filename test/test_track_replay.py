"""Replaying the recorded tracking from the bag gives the same IIP trace (issue 28).

One accelerated rehearsal (``sounding mission --rehearse``, as test_rehearsal.py runs
it, with a radar station besides the GNSS) is recorded, then replayed from its bag
alone (``sounding track-replay``'s library: app/track_replay.py): the measurements the
tracker took, in the order its ~/status says, through the same TrackerCore. The
filter's state and covariance, every outcome, the vacuum IIP, the ellipse and every
fall's own values are compared bit for bit, the carried IIP too (CARRY_TOLERANCE_M is
0: its coast is a function of the fall and the time alone; derived in the module);
every recorded prediction must have its replayed one and the other way round."""

from __future__ import annotations

import json

import pytest


def test_the_params_file_and_the_defaults_give_the_tracker_parameters(tmp_path):
    from sounding_ros.app.track_replay import tracker_params
    from sounding_ros.errors import ConfigError
    f = tmp_path / "flight_tracker.params.yaml"
    f.write_text("/**:\n  ros__parameters:\n    nominal_elevation_deg: 79.25\n"
                 "    rocket: paper\n")
    p = tracker_params(f, {"earth": "wgs84"})
    assert p.nominal_elevation_deg == 79.25 and p.rocket == "paper"
    assert p.sources["nominal_elevation_deg"] == str(f)
    assert p.sources["earth"] == "option"
    assert p.sources["future_tolerance_s"] == "the node's default"
    f.write_text("/**:\n  ros__parameters:\n    nominal_elevation_deg: high\n")
    with pytest.raises(ConfigError, match="nominal_elevation_deg = 'high'"):
        tracker_params(f)


@pytest.mark.slow
def test_replaying_the_recorded_tracking_gives_the_same_iip_trace(tmp_path, rehearsal_run):
    from sounding_ros.app.track_replay import (
        CARRY_COLUMNS,
        compare_replay,
        replay_tracking,
        tracker_params,
        write_replay,
    )
    from sounding_ros.io.tracking_bag import read_tracking_recording
    out, station, r = rehearsal_run.out, rehearsal_run.station, rehearsal_run.result
    assert r.returncode == 0, (r.stdout + r.stderr)[-3000:]
    rec = read_tracking_recording(out / "bag")
    assert len(rec.predictions) > 100 and rec.statuses, rec.notes
    params = tracker_params(out / "logs" / "flight_tracker.params.yaml")
    assert params.radar_stations == (str(station.resolve()),)
    radar = [p for p in rec.predictions if p.msg.update_source == "radar/radar_sw"]
    assert len(rec.radars) > 100 and len(radar) > 100, (len(rec.radars), len(radar))
    replay = replay_tracking(rec, params)
    cmp = compare_replay(replay)
    notes = "; ".join((*replay.order.notes, *replay.env_notes))[:2000]
    # the order is the tracker's own (its statuses and their counts), not inferred
    assert replay.order.exact, notes
    assert cmp.matched == len(rec.predictions), cmp.first_difference()
    assert cmp.same, f"{cmp.first_difference()}\nnotes: {notes}"
    exact = {k: c.max_abs_diff for k, c in cmp.columns.items() if k not in CARRY_COLUMNS}
    assert not any(exact.values()), exact
    # the files of sounding track, and the comparison
    paths = write_replay(tmp_path / "replay", replay, cmp)
    lines = paths[0].read_text().splitlines()
    assert lines[0].startswith("time_s,iip_latitude_deg") and len(lines) == cmp.matched + 1
    summary = json.loads(paths[1].read_text())
    assert summary["comparison"]["same"] and summary["accepted"] == cmp.matched
    assert json.loads(paths[2].read_text())["same"]
