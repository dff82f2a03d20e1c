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
    # the recorder stopped before the tracker's last statuses came (clean-clone passes,
    # 25 Dec 2026): cut the status stream at a measurement with a prediction (its own
    # status, and its predecessor's, recorded, so that no count of the cut statuses
    # placed anything before it). What the cut order must be is known from the whole
    # one: the same up to the cut, then the measurements the predictions prove taken;
    # a measurement without a prediction after the cut is one the recording cannot say
    # (counted apart, never called "never taken"); and the replay of the cut recording
    # still gives every recorded prediction.
    from dataclasses import replace

    from sounding_ros.app.track_replay import taken_order
    whole = replay.order
    tk = whole.taken
    cuts = [k for k in range(1, len(tk)) if tk[k].prediction is not None
            and tk[k].status_state and tk[k - 1].status_state]
    assert len(cuts) >= 3, [(t.source, t.time_s) for t in tk[-10:]]
    k = cuts[-3]
    head = f"at {tk[k].time_s:.3f} s: {tk[k].source}: "
    j = next(i for i, s in enumerate(rec.statuses) if s.msg.message.startswith(head))
    cut_rec = replace(rec, statuses=rec.statuses[:j])
    cut = taken_order(cut_rec, params)
    want = [*tk[:k], *(t for t in tk[k:] if t.prediction is not None)]
    assert [(t.source, t.stamp_ns) for t in cut.taken] == [
        (t.source, t.stamp_ns) for t in want], cut.notes
    assert any("after the last recorded status" in n for n in cut.notes), cut.notes
    # inexact where, and only where, the recording leaves a choice, and then it says so
    assert cut.exact == (not any("without a prediction" in n for n in cut.notes)), (
        cut.notes)
    assert cut.not_taken == whole.not_taken, cut.notes
    assert cut.unaccounted == whole.unaccounted + len(tk) - len(want), cut.notes
    cut_cmp = compare_replay(replay_tracking(cut_rec, params))
    assert cut_cmp.matched == len(rec.predictions), cut_cmp.first_difference()
    assert cut_cmp.same, cut_cmp.first_difference()


# -- the taken order from the statuses, on recordings built here ----------------------
# A recording of three GNSS epochs (a fix and its velocity each), every measurement
# with its prediction, and the statuses the tracker publishes for them (its format:
# flight_tracker._take, SourceWatch.tally). What the order must be is known by
# construction: the epochs in time, a fix before its velocity.

EPOCH_S = 1_000.0


def _rec(statuses: list[tuple[str, str]], extra_fixes=(), unpredicted=(), radar_times=()):
    from types import SimpleNamespace as NS

    from sounding_ros.io.tracking_bag import RecordedMessage, TrackingRecording

    def stamp(t):
        ns = round((EPOCH_S + t) * 1e9)
        return NS(stamp=NS(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000))

    def rm(topic, i, msg):
        return RecordedMessage(topic, 10 * i, 10 * i, i, msg)

    times = (1.0, 2.0, 3.0)
    fixes = [rm("/fix", i, NS(header=stamp(t))) for i, t in
             enumerate((*times, *extra_fixes))]
    vels = [rm("/vel", i, NS(header=stamp(t))) for i, t in enumerate(times)]
    radars = [rm("/radar", i, NS(header=stamp(t), station_name="sw"))
              for i, t in enumerate(radar_times)]
    preds = []
    for t in times:
        for src in ("gnss", "velocity", "radar/sw"):
            if (src, t) not in unpredicted and (src != "radar/sw" or t in radar_times):
                preds.append(rm("/pred", len(preds), NS(
                    header=stamp(t), update_source=src, liftoff_stamp_s=EPOCH_S)))
    st = [rm("/status", i, NS(message=m, state=s)) for i, (s, m) in enumerate(statuses)]
    return TrackingRecording("test.mcap", "", fixes=tuple(fixes), velocities=tuple(vels),
                             radars=tuple(radars), predictions=tuple(preds),
                             statuses=tuple(st))


def _named(t, src, g, v):
    counts = f"gnss {g}" + (f", velocity {v}" if v else "")
    return ("tracking", f"at {t:.3f} s: {src}: accepted; IIP (drag) inside, 1 m from "
            f"pad; taken: {counts}; faults: none")


def _order(rec):
    from sounding_ros.app.track_replay import taken_order, tracker_params
    o = taken_order(rec, tracker_params())
    return o, [(m.source, m.time_s) for m in o.taken]


ALL_SIX = [("gnss", 1.0), ("velocity", 1.0), ("gnss", 2.0), ("velocity", 2.0),
           ("gnss", 3.0), ("velocity", 3.0)]
FIRST_FOUR = [_named(1.0, "gnss", 1, 0), _named(1.0, "velocity", 1, 1),
              _named(2.0, "gnss", 2, 1), _named(2.0, "velocity", 2, 2)]


def test_the_order_from_every_status_is_the_tracker_s():
    o, got = _order(_rec([*FIRST_FOUR, _named(3.0, "gnss", 3, 2),
                          _named(3.0, "velocity", 3, 3)]))
    assert got == ALL_SIX and o.exact, o.notes
    assert all(m.status_state == "tracking" for m in o.taken)


def test_measurements_after_the_last_named_status_come_from_a_later_status_s_counts():
    # the last epoch's own statuses lost; a status naming no measurement (a silent
    # source) carries the counts
    silent = ("source_silent", "gnss, velocity silent for more than 2 s; taken: "
              "gnss 3, velocity 3; faults: none")
    o, got = _order(_rec([*FIRST_FOUR, silent], unpredicted={("velocity", 3.0)}))
    assert got == ALL_SIX and o.exact, o.notes
    assert any("without a recorded status" in n for n in o.notes), o.notes


def test_measurements_after_the_last_status_with_predictions_follow_them():
    # no status after the second epoch at all (the recorder stopped: the clean-clone
    # failure of 25 Dec 2026, a replay two predictions short, yet "exact"): the
    # predictions prove the third epoch taken, in the order they were published
    o, got = _order(_rec(FIRST_FOUR))
    assert got == ALL_SIX and o.exact, o.notes
    assert any("after the last recorded status" in n for n in o.notes), o.notes


def test_an_unpredicted_measurement_among_them_makes_the_order_inferred():
    # a fix at 2.5 s with no prediction: taken (and refused) or not, nothing says
    o, got = _order(_rec(FIRST_FOUR, extra_fixes=(2.5,)))
    assert got == ALL_SIX and not o.exact
    assert any("without a prediction" in n for n in o.notes), o.notes


def test_measurements_after_the_last_status_without_predictions_are_unaccounted():
    # the third epoch recorded, but neither its statuses nor its predictions (the
    # recorder stopped; a late measurement is refused and predicts nothing): taken or
    # not, the recording cannot say, and nothing recorded follows from it
    o, got = _order(_rec(FIRST_FOUR, unpredicted={("gnss", 3.0), ("velocity", 3.0)}))
    assert got == ALL_SIX[:4] and o.exact, o.notes
    assert (o.not_taken, o.unaccounted) == (0, 2), o.notes
    assert not any("never took" in n for n in o.notes), o.notes
    assert any("whether it took them after the recording ended is not recorded" in n
               for n in o.notes), o.notes


def test_a_fix_the_tracker_passed_over_is_one_it_never_took():
    # a fix at 1.5 s recorded, and the counts go from gnss 1 to gnss 2 with the 2 s fix:
    # the reader queue is first in, first out, so the tracker never took it
    o, got = _order(_rec([*FIRST_FOUR, _named(3.0, "gnss", 3, 2),
                          _named(3.0, "velocity", 3, 3)], extra_fixes=(1.5,)))
    assert got == ALL_SIX and o.exact, o.notes
    assert (o.not_taken, o.unaccounted) == (1, 0), o.notes
    assert any("never took" in n for n in o.notes), o.notes


def test_measurements_of_one_stamp_placed_by_counts_go_in_the_node_s_order():
    # the 1 s velocity and radar track lost their statuses; the 2 s fix's counts place
    # them: at one stamp the node hands on the fix, its velocity, then the radar track
    # (its subscriptions' order), not the sources' names' order
    two = ("tracking", "at 2.000 s: gnss: accepted; IIP (drag) inside, 1 m from pad; "
           "taken: gnss 2, radar/sw 1, velocity 1; faults: none")
    o, got = _order(_rec([_named(1.0, "gnss", 1, 0), two], radar_times=(1.0,)))
    assert got[:4] == [("gnss", 1.0), ("velocity", 1.0), ("radar/sw", 1.0),
                       ("gnss", 2.0)], (got, o.notes)


def test_a_status_of_another_thread_counting_a_measurement_before_its_own():
    # the worker's status, built while the tracker took the 2 s fix, counts it; the
    # fix's own status follows: placed once, its state kept
    worker = ("landing_plan_failed", "the planned mission at 2 s: no landing; taken: "
              "gnss 2, velocity 1; faults: none")
    o, got = _order(_rec([*FIRST_FOUR[:2], worker, *FIRST_FOUR[2:],
                          _named(3.0, "gnss", 3, 2), _named(3.0, "velocity", 3, 3)]))
    assert got == ALL_SIX and o.exact, o.notes
    assert all(m.status_state == "tracking" for m in o.taken)
