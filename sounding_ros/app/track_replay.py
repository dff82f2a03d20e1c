"""Replay the flight tracker from a recording: the measurements it took, in the order it
took them, through the same :class:`~sounding_ros.ros.tracker_core.TrackerCore` (the
same ``OnlineFilter``), and the IIP trace compared with the ImpactPrediction trace it
published.

**What fixes the order.** The tracker files every measurement it takes in its
``~/status`` ("at T s: SOURCE: ...; taken: gnss N, velocity M; ..."), used or refused,
in the order it took it: that sequence, with the counts, is the order. The bag's
log-time order is the recorder's, not the tracker's, and the tracker may not take
every measurement recorded (a reader queue that overflowed): the counts say how many
of each source it took between two statuses, so a status the recorder missed is
restored from them (said; ambiguous when fewer were taken than the recording holds
in the gap); a status that names no measurement (a fault, a silent source) carries
the counts too. A measurement taken after the last status recorded (the recorder
stopped first) is known by its recorded prediction, in the order the predictions were
published; one without a prediction there makes the order inferred (``exact`` False).
One with no prediction later than the last taken of its source and not taken by the
last recorded status (a backlog when the recorder stopped, its status lost, a late one
refused) may have been taken after the recording ended: it changes no recorded output,
and is counted apart (``unaccounted``), not as one the tracker never took.
A measurement's time is its stamp minus the lift-off epoch of the
predictions (``liftoff_stamp_s``), as the node computes it.

**Radar.** The stations are the tracker's ``radar_stations`` files, from its params
file as the node read them; each recorded RadarTrack (``tracking/radar/<station>``) is
a measurement of source ``radar/<station>``, the station its message names, ordered by
the statuses as the GNSS are.

**What is exact and what is not.** The filter's state and covariance, the outcome of
every measurement and the vacuum IIP's Kepler part are functions of the measurements in
order: replayed bit for bit. The IIP with drag is the worker's fall of the estimate of
some earlier time, carried (tracker_core); which fall an update carried depends on the
worker's timing, and the prediction names it by ``drag_fall_age_s``: its state is the
estimate at ``t - age``. Where two measurements share that time (a fix and its
velocity) the replay takes the estimate whose vacuum Jacobian gives the recorded
ellipse bit for bit (the ellipse is J P J^T, P recorded in the same message). That fall
is recomputed (deterministic) and set just before the first update that carried it.
The fall's IIP, its J2 offset, the ellipse and the ground velocities are then exact,
and so is the carry: its coast x_c(t) is flown on a grid anchored at the fall's time
(tracker_core ``_Carry``), a function of the fall and t alone, whenever the node's
worker finished (``CARRY_TOLERANCE_M``: 0, derivation at the constant).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from sounding_ros.app.argtypes import ELEVATION_DEG
from sounding_ros.io.tracking_bag import RecordedMessage, TrackingRecording

if TYPE_CHECKING:
    from sounding_ros.env.environment import Environment
    from sounding_ros.ros.tracker_core import DragFall, TrackerUpdate
    from sounding_ros.tracking.filter import UpdateResult

__all__ = ["TrackerParams", "Taken", "TakenOrder", "ReplayStep", "Replay",
           "ColumnDiff", "Comparison", "tracker_params", "taken_order", "replay_tracking",
           "compare_replay", "add_track_replay_parser", "cmd_track_replay",
           "CARRY_TOLERANCE_M", "CARRY_COLUMNS", "EXACT_COLUMNS"]

#: The bound on the carried IIP's difference from the node's (m, on the ground) when
#: the fall is the same: none. The carry's coast is flown in steps of MAX_STEP_S on a
#: grid anchored at the fall's time, then one partial step to t (tracker_core
#: ``_Carry``), so the node and the replay do the same operations on the same numbers
#: however the node's updates split the time (until 24 Dec 2026 the coast was flown
#: from update to update, and this bound was 1e-6 m of RK4 round-off; a carry that
#: starts at a predicted burnout, off the measurements' grid, then differed by 1 mm).
CARRY_TOLERANCE_M = 0.0
#: metres a degree of latitude (an upper bound: 111.7 km at the poles)
_M_PER_DEG = 111_700.0
#: the ImpactPrediction fields that must match exactly (bit for bit)
EXACT_COLUMNS = (
    "liftoff_stamp_s", "time_since_liftoff_s", "update_source", "update_outcome",
    "position_enu_m", "velocity_enu_mps", "state_covariance", "status", "method",
    "impact_time_since_liftoff_s", "time_to_impact_s", "drag_fall_age_s",
    "sigma_major_m", "sigma_minor_m", "major_azimuth_deg", "covariance_en_m2",
    "carry_sigma_m",
    "ground_velocity_east_mps", "ground_velocity_north_mps", "ground_speed_mps",
    "vacuum_status", "vacuum_latitude_deg", "vacuum_longitude_deg", "vacuum_east_m",
    "vacuum_north_m", "vacuum_range_m", "vacuum_time_to_impact_s",
    "vacuum_ground_velocity_east_mps", "vacuum_ground_velocity_north_mps")
#: the carried IIP's fields: within CARRY_TOLERANCE_M (latitude/longitude in metres)
CARRY_COLUMNS = ("latitude_deg", "longitude_deg", "east_m", "north_m", "range_m")
#: the tracker's source names (tracking.filter.Measurement.source) by topic key (a
#: radar's: ``radar/<station>``, the station its message names)
_SOURCES = {"fixes": "gnss", "velocities": "velocity"}
_HEAD = re.compile(r"^at (-?\d+\.\d{3}) s: ([^:]+):")
_TAKEN = re.compile(r"taken: ([^;]*);")
_WIND_LINE = "process model in the wind profile "


# -- the tracker's parameters ------------------------------------------------------------

@dataclass(frozen=True)
class TrackerParams:
    """The flight_tracker parameters a replay needs (the node's names and units), and
    where each came from (``sources``: name -> "option", the params file, "default")."""

    rocket: str
    earth: str
    earth_radius_m: float
    range: str
    nominal_elevation_deg: float
    nominal_azimuth_deg: float
    liftoff_time_s: float
    site_latitude_deg: float
    site_longitude_deg: float
    site_altitude_m: float
    future_tolerance_s: float
    #: the station files of ``radar_stations`` (none: no radar)
    radar_stations: tuple[str, ...] = ()
    sources: dict[str, str] = field(default_factory=dict)


def _params_yaml(path: Path) -> dict:
    """The flight_tracker's section of a ROS params file (``/**`` or its name)."""
    import yaml

    from sounding_ros.errors import ConfigError
    try:
        doc = yaml.safe_load(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, yaml.YAMLError) as exc:
        raise ConfigError(f"{path}: cannot read the tracker's params file: {exc}") \
            from None
    out: dict = {}
    if not isinstance(doc, dict):
        raise ConfigError(f"{path}: not a ROS params file (a mapping of node names)")
    for key in ("/**", "flight_tracker", "/flight_tracker"):
        sec = doc.get(key)
        if isinstance(sec, dict) and isinstance(sec.get("ros__parameters"), dict):
            out.update(sec["ros__parameters"])
    return out


def tracker_params(params_file: str | Path | None = None,
                   overrides: dict | None = None) -> TrackerParams:
    """The tracker's parameters: ``overrides`` (not None), then ``params_file`` (the
    node's ROS params YAML, e.g. ``<run>/logs/flight_tracker.params.yaml``), then the
    node's defaults (``nodes.flight_tracker.PARAMS``).

    Parameters
    ----------
    params_file
        A ROS params file; None: none.
    overrides
        Parameter name -> value (None values are ignored).

    Returns
    -------
    TrackerParams
        With ``sources`` saying where each value came from.

    Raises
    ------
    ConfigError
        The params file cannot be read, or a value has the wrong type (naming the file,
        the parameter and the value).
    """
    from sounding_ros.errors import ConfigError
    try:        # the node's parameters, where the node declares them
        from sounding_ros.ros.tracker_params import PARAMS
    except ImportError:
        from sounding_ros.nodes.flight_tracker import PARAMS
    # a node without the azimuth parameter assumed north for the rail's axis
    defaults = {"nominal_azimuth_deg": 0.0, **{p.name: p.default for p in PARAMS}}
    names = [f for f in TrackerParams.__dataclass_fields__
             if f not in ("sources", "radar_stations")]
    filed = _params_yaml(Path(params_file)) if params_file is not None else {}
    values, sources = {}, {}
    for n in names:
        if overrides and overrides.get(n) is not None:
            values[n], sources[n] = overrides[n], "option"
        elif n in filed:
            values[n], sources[n] = filed[n], str(params_file)
        else:
            values[n], sources[n] = defaults[n], "the node's default"
        want = type(defaults[n])
        try:
            values[n] = want(values[n]) if want is not bool else bool(values[n])
        except (TypeError, ValueError):
            raise ConfigError(f"{sources[n]}: parameter {n} = {values[n]!r}: not a "
                              f"{want.__name__}") from None
    from sounding_ros.ros.radar_input import station_paths
    n = "radar_stations"
    if overrides and overrides.get(n) is not None:
        radar, sources[n] = overrides[n], "option"
    elif n in filed:
        radar, sources[n] = filed[n], str(params_file)
    else:
        radar, sources[n] = "", "the node's default"
    try:
        stations = tuple(station_paths(radar, n))
    except ConfigError as exc:
        raise ConfigError(f"{sources[n]}: {exc}") from None
    return TrackerParams(**values, radar_stations=stations, sources=sources)


# -- the order the tracker took the measurements in ---------------------------------------

@dataclass(frozen=True)
class Taken:
    """A measurement the tracker took: its source, time since lift-off, stamp (ns),
    the recorded message, its status's state ("" when none was recorded) and the
    recorded prediction of it (None when none)."""

    source: str
    time_s: float
    stamp_ns: int
    message: RecordedMessage
    status_state: str = ""
    prediction: RecordedMessage | None = None


@dataclass(frozen=True)
class TakenOrder:
    """The measurements the tracker took, in its order; ``how`` says what gave the
    order, ``notes`` every measurement left out or placed by inference."""

    epoch_s: float
    taken: tuple[Taken, ...]
    how: str
    not_taken: int
    notes: tuple[str, ...]
    exact: bool
    #: recorded measurements the recording cannot say were taken or not (neither is
    #: replayed): later than the last taken of their source and not taken by the last
    #: recorded status (taken, perhaps, after the recording ended), or among the
    #: measurements placed by their predictions alone. Measurements with a prediction
    #: that the counts leave out are in neither count (a note names them).
    unaccounted: int = 0


def _stamp_ns(header) -> int:
    return int(header.stamp.sec) * 1_000_000_000 + int(header.stamp.nanosec)


def _epoch(rec: TrackingRecording, params: TrackerParams) -> tuple[float, str]:
    """The lift-off epoch the tracker counted from (POSIX s) and what said it."""
    from sounding_ros.errors import RecordingError
    epochs = sorted({float(p.msg.liftoff_stamp_s) for p in rec.predictions})
    if len(epochs) > 1:
        raise RecordingError(f"{rec.source}: the predictions name {len(epochs)} lift-off "
                             f"epochs (liftoff_stamp_s {epochs[0]!r} ... {epochs[-1]!r}): "
                             "more than one tracker run; cut the recording to one")
    if epochs:
        return epochs[0], "the predictions' liftoff_stamp_s"
    if params.liftoff_time_s > 0.0:
        return params.liftoff_time_s, "the parameter liftoff_time_s"
    raise RecordingError(f"{rec.source}: no ImpactPrediction and no liftoff_time_s: the "
                         "lift-off epoch the tracker counted from is not known")


def _measurements(rec: TrackingRecording, epoch: float) -> dict:
    """(source, "%.3f" time) -> [Taken], the keys the tracker's statuses name."""
    from sounding_ros.ros.impact_msgs import stamp_s
    preds = {(p.msg.update_source, _stamp_ns(p.msg.header)): p for p in rec.predictions}
    out: dict = {}
    recorded = [(src, m) for key, src in _SOURCES.items() for m in getattr(rec, key)]
    recorded += [(f"radar/{m.msg.station_name}", m) for m in rec.radars]
    for src, m in recorded:
        t = stamp_s(m.msg.header.stamp) - epoch
        ns = _stamp_ns(m.msg.header)
        out.setdefault((src, f"{t:.3f}"), []).append(
            Taken(src, t, ns, m, prediction=preds.get((src, ns))))
    return out


def _statuses(rec: TrackingRecording) -> list[tuple[str, str, str, dict]]:
    """(source, time text, state, taken counts) of each status with taken counts, in
    the order published: one naming a measurement once (its periodic republication is
    dropped); one naming none (a fault, a silent source: every status ends with the
    tally) with source and time "", a checkpoint of the counts."""
    seen, out = set(), []
    for s in rec.statuses:
        head = _HEAD.match(s.msg.message)
        counts = _TAKEN.search(s.msg.message)
        if counts is None:
            continue
        key = (head.group(2), head.group(1)) if head is not None else ("", "")
        if head is not None:
            if key in seen:
                continue
            seen.add(key)
        taken = {}
        for item in counts.group(1).split(", "):
            name, _, n = item.rpartition(" ")
            if n.isdigit():
                taken[name] = int(n)
        out.append((key[0], key[1], str(s.msg.state), taken))
    return out


def taken_order(rec: TrackingRecording, params: TrackerParams) -> TakenOrder:
    """The measurements the tracker took, in its order (module docstring).

    Parameters
    ----------
    rec
        The recording's tracker topics.
    params
        The tracker's parameters (its ``liftoff_time_s`` when no prediction says
        the epoch).

    Returns
    -------
    TakenOrder
        ``exact`` False when the order or the set had to be inferred where the
        recording leaves a choice (each such place is a note).
    """
    epoch, _ = _epoch(rec, params)
    meas = _measurements(rec, epoch)
    statuses = _statuses(rec)
    if not statuses:
        return _stamp_order(rec, meas, epoch)
    taken: list[Taken] = []
    notes: list[str] = []
    exact = True
    used: set[int] = set()
    # every source recorded or named (the two radar stations' names are the messages')
    srcs = sorted({m.source for ms in meas.values() for m in ms}
                  | {src for src, _, _, _ in statuses if src})
    last_t = {s: -math.inf for s in srcs}
    prev = {s: 0 for s in srcs}
    # the time of the next measurement of each source a status names: a hidden one of
    # that source lies before it
    named = {s: [float(t) for src_, t, _, _ in statuses if src_ == s]
             for s in srcs}
    nxt = {s: 0 for s in srcs}
    for src, ttext, state, counts in statuses:
        hits: list[Taken] = []
        if src:
            nxt[src] += 1
            hits = [m for m in meas.get((src, ttext), []) if id(m) not in used]
            placed = [] if hits else [i for i, m in enumerate(taken)
                                      if m.source == src and f"{m.time_s:.3f}" == ttext]
            if len(placed) == 1 and not taken[placed[0]].status_state:
                # placed already by the counts of a status another thread published
                # while the tracker took it: its own status comes after
                taken[placed[0]] = replace(taken[placed[0]], status_state=state)
                prev[src] = max(prev[src], counts.get(src, prev[src]))
                continue
            if len(hits) != 1:
                notes.append(f"{rec.source}: the tracker's status names {src} at {ttext} "
                             f"s, which matches {len(hits)} recorded measurements: left "
                             "out")
                exact = False
                continue
        fills: list[Taken] = []
        for s in srcs:
            hidden = counts.get(s, 0) - prev[s] - (1 if s == src else 0)
            if hidden > 0:
                upto = hits[0].time_s if s == src else (
                    named[s][nxt[s]] - 5e-4 if nxt[s] < len(named[s]) else math.inf)
                if not src and upto < math.inf and len(_pool(
                        meas, used, s, last_t[s], upto)) < hidden:
                    # a status of another thread, built while the tracker took the
                    # next named one, counts it too
                    upto += 1e-3
                fill, ok, why = _hidden(meas, used, s, last_t[s], upto, hidden, rec.source)
                exact &= ok
                if why:
                    notes.append(why)
                for m in fill:
                    used.add(id(m))
                    last_t[s] = m.time_s
                fills += fill
            # counts only grow; a status built on another thread may carry older ones
            prev[s] = max(prev[s], counts.get(s, prev[s]))
        # the hidden ones of every source by stamp (a fix before its velocity: the
        # node's StampOrder)
        taken += sorted(fills, key=lambda m: (m.stamp_ns, _tie_rank(m.source)))
        if hits:
            m = hits[0]
            used.add(id(m))
            last_t[src] = m.time_s
            taken.append(Taken(m.source, m.time_s, m.stamp_ns, m.message, state,
                               m.prediction))
    # a recorded prediction proves its measurement taken: one no status placed (the
    # last statuses lost, the recorder stopped) follows the last one placed, in the
    # order the tracker published the predictions
    orphans = sorted((m for ms in meas.values() for m in ms
                      if id(m) not in used and m.prediction is not None),
                     key=lambda m: (m.prediction.publish_time_ns, m.prediction.index))
    doubt: list[Taken] = []
    late: list[Taken] = []
    if orphans:
        last_all = max((m.time_s for m in taken), default=-math.inf)
        late = [m for m in orphans if m.time_s <= last_t[m.source]]
        trail = [m for m in orphans if m.time_s > last_t[m.source]]
        if late:
            exact = False
            notes.append(f"{rec.source}: {len(late)} measurement(s) with a recorded "
                         f"prediction, from {late[0].time_s:.3f} s, that the statuses' "
                         "taken counts leave out: not replayed")
        if trail:
            before = dict(last_t)
            for m in trail:
                used.add(id(m))
                last_t[m.source] = m.time_s
                taken.append(m)
            t_end = max(m.time_s for m in trail)
            # one without a prediction may lie among them: any source's between the
            # last placed and the last proven, or one of a proven source's queue
            # (first in, first out) before that source's last proven one
            doubt = [m for ms in meas.values() for m in ms if id(m) not in used
                     and m.prediction is None
                     and (last_all < m.time_s < t_end
                          or before[m.source] < m.time_s < last_t[m.source])]
            notes.append(f"{rec.source}: {len(trail)} measurement(s) from "
                         f"{trail[0].time_s:.3f} s to {t_end:.3f} s taken after the last "
                         "recorded status (their predictions are recorded): placed in "
                         "the order of the predictions")
            if doubt:
                exact = False
                notes.append(f"{rec.source}: {len(doubt)} recorded measurement(s) among "
                             "them without a prediction: whether the tracker took them is "
                             "not recorded; not replayed")
    unknown = {id(m) for m in (*doubt, *late)}   # neither never taken nor placed
    skipped = sorted((m for ms in meas.values() for m in ms
                      if id(m) not in used and id(m) not in unknown),
                     key=lambda m: m.time_s)
    n_passed = n_after = 0
    for src in srcs:
        # a source's reader queue is first in, first out: one older than the last taken
        # of its source was passed over; a later one was not taken by the last status
        # recorded (every status ends with the counts of every source), and whether
        # it was after the recording ended is not recorded: no recorded output
        # follows from it
        passed = [m.time_s for m in skipped if m.source == src and m.time_s <= last_t[src]]
        after = [m.time_s for m in skipped if m.source == src and m.time_s > last_t[src]]
        n_passed += len(passed)
        n_after += len(after)
        if passed:
            notes.append(f"{rec.source}: {len(passed)} recorded {src} measurement(s) the "
                         f"tracker never took (its taken counts say so), from "
                         f"{passed[0]:.3f} s to {passed[-1]:.3f} s: not replayed")
        if after:
            notes.append(f"{rec.source}: {len(after)} recorded {src} measurement(s) from "
                         f"{after[0]:.3f} s to {after[-1]:.3f} s not taken by the "
                         "tracker's last recorded status (its taken counts say so), "
                         "nor proven taken by a prediction: whether it took them after "
                         "the recording ended is not recorded; not replayed")
    return TakenOrder(epoch, tuple(taken), f"the tracker's ~/status ({len(statuses)} "
                      "statuses naming a measurement, with their taken counts)",
                      n_passed, tuple(notes), exact, n_after + len(doubt))


def _tie_rank(source: str) -> tuple[int, str]:
    """At one stamp, the node's StampOrder hands on in its subscriptions' order: the
    fix, its velocity, then the radar tracks (in the order of its station files; here
    by station name, which the recording does not order)."""
    return ({"gnss": 0, "velocity": 1}.get(source, 2), source)


def _pool(meas: dict, used: set, src: str, after_s: float, before_s: float) -> list[Taken]:
    """The recorded ``src`` measurements in (after_s, before_s) not placed yet, in time
    order."""
    return sorted((m for ms in meas.values() for m in ms
                   if m.source == src and id(m) not in used
                   and after_s < m.time_s < before_s), key=lambda m: m.time_s)


def _hidden(meas: dict, used: set, src: str, after_s: float, before_s: float, n: int,
            source: str) -> tuple[list[Taken], bool, str]:
    """``n`` measurements of ``src`` taken between two statuses without a status of
    their own: the recorded ones of that source in (after_s, before_s) not placed yet,
    those with a prediction first (they were used), then in time order."""
    pool = _pool(meas, used, src, after_s, before_s)
    if len(pool) == n:
        return pool, True, (f"{source}: {n} {src} measurement(s) at "
                            f"{', '.join(f'{m.time_s:.3f}' for m in pool)} s taken by "
                            "the tracker without a recorded status (its taken counts say "
                            "so): placed by their stamps")
    with_pred = [m for m in pool if m.prediction is not None]
    rest = [m for m in pool if m.prediction is None]
    pick = sorted((with_pred + rest)[:n], key=lambda m: m.time_s)
    return pick, False, (f"{source}: the tracker took {n} {src} measurement(s) between "
                         f"{after_s:.3f} s and {before_s:.3f} s without a recorded status, "
                         f"of {len(pool)} recorded there: which ones is not recorded; "
                         f"taken: {', '.join(f'{m.time_s:.3f}' for m in pick)} s")


def _stamp_order(rec: TrackingRecording, meas: dict, epoch: float) -> TakenOrder:
    """No status recorded: every measurement, in stamp order; at one stamp the
    predictions' publication order, else gnss before velocity (the node's
    subscription order)."""
    order = {(p.msg.update_source, _stamp_ns(p.msg.header)): i
             for i, p in enumerate(sorted(rec.predictions,
                                          key=lambda p: (p.publish_time_ns, p.index)))}
    allm = [m for ms in meas.values() for m in ms]
    allm.sort(key=lambda m: (m.time_s, order.get((m.source, m.stamp_ns), math.inf),
                             _tie_rank(m.source)))
    note = (f"{rec.source}: no status of the tracker recorded: every recorded "
            "measurement is replayed in stamp order; a measurement the tracker did not "
            "take, or took out of order, cannot be told")
    return TakenOrder(epoch, tuple(allm), "the stamps (no ~/status recorded)", 0,
                      (note,), False)


# -- the replay ------------------------------------------------------------------------

@dataclass(frozen=True)
class ReplayStep:
    """One taken measurement replayed: the filter's result (None: not fed, as the
    tracker refused it against its wall clock: ``skipped`` says why), the whole update
    when it was used, and how the fall it carried was found (``fall``: "" none,
    "exact": the one estimate at its time, or the one whose Jacobian gives the recorded
    ellipse bit for bit; otherwise what was taken)."""

    taken: Taken
    result: UpdateResult | None
    update: TrackerUpdate | None
    fall: str = ""
    skipped: str = ""


@dataclass(frozen=True)
class Replay:
    """The replayed steps, in the tracker's order, and what was assumed."""

    recording: TrackingRecording
    params: TrackerParams
    order: TakenOrder
    steps: tuple[ReplayStep, ...]
    env_notes: tuple[str, ...]
    falls_computed: int
    rocket_name: str
    env: Environment


def _wind_switches(rec: TrackingRecording, earth) -> tuple[list, list[str]]:
    """[(tracker clock ns, Environment)] of each wind profile the tracker took (its
    "process model in the wind profile P" line), and notes."""
    from sounding_ros.ros.convert import environment_from_msg
    out, notes = [], []
    for line in rec.tracker_log:
        text = str(line.msg.msg)
        if not text.startswith(_WIND_LINE):
            continue
        prov = text[len(_WIND_LINE):]
        t_ns = int(line.msg.stamp.sec) * 1_000_000_000 + int(line.msg.stamp.nanosec)
        cands = [w for w in rec.winds if w.msg.provenance == prov
                 and w.log_time_ns <= line.log_time_ns]
        if not cands:
            notes.append(f"{rec.source}: the tracker took the wind profile {prov!r} at "
                         f"{t_ns} ns, which is not recorded: the replay cannot fly it")
            continue
        out.append((t_ns, environment_from_msg(cands[-1].msg, earth=earth)))
        notes.append(f"the wind profile {prov!r} (recorded at {cands[-1].log_time_ns} ns), "
                     f"taken by the tracker at {t_ns} ns (its /rosout)")
    if not rec.tracker_log:
        notes.append(f"{rec.source}: no /rosout line of the tracker recorded: when it took "
                     "a wind profile is not known; the replay flies US 1976 in calm air "
                     "at the site parameters, as the tracker does before one")
    return out, notes


_SEPARATED_LINE = re.compile(
    r"^process model after the separation: (?:None|SeparatedBody\(name='(\w+)', "
    r"time_s=([^,]+), mass_kg=([^,]+), drag_area_m2=([^)]+)\))$")


def _separation_switches(rec: TrackingRecording) -> list:
    """[(tracker clock ns, SeparatedBody or None)]: each tracked body after the
    separation the tracker's process model took (its /rosout line, the body's repr:
    exact), in its order."""
    from sounding_ros.tracking.filter import SeparatedBody
    out = []
    for line in rec.tracker_log:
        m = _SEPARATED_LINE.match(str(line.msg.msg))
        if m is None:
            continue
        t_ns = int(line.msg.stamp.sec) * 1_000_000_000 + int(line.msg.stamp.nanosec)
        out.append((t_ns, None if m.group(1) is None else SeparatedBody(
            m.group(1), float(m.group(2)), float(m.group(3)), float(m.group(4)))))
    return out


_SPREAD_LINE = re.compile(r"^fall spread of ([^ ]+) s: \[([^\]]+)\]$")


def _spread_switches(rec: TrackingRecording) -> list:
    """[(tracker clock ns, FallSpread)]: each spread of the fall's model the tracker's
    worker set (its /rosout line: the state's time and the covariance, exact)."""
    from sounding_ros.tracking.fall_spread import FallSpread
    out = []
    for line in rec.tracker_log:
        m = _SPREAD_LINE.match(str(line.msg.msg))
        if m is None:
            continue
        t_ns = int(line.msg.stamp.sec) * 1_000_000_000 + int(line.msg.stamp.nanosec)
        cov = np.array([float(x) for x in m.group(2).split(",")]).reshape(2, 2)
        out.append((t_ns, FallSpread(float(m.group(1)), cov, 0, 0, "recorded", 0.0)))
    return out


def _step_clock_ns(t: Taken, rec_status: dict) -> int | None:
    """The tracker's clock when it filed ``t``: its prediction's publish time (right
    after the update: what the worker had set by then is what the update used), else
    its status's stamp (the status comes after the prediction)."""
    if t.prediction is not None:
        return t.prediction.publish_time_ns
    return rec_status.get((t.source, f"{t.time_s:.3f}"))


def _status_clocks(rec: TrackingRecording) -> dict:
    out: dict = {}
    for s in rec.statuses:
        head = _HEAD.match(s.msg.message)
        if head is not None:
            out.setdefault((head.group(2), head.group(1)), _stamp_ns(s.msg.header))
    return out


class _Falls:
    """The falls the recorded predictions carried, found among the replay's estimates
    and recomputed (cached by state time and candidate)."""

    def __init__(self, rocket, launcher_deg: tuple[float, float] = (90.0, 0.0)) -> None:
        self.rocket = rocket
        self.launcher_deg = launcher_deg
        self.history: list = []          # TrackState after each update, in order
        self.cache: dict = {}
        self.how: dict = {}              # fall time -> how its state was found
        self.separated = None            # the tracker's body after the separation
        self._plans: dict = {}           # id(env) -> (env, the plan flown in it)
        self._models: dict = {}          # id(env) -> the process model under thrust

    def _fly(self, env, st):
        """The fall the tracker's worker flew for ``st``: after the separation the
        tracked body's planned descent (the plan flown as the worker flies it, in the
        same environment), else None (the rocket's 6-DoF fall)."""
        body = self.separated
        if body is None or st.time_s < body.time_s:
            return None
        from sounding_ros.sim.mission import simulate_mission
        from sounding_ros.tracking.landing import PlannedSequence, separated_iip
        got = self._plans.get(id(env))
        if got is None or got[0] is not env:
            el, az = self.launcher_deg
            got = (env, PlannedSequence.of(simulate_mission(
                self.rocket, env, elevation_deg=el, azimuth_deg=az)))
            self._plans[id(env)] = got
        plan = got[1]
        return lambda s: separated_iip(self.rocket, plan, body.name, s, env)

    def _powered(self, env):
        """The process model the worker predicts the burnout state with (its rail axis
        the launcher's, as the worker's kernel has it)."""
        from sounding_ros.tracking.filter import PointMassModel
        got = self._models.get(id(env))
        if got is None or got.env is not env:
            got = PointMassModel.of(self.rocket, env, launcher_deg=self.launcher_deg)
            self._models[id(env)] = got
        return got

    def candidates(self, t_w: float) -> list:
        tol = 1e-9 * max(1.0, abs(t_w))
        out: list = []
        for st in self.history:
            if abs(st.time_s - t_w) <= tol and not any(st is c or (
                    np.array_equal(st.vector, c.vector)) for c in out):
                out.append(st)
        return out

    def find(self, pred, t_w: float, env, spread=None) -> tuple[DragFall | None, str]:
        """The fall of the state the prediction names, and how it was found."""
        from sounding_ros.ros.tracker_core import compute_fall
        from sounding_ros.tracking.worker_kernel import with_burnout
        cands = self.candidates(t_w)
        if not cands:
            return None, f"no estimate at {t_w:.6f} s (the fall's time) in the replay"
        def fall_of(st):
            key = (st.time_s, tuple(st.vector))
            if key not in self.cache:
                fly = self._fly(env, st)
                f = compute_fall(self.rocket, env, st, fly)
                self.cache[key] = f if fly is not None else with_burnout(
                    self.rocket, env, f, self._powered(env))
            return self.cache[key]
        if len(cands) == 1:
            return fall_of(cands[0]), "exact"
        i, how = self._pick(pred, cands, env, spread, fall_of)
        if i is None:
            i, how = self._pick_by_fall(pred, [fall_of(c) for c in cands])
        return fall_of(cands[i]), how

    @staticmethod
    def _pick_by_fall(pred, cand_falls: list) -> tuple[int, str]:
        """Without an ellipse: the candidate whose fall gives the recorded impact time
        and status (the fall's own, not carried: past the burnout, of a fall of the
        powered flight, its predicted burnout state's)."""
        want_t = float(pred.msg.impact_time_since_liftoff_s)
        t = float(pred.msg.time_since_liftoff_s)
        shown = [f.carried_at(t) for f in cand_falls]
        hits = [i for i, f in enumerate(shown)
                if f.drag.status.value == str(pred.msg.status)
                and (f.drag.impact_time_s == want_t
                     or (math.isnan(f.drag.impact_time_s) and math.isnan(want_t)))]
        if len(hits) == 1:
            return hits[0], "exact"
        i = hits[-1] if hits else len(cand_falls) - 1
        return i, (f"one of {len(cand_falls)} estimates at the fall's time, {len(hits)} of "
                   "whose falls give the recorded impact time and status (no ellipse "
                   "recorded to tell them apart): the last of them")

    def _pick(self, pred, cands: list, env, spread=None,
              fall_of=None) -> tuple[int | None, str]:
        """The candidate whose vacuum Jacobian gives the recorded ellipse (J P J^T plus
        the fall model's spread in force, P the recorded covariance) bit for bit; else
        the closest; None: no ellipse. Past the burnout the Jacobian of a state of the
        powered flight is its fall's, ``DragFall.carried_at`` (the predicted burnout
        state's when it flew), as the tracker carries it."""
        from sounding_ros.errors import FlightError
        from sounding_ros.tracking.iip import ground_ellipse, iip_jacobian
        p = np.asarray(pred.msg.state_covariance, float).reshape(6, 6)
        want = np.asarray(pred.msg.covariance_en_m2, float).reshape(2, 2)
        if not np.all(np.isfinite(want)):
            return None, "no ellipse recorded"
        t, rk = float(pred.msg.time_since_liftoff_s), self.rocket
        diffs = []
        for st in cands:
            try:
                if fall_of is not None and st.time_s < rk.burn_time_s <= t:
                    jac = fall_of(st).carried_at(t).jacobian   # the worker's own
                else:
                    _, jac = iip_jacobian(st, env, j2=False)
            except (FlightError, ValueError, RuntimeError):
                jac = None
            if jac is None:
                diffs.append(math.inf)
                continue
            model = np.zeros((2, 2)) if spread is None else spread.covariance_en_m2
            # the carry's own error as recorded (a recording from before it: none)
            s_c = float(getattr(pred.msg, "carry_sigma_m", 0.0))
            got = ground_ellipse(jac @ (0.5 * (p + p.T)) @ jac.T + model
                                 + (s_c * s_c) * np.eye(2)).covariance_m2
            diffs.append(float(np.max(np.abs(np.asarray(got) - want))))
        i = int(np.argmin(diffs))
        exact = sum(d == 0.0 for d in diffs)
        if exact == 1:
            return i, "exact"
        return i, (f"one of {len(cands)} estimates at the fall's time: {exact} give the "
                   f"recorded ellipse exactly; the closest taken (max difference "
                   f"{diffs[i]:.3g} m^2)")


_SETTING_LINE = re.compile(r"^launcher setting .*\(the launch solution of (\d+\.\d+) s "
                           r"POSIX\)")


def _launcher(rec: TrackingRecording, params: TrackerParams
              ) -> tuple[tuple[float, float], str]:
    """The launcher (elevation, azimuth) of the tracker's process model: the launch
    solution its /rosout says it took before lift-off (exact, from the recorded
    solution), else its parameters."""
    for line in rec.tracker_log:
        m = _SETTING_LINE.match(str(line.msg.msg))
        if m is None:
            continue
        t = float(m.group(1))
        for s in rec.solutions:
            if abs(_stamp_ns(s.msg.header) / 1e9 - t) < 5e-4:
                return ((float(s.msg.elevation_deg), float(s.msg.azimuth_deg)),
                        f"the launch solution of {t:.3f} s POSIX (the tracker's /rosout)")
        return ((params.nominal_elevation_deg, params.nominal_azimuth_deg),
                f"{rec.source}: the tracker took the launch solution of {t:.3f} s POSIX, "
                "which is not recorded: its parameters' setting flown instead")
    return ((params.nominal_elevation_deg, params.nominal_azimuth_deg),
            "the tracker's parameters nominal_elevation_deg and nominal_azimuth_deg")


def _core(params: TrackerParams, launcher_deg: tuple[float, float]):
    """The tracker's rocket, Earth, starting environment and TrackerCore, as the node
    makes them from its parameters."""
    from sounding_ros.env.environment import Environment, earth_from_parameters
    from sounding_ros.env.site import LaunchSite
    from sounding_ros.paths import config_dir
    from sounding_ros.ros.radar_input import load_stations
    from sounding_ros.ros.tracker_core import TrackerCore
    from sounding_ros.tracking.range_safety import load_range
    from sounding_ros.vehicle.rocket import load_rocket
    earth = earth_from_parameters(params.earth, params.earth_radius_m,
                                  source="flight_tracker (replayed)")
    rocket = load_rocket(params.rocket)
    rng = load_range(params.range or config_dir() / "range.yaml")
    site = LaunchSite(params.site_latitude_deg, params.site_longitude_deg,
                      params.site_altitude_m, "tracker site")
    env = Environment.standard(site, earth=earth)
    core = TrackerCore(rocket, env, rng, future_tolerance_s=params.future_tolerance_s,
                       launcher_deg=launcher_deg)
    core.filter.set_stations(load_stations(params.radar_stations).values())
    return rocket, earth, core


def replay_tracking(rec: TrackingRecording, params: TrackerParams) -> Replay:
    """Feed the measurements the tracker took, in its order, through a TrackerCore made
    as the node makes it, each recorded prediction's fall set before its first use.

    Parameters
    ----------
    rec
        The recording's tracker topics (:func:`io.tracking_bag.read_tracking_recording`).
    params
        The tracker's parameters (:func:`tracker_params`).

    Returns
    -------
    Replay
        One step per taken measurement, in the tracker's order.

    Raises
    ------
    RecordingError
        The recording does not say the lift-off epoch, or names several.
    ConfigError, FlightError
        The rocket, range file or Earth of the parameters cannot be had.
    """
    from sounding_ros.ros.impact_msgs import measurement_from_fix, measurement_from_twist
    from sounding_ros.ros.radar_input import measurement_from_radar_track
    from sounding_ros.ros.tracker_core import TrackerUpdate
    order = taken_order(rec, params)
    launcher_deg, how = _launcher(rec, params)
    rocket, earth, core = _core(params, launcher_deg)
    switches, env_notes = _wind_switches(rec, earth)
    separations = _separation_switches(rec)
    spreads = _spread_switches(rec)
    env_notes.append(f"{len(spreads)} spreads of the fall's model, as the tracker's "
                     "/rosout gives them (not recomputed)")
    for t_ns, body in separations:
        env_notes.append(f"the process model after the separation: {body!r}, taken by "
                         f"the tracker at {t_ns} ns (its /rosout)")
    env_notes.append(f"the rail's axis at {launcher_deg[0]!r} deg elevation, "
                     f"{launcher_deg[1]!r} deg azimuth: {how}")
    if core.filter.stations:
        from sounding_ros.ros.radar_input import stations_text
        env_notes.append("the radar stations of radar_stations, read now (the tracker's "
                         "~/status said its own as it started): "
                         + stations_text(core.filter.stations))
    clocks = _status_clocks(rec)
    falls = _Falls(rocket, launcher_deg)
    steps = []
    for t in order.taken:
        clock = _step_clock_ns(t, clocks)
        while switches and (clock is None or switches[0][0] <= clock):
            core.set_environment(switches.pop(0)[1])
        while separations and (clock is None or separations[0][0] <= clock):
            core.set_separated(separations.pop(0)[1])
            falls.separated = core.filter.separated
        _set_recorded_spread(core, spreads, t)
        conv = (measurement_from_fix if t.source == "gnss" else measurement_from_twist
                if t.source == "velocity" else measurement_from_radar_track)
        m, why = conv(t.message.msg, t.time_s)
        if m is None:
            steps.append(ReplayStep(t, None, None, skipped=f"{t.source}: {why}"))
            continue
        if t.status_state in ("future", "update_failed"):
            steps.append(ReplayStep(t, None, None, skipped=(
                f"the tracker's status says {t.status_state!r}: a decision of its wall "
                "clock (or a failure) the recording cannot replay; refused as recorded")))
            continue
        how = _set_recorded_fall(core, falls, t)
        out = core.update(m, now_s=None)
        res = out.result if isinstance(out, TrackerUpdate) else out
        if res.estimate is not None:
            falls.history.append(res.estimate.state)
        steps.append(ReplayStep(t, res, out if isinstance(out, TrackerUpdate) else None,
                                how))
    for _, env in switches:          # taken after the last measurement
        core.set_environment(env)
    return Replay(rec, params, order, tuple(steps), tuple(env_notes), len(falls.cache),
                  rocket.name, core.env)


def _set_recorded_spread(core, spreads: list, t: Taken) -> None:
    """Before the update of ``t``: the fall model's spread its recorded prediction's
    ellipse holds (``fall_spread_age_s``: the spread's state time), from the tracker's
    logged spreads; none when it names none."""
    p = t.prediction
    if p is None:
        return
    age = float(p.msg.fall_spread_age_s)
    if not math.isfinite(age):
        core.set_spread(None)
        return
    t_s = float(p.msg.time_since_liftoff_s) - age
    tol = 1e-9 * max(1.0, abs(t_s))
    for _, sp in spreads:
        if abs(sp.time_s - t_s) <= tol:
            core.set_spread(sp)
            return


def _set_recorded_fall(core, falls: _Falls, t: Taken) -> str:
    """Before the update of ``t``: the fall its recorded prediction carried, when the
    core does not hold it yet ("" when it names none)."""
    p = t.prediction
    if p is None or not math.isfinite(float(p.msg.drag_fall_age_s)):
        return ""
    t_w = float(p.msg.time_since_liftoff_s) - float(p.msg.drag_fall_age_s)
    cur = core.fall
    if cur is not None and abs(cur.time_s - t_w) <= 1e-9 * max(1.0, abs(t_w)):
        return falls.how.get(cur.time_s, "exact")
    fall, how = falls.find(p, t_w, core.env, core.spread)
    if fall is None:
        return how
    falls.how[fall.time_s] = how
    core.set_fall(fall)
    return how


# -- the comparison ----------------------------------------------------------------------

@dataclass
class ColumnDiff:
    """One ImpactPrediction field over the matched rows: the largest difference (m for
    the carried IIP's latitude/longitude, else the field's unit; NaN against a number
    counts as infinite), the rows that differ beyond the bound, and the first of them."""

    column: str
    bound: float
    max_abs_diff: float = 0.0
    differing: int = 0
    first_row: int | None = None
    first_time_s: float = math.nan
    first_values: tuple = ()


@dataclass
class Comparison:
    """The replayed trace against the recorded one, matched by (source, stamp)."""

    matched: int = 0
    columns: dict[str, ColumnDiff] = field(default_factory=dict)
    recorded_only: list[dict] = field(default_factory=list)
    replayed_only: list[dict] = field(default_factory=list)
    falls_inexact: list[dict] = field(default_factory=list)
    #: falls chosen among equal candidates whose row then matched bit for bit (said)
    falls_chosen: list[dict] = field(default_factory=list)
    #: measurements whose replayed outcome is not the one the tracker's status said
    outcomes_differ: list[dict] = field(default_factory=list)

    @property
    def same(self) -> bool:
        return (not self.recorded_only and not self.replayed_only
                and not self.falls_inexact and not self.outcomes_differ
                and all(c.differing == 0 for c in self.columns.values()))

    def first_difference(self) -> str:
        """The first differing row, said; "" when the traces are the same."""
        worst = [c for c in self.columns.values() if c.differing]
        if worst:
            c = min(worst, key=lambda c: c.first_row if c.first_row is not None else 0)
            return (f"row {c.first_row} (t {c.first_time_s:.3f} s): {c.column} recorded "
                    f"{c.first_values[0]!r}, replayed {c.first_values[1]!r} (bound "
                    f"{c.bound:g}; {c.differing} rows differ, at most {c.max_abs_diff:.3g})")
        for what, rows in (("recorded, not replayed", self.recorded_only),
                           ("replayed, not recorded", self.replayed_only),
                           ("fall not identified", self.falls_inexact),
                           ("outcome differs from the tracker's status",
                            self.outcomes_differ)):
            if rows:
                return f"{what}: {rows[0]} ({len(rows)} in all)"
        return ""

    def summary(self) -> dict:
        return {"same": self.same, "matched": self.matched,
                "first_difference": self.first_difference(),
                "carry_tolerance_m": CARRY_TOLERANCE_M,
                "columns": {k: {"bound": c.bound, "max_abs_diff": _num(c.max_abs_diff),
                                "differing_rows": c.differing, "first_row": c.first_row,
                                "first_time_s": _num(c.first_time_s)}
                            for k, c in self.columns.items()},
                "recorded_only": self.recorded_only, "replayed_only": self.replayed_only,
                "falls_not_identified": self.falls_inexact,
                "falls_chosen_row_matched": self.falls_chosen,
                "outcomes_differ": self.outcomes_differ}


def _num(x: float) -> float | str | None:
    if isinstance(x, float) and math.isnan(x):
        return None
    return "inf" if isinstance(x, float) and math.isinf(x) else x


def _diff(a, b, col: str, lat_deg: float) -> float:
    """The largest difference of two field values (strings: 0 or inf; NaN = NaN)."""
    if isinstance(a, str) or isinstance(b, str):
        return 0.0 if str(a) == str(b) else math.inf
    x, y = np.atleast_1d(np.asarray(a, float)), np.atleast_1d(np.asarray(b, float))
    if x.shape != y.shape:
        return math.inf
    both_nan = np.isnan(x) & np.isnan(y)
    d = np.where(both_nan, 0.0, np.abs(x - y))
    d = np.where(np.isnan(d), math.inf, d)
    if col == "latitude_deg":
        d = d * _M_PER_DEG
    elif col == "longitude_deg":
        d = d * _M_PER_DEG * max(math.cos(math.radians(lat_deg)), 1e-6) \
            if math.isfinite(lat_deg) else d * _M_PER_DEG
    return float(np.max(d)) if d.size else 0.0


def compare_replay(replay: Replay) -> Comparison:
    """The replay's ImpactPredictions (``ros.impact_msgs.prediction_to_msg`` of each
    update, as the node makes them) against the recorded ones.

    Parameters
    ----------
    replay
        From :func:`replay_tracking`.

    Returns
    -------
    Comparison
        Per field of EXACT_COLUMNS the largest difference (bound 0) and of
        CARRY_COLUMNS (bound CARRY_TOLERANCE_M, m); every recorded prediction without a
        replayed one and every replayed one without a recorded one, with its time,
        source and outcome; every fall not identified bit for bit.
    """
    from builtin_interfaces.msg import Time

    from sounding_ros.ros.impact_msgs import prediction_to_msg
    cmp = Comparison(columns={c: ColumnDiff(c, 0.0) for c in EXACT_COLUMNS})
    cmp.columns.update({c: ColumnDiff(c, CARRY_TOLERANCE_M) for c in CARRY_COLUMNS})
    recorded = {(p.msg.update_source, _stamp_ns(p.msg.header)): p
                for p in replay.recording.predictions}
    matched: set = set()
    for step in replay.steps:
        t = step.taken
        key = (t.source, t.stamp_ns)
        if step.update is None:
            continue
        if key not in recorded:
            cmp.replayed_only.append({"time_s": t.time_s, "source": t.source,
                                      "outcome": _outcome(step.result)})
            continue
        matched.add(key)
        rec = recorded[key].msg
        stamp = Time(sec=int(rec.header.stamp.sec), nanosec=int(rec.header.stamp.nanosec))
        rep = prediction_to_msg(stamp, replay.order.epoch_s, step.update)
        row = cmp.matched
        cmp.matched += 1
        worse = sum(c.differing for c in cmp.columns.values())
        for c in cmp.columns.values():
            if not hasattr(rec, c.column):      # a recording from before the field
                continue
            a, b = getattr(rec, c.column), getattr(rep, c.column)
            d = _diff(a, b, c.column, float(rec.latitude_deg))
            c.max_abs_diff = max(c.max_abs_diff, d)
            if d > c.bound:
                c.differing += 1
                if c.first_row is None:
                    c.first_row, c.first_time_s = row, t.time_s
                    c.first_values = (_plain(a), _plain(b))
        if step.fall not in ("", "exact"):
            row_same = sum(c.differing for c in cmp.columns.values()) == worse
            (cmp.falls_chosen if row_same else cmp.falls_inexact).append(
                {"row": row, "time_s": t.time_s, "source": t.source, "how": step.fall})
    cmp.outcomes_differ = _outcomes(replay)
    steps = {(s.taken.source, s.taken.stamp_ns): s for s in replay.steps}
    for key, p in sorted(recorded.items(), key=lambda kv: kv[1].msg.time_since_liftoff_s):
        if key not in matched:
            s = steps.get(key)
            cmp.recorded_only.append({
                "time_s": float(p.msg.time_since_liftoff_s), "source": key[0],
                "recorded_outcome": str(p.msg.update_outcome),
                "replayed": "not taken (not in the tracker's order)" if s is None else
                (s.skipped or f"{_outcome(s.result)}: "
                 f"{s.result.reason if s.result else ''}")})
    return cmp


def _plain(v):
    if isinstance(v, str):
        return v
    arr = np.asarray(v, float)
    return float(arr) if arr.ndim == 0 else [float(x) for x in arr.reshape(-1)]


def _outcomes(replay: Replay) -> list[dict]:
    """Each measurement whose replayed outcome is not its status's: "tracking" is a
    used one (initialised, accepted, reinitialised), any other state the outcome."""
    out = []
    for s in replay.steps:
        want = s.taken.status_state
        if not want or s.result is None:
            continue
        got = s.result.outcome.value
        if (want == "tracking") != s.result.used or (want != "tracking" and want != got):
            out.append({"time_s": s.taken.time_s, "source": s.taken.source,
                        "recorded": want, "replayed": got, "reason": s.result.reason})
    return out


# -- the files and the command -----------------------------------------------------------

#: the comparison's file, beside track_cmd's iip.csv and track.json
COMPARISON_JSON = "comparison.json"


def replay_summary(replay: Replay, cmp: Comparison) -> dict:
    """track.json of a replay: what was read, the order and how it was had, the
    counts, every refused measurement and why, the last IIP, the parameters."""
    from sounding_ros.numbers import finite_or_none
    env = replay.env
    used = [s for s in replay.steps if s.update is not None]
    refused = [s for s in replay.steps if s.update is None]
    last = used[-1].update if used else None
    by: dict[str, int] = {}
    for s in replay.steps:
        k = s.result.outcome.value if s.result is not None else "not fed"
        by[k] = by.get(k, 0) + 1
    return {
        "bag": replay.recording.source, "namespace": replay.recording.namespace,
        "rocket": replay.rocket_name, "earth_model": env.earth.name,
        "site": {"latitude_deg": env.site.latitude_deg,
                 "longitude_deg": env.site.longitude_deg,
                 "altitude_m": env.site.altitude_m},
        "liftoff_epoch_s": replay.order.epoch_s,
        "order": {"from": replay.order.how, "exact": replay.order.exact,
                  "taken": len(replay.order.taken),
                  "recorded_not_taken": replay.order.not_taken,
                  "recorded_unaccounted": replay.order.unaccounted},
        "outcomes": by, "accepted": len(used), "rejected_count": len(refused),
        "rejected": [{"time_s": s.taken.time_s, "source": s.taken.source,
                      "outcome": s.result.outcome.value if s.result else "not fed",
                      "reason": s.result.reason if s.result else s.skipped}
                     for s in refused],
        "notes": [*replay.recording.notes, *replay.order.notes, *replay.env_notes],
        "falls_computed": replay.falls_computed,
        "iip_failures": [{"time_s": s.taken.time_s, "drag": u.iip.summary(),
                          "vacuum": u.vacuum.summary()} for s in used
                         if (u := s.update) is not None and not (u.iip.ok and u.vacuum.ok)],
        "last_iip": None if last is None else {
            "time_s": last.state.time_s, "drag": last.iip.summary(),
            "vacuum": last.vacuum.summary(),
            "sigma_major_m": finite_or_none(last.ellipse.sigma_major_m
                                            if last.ellipse else math.nan)},
        "tracker_parameters": {k: getattr(replay.params, k) for k in replay.params.sources},
        "tracker_parameter_sources": dict(replay.params.sources),
        "comparison": {"file": COMPARISON_JSON, "same": cmp.same,
                       "first_difference": cmp.first_difference()},
        "covariance_note": "the ellipse is the vacuum IIP's Jacobian (of the fall's "
                           "state) applied to the filter's covariance: for the IIP with "
                           "drag an approximation",
    }


def write_replay(out: str | Path, replay: Replay, cmp: Comparison) -> list[Path]:
    """``out``/iip.csv (track_cmd's columns, one row per used measurement),
    ``out``/track.json and ``out``/comparison.json; the paths written."""
    import csv
    import json

    from sounding_ros.app.track_cmd import IIP_CSV, TRACK_JSON
    from sounding_ros.files import atomic_output, write_text_atomic
    from sounding_ros.tracking.filter import IIP_COLUMNS, IipRow
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    with atomic_output(out / IIP_CSV, newline="") as fh:
        w = csv.writer(fh)
        w.writerow(IIP_COLUMNS)
        for s in replay.steps:
            u = s.update
            if u is None:
                continue
            el = u.ellipse
            w.writerow(IipRow(u.state.time_s, u.iip, u.vacuum,
                              el.sigma_major_m if el else math.nan,
                              el.sigma_minor_m if el else math.nan,
                              el.major_azimuth_deg if el else math.nan).csv_row())
    write_text_atomic(out / TRACK_JSON, json.dumps(replay_summary(replay, cmp),
                                                   indent=2, default=str) + "\n")
    write_text_atomic(out / COMPARISON_JSON, json.dumps(cmp.summary(), indent=2,
                                                        default=str) + "\n")
    return [out / IIP_CSV, out / TRACK_JSON, out / COMPARISON_JSON]


def add_track_replay_parser(subparsers):
    """Add ``track-replay BAG --out DIR`` to the ``sounding`` sub-commands."""
    p = subparsers.add_parser(
        "track-replay", help="replay the flight tracker from a recording and compare its "
        "IIP trace with the recorded one",
        description="Read a recording of the graph (sounding mission --rehearse), feed the "
        "GNSS fixes, velocities and radar tracks the flight tracker took, in the order its "
        "~/status says it took them, through the same tracker core, and write DIR/iip.csv and "
        "DIR/track.json (as sounding track) and DIR/comparison.json (every field of "
        "every ImpactPrediction against the recorded one). Exit status: 0 the same trace, "
        "1 a difference (said; the files are written), 2 a bad option or recording.")
    add_from_bag_options(p, positional=True)
    p.add_argument("--out", required=True, metavar="DIR",
                   help="output folder (made if missing)")
    p.set_defaults(func=cmd_track_replay)
    return p


def add_from_bag_options(p, *, positional: bool = False) -> None:
    """The replay's options (the bag; the tracker's parameters where the recording does
    not hold them)."""
    if positional:
        p.add_argument("from_bag", metavar="BAG", help="the recording (bag folder or .mcap)")
    p.add_argument("--namespace", default=None,
                   help="the graph's namespace in the recording (default: the one it has)")
    p.add_argument("--params-file", default=None, metavar="YAML",
                   help="the tracker's ROS params file (default: logs/flight_tracker."
                   "params.yaml beside the bag, as sounding mission writes it)")
    for name, kind, what in (
            ("rocket", str, "rocket YAML or built-in name"),
            ("earth", str, "Earth model"),
            ("range", str, "range file of the limit lines"),
            ("nominal-elevation-deg", ELEVATION_DEG, "the launcher elevation of the rail's axis, "
             "deg")):
        p.add_argument(f"--tracker-{name}", type=kind, default=None,
                       help=f"the tracker's {what} (default: the params file's, else the "
                       "node's default)")


def _default_params_file(bag: Path) -> Path | None:
    f = bag.resolve().parent / "logs" / "flight_tracker.params.yaml"
    return f if f.is_file() else None


def cmd_track_replay(args) -> int:
    """``sounding track-replay``: 0 the same trace, 1 a difference."""
    from sounding_ros.io.tracking_bag import read_tracking_recording
    bag = Path(args.from_bag)
    pf = args.params_file or _default_params_file(bag)
    params = tracker_params(pf, {
        "rocket": args.tracker_rocket, "earth": args.tracker_earth,
        "range": args.tracker_range,
        "nominal_elevation_deg": args.tracker_nominal_elevation_deg})
    if pf is None:
        print(f"NOTE no params file of the tracker beside {bag}: its parameters are the "
              "options' and the node's defaults")
    rec = read_tracking_recording(bag, namespace=args.namespace)
    replay = replay_tracking(rec, params)
    cmp = compare_replay(replay)
    for n in (*rec.notes, *replay.order.notes, *replay.env_notes):
        print(f"NOTE {n}")
    paths = write_replay(args.out, replay, cmp)
    print(f"{len(replay.order.taken)} measurements the tracker took replayed (order: "
          f"{replay.order.how}; {replay.order.not_taken} recorded ones it did not take, "
          f"{replay.order.unaccounted} the recording cannot say), "
          f"{cmp.matched} predictions compared, {replay.falls_computed} falls recomputed")
    for c in cmp.columns.values():
        if c.max_abs_diff > 0.0:
            print(f"  {c.column}: at most {c.max_abs_diff:.3g} (bound {c.bound:g})")
    if cmp.same:
        print("SAME: the replayed IIP trace is the recorded one (exact, the carried IIP "
              f"within {CARRY_TOLERANCE_M:g} m); written " + ", ".join(map(str, paths)))
        return 0
    print(f"DIFFERENT: {cmp.first_difference()}; written " + ", ".join(map(str, paths)))
    return 1


def _outcome(res: UpdateResult | None) -> str:
    return "not fed" if res is None else res.outcome.value
