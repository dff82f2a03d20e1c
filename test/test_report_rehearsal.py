"""The rehearsal in the report (issue 28): rehearsal.csv, landing_forecast.csv and
truth.csv of ``sounding mission --rehearse`` read back as a typed record
(``run_folder.read_rehearsal``), drawn (the IIP trace over the range's limit lines, the
IIP's miss against time, the forecast landings against the true ones) and shown in the
page's "Rehearsal" section with every alarm.

The run folder is the paper rocket's flight at a fixed setting in calm air (no
compensation, no dispersion: ~1 s); the rehearsal files are made up here, with misses
known by construction, so the test needs neither the graph nor the tracker.
"""

from __future__ import annotations

import csv
import dataclasses
import math
import shutil
import struct
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pytest

from sounding_ros.env.environment import Environment
from sounding_ros.planning.flights import fly_run
from sounding_ros.report import figures, run_folder
from sounding_ros.report.page import render_report
from sounding_ros.vehicle.rocket import load_rocket

REHEARSAL_FIGURES = [f[0] for f in figures.REHEARSAL_FIGURES]
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"

#: the made-up trace: an IIP every 2 s from 0.5 s, north of the true impact by a miss
#: that closes from ~2 km to 1 m; no IIP in the first row (below the surface: an alarm),
#: alarms at these times (outside), no range-safety status at NO_STATUS_T
TIMES = 0.5 + 2.0 * np.arange(200)
ALARM_T = (100.5, 102.5, 104.5)
NO_STATUS_T = 50.5
RANGE_M = 46_000.0
#: the made-up forecasts: (time, sonde status, motor miss); the first row failed
FORECASTS = ((1.0, "failed", math.nan), (20.0, "ok", 400.0), (60.0, "ok", 300.0),
             (100.0, "held", 200.0), (200.0, "held", 50.0), (300.0, "held", 4.0))
SONDE_MISS = 138_000.0


def _miss(t: float) -> float:
    return 2000.0 * math.exp(-t / 100.0) + 1.0


def _write(path: Path, header, rows) -> None:
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(header)
        w.writerows(rows)


def _rehearsal_rows(truth: tuple[float, float]) -> list[list[str]]:
    rows = [["0.017", "nan", "nan", "nan", "nan", "nan", "0", "1", "vacuum_kepler",
             "below_surface", "nan"]]
    for t in TIMES[1:]:
        miss = _miss(float(t))
        alarm = float(t) in ALARM_T
        status = ["", ""] if float(t) == NO_STATUS_T else \
            ["0" if alarm else "1", "1" if alarm else "0"]
        rows.append([f"{t:.3f}", f"{truth[0] + miss / 111_000.0:.7f}", f"{truth[1]:.7f}",
                     f"{miss:.1f}", f"{RANGE_M:.1f}", f"{miss / 3.0:.1f}", *status,
                     "drag_carried", "ok", "0.250"])
    return rows


def _forecast_rows(truth: dict) -> list[list[str]]:
    rows = []
    for t, sonde_status, motor_miss in FORECASTS:
        for body, status, miss in (("sonde", sonde_status, SONDE_MISS),
                                   ("motor", "failed" if t < 2 else "ok", motor_miss)):
            if status == "failed":
                rows.append([f"{t:.3f}", body, "failed", f"{t:.3f}", "nan", "nan", "nan",
                             "nan", "the state is under the ground"])
                continue
            lat, lon = truth[body]
            rows.append([f"{t:.3f}", body, status, f"{min(t, 60.0):.3f}",
                         f"{lat + miss / 111_000.0:.7f}", f"{lon:.7f}", "400.0",
                         f"{miss:.1f}", ""])
    return rows


@pytest.fixture(scope="module")
def base(tmp_path_factory):
    """A run folder of the paper rocket's flight (calm air, 80 deg at 12 deg azimuth)."""
    rocket = load_rocket("paper")
    env = Environment.standard()
    flights = fly_run(rocket, env, elevation_deg=80.0, azimuth_deg=12.0,
                      nominal_elevation_deg=80.0, nominal_azimuth_deg=12.0)
    d = tmp_path_factory.mktemp("rehearsal") / "base"
    run_folder.write_run(d, rocket=rocket, env=env, flights=flights)
    return d


def _truth_of(run_dir: Path) -> dict[str, tuple[float, float]]:
    m = run_folder.read_mission(run_dir)
    return {b: (m.landing(b).lat_deg, m.landing(b).lon_deg) for b in ("motor", "sonde")}


def _with_rehearsal(base: Path, d: Path) -> Path:
    shutil.copytree(base, d)
    truth = _truth_of(d)
    _write(d / "rehearsal.csv", _columns("rehearsal.csv"),
           _rehearsal_rows(truth["motor"]))
    _write(d / "landing_forecast.csv", _columns("landing_forecast.csv"),
           _forecast_rows(truth))
    _write(d / "truth.csv", _columns("truth.csv"),
           [[b, f"{la:.7f}", f"{lo:.7f}", "434.9" if b == "motor" else "12990.0"]
            for b, (la, lo) in truth.items()])
    return d


def _columns(name: str) -> tuple[str, ...]:
    """The main job's columns of each file (app/mission.py writes them)."""
    from sounding_ros.app import mission
    return {"rehearsal.csv": mission.REHEARSAL_COLUMNS,
            "landing_forecast.csv": mission.LANDING_FORECAST_COLUMNS,
            "truth.csv": mission.TRUTH_COLUMNS}[name]


@pytest.fixture(scope="module")
def rehearsed(base, tmp_path_factory):
    d = _with_rehearsal(base, tmp_path_factory.mktemp("rehearsal") / "run")
    page = render_report(d)
    return d, page


class _Tables(HTMLParser):
    """The page's tables (by id: header, rows), section ids and figure ids."""

    def __init__(self):
        super().__init__(convert_charrefs=True)
        self.tables: dict[str, tuple[list[str], list[list[str]]]] = {}
        self.ids: list[str] = []
        self.figures: list[str] = []
        self._t = self._row = self._cell = None

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if "id" in a:
            self.ids.append(a["id"])
        if tag == "figure":
            self.figures.append(a.get("id", ""))
        if tag == "table":
            self._t = a.get("id", "")
            self.tables[self._t] = ([], [])
        elif tag == "tr" and self._t is not None:
            self._row = []
        elif tag in ("td", "th") and self._row is not None:
            self._cell = [tag, ""]

    def handle_endtag(self, tag):
        if tag in ("td", "th") and self._cell is not None:
            kind, text = self._cell
            (self.tables[self._t][0] if kind == "th" else self._row).append(text.strip())
            self._cell = None
        elif tag == "tr" and self._row is not None:
            if self._row:
                self.tables[self._t][1].append(self._row)
            self._row = None
        elif tag == "table":
            self._t = None

    def handle_data(self, data):
        if self._cell is not None:
            self._cell[1] += data


def _parse(page: Path) -> _Tables:
    p = _Tables()
    p.feed(page.read_text(encoding="utf-8"))
    p.close()
    return p


def test_the_rehearsal_reads_back_as_a_typed_record(rehearsed):
    d, _ = rehearsed
    rec = run_folder.read_run(d)
    reh = rec.rehearsal
    assert reh is not None
    iip = reh.iip
    assert iip.time_s.size == TIMES.size
    assert math.isnan(iip.latitude_deg[0]) and iip.status[0] == "below_surface"
    assert iip.time_s[iip.alarms].tolist() == [0.017, *ALARM_T]
    assert np.isnan(iip.alarm).sum() == 1 and iip.reason is None
    burnout = rec.mission.burnout_time_s
    i = iip.first_at(burnout + 5.0)
    assert iip.time_s[i] == TIMES[TIMES >= burnout + 5.0][0]
    assert iip.miss_m[i] == pytest.approx(_miss(float(iip.time_s[i])), abs=0.06)
    assert reh.forecasts.bodies == ("sonde", "motor")
    truth = _truth_of(d)
    assert reh.true_impact.body == "motor"
    assert reh.true_impact.latitude_deg == pytest.approx(truth["motor"][0], abs=1e-7)
    assert reh.true_landing("sonde").time_s == 12990.0
    # the range the tracker took: no range parameter, so the node's config/range.yaml
    assert [(p.kind, len(p.lonlat)) for p in reh.limits] == [("safety_area", 4),
                                                             ("destruct_line", 4)]
    assert reh.limits[0].lonlat[0] == (99.5, 39.7)           # (lon, lat)
    assert reh.range_name == "notional range" and reh.alarm_lead_time_s == 10.0
    assert "config/range.yaml" in reh.range_source and reh.notes == ()
    with pytest.raises(dataclasses.FrozenInstanceError):
        reh.iip = None


def _png_size(data: bytes) -> tuple[int, int]:
    assert data[:8] == PNG_SIGNATURE, "not a PNG"
    return struct.unpack(">II", data[16:24])


def test_the_page_has_the_rehearsal_section(rehearsed):
    d, page = rehearsed
    p = _parse(page)
    assert "rehearsal" in p.ids
    # the three figures written, valid, and in the page after the run's own
    for name in REHEARSAL_FIGURES:
        data = (d / "figures" / name).read_bytes()
        w, h = _png_size(data)
        assert 600 <= w <= 2500 and 300 <= h <= 1500, (name, w, h)
        assert 15_000 < len(data) < 1_500_000, (name, len(data))
    ours = [f.removesuffix(".png") for f in REHEARSAL_FIGURES]
    assert p.figures[-3:] == ours
    head, rows = p.tables["rehearsal-summary"]
    kv = dict((r[0], r[1]) for r in rows)
    assert kv["IIPs published (count)"] == str(TIMES.size)
    assert kv["IIPs with a position (count)"] == str(TIMES.size - 1)
    assert kv["Alarms (count)"] == str(1 + len(ALARM_T))
    assert kv["IIPs without a range-safety status (count)"] == "1"
    burnout = run_folder.read_mission(d).burnout_time_s
    t5 = float(TIMES[TIMES >= burnout + 5.0][0])
    m5 = float(f"{_miss(t5):.1f}")
    assert kv["Miss at burnout + 5 s (m)"].startswith(f"{m5:,.1f} at {t5:.1f} s, "
                                                      f"{100 * m5 / RANGE_M:.2f} %")
    m_end = float(f"{_miss(float(TIMES[-1])):.1f}")
    assert kv["Miss at the end (m)"].startswith(f"{m_end:,.1f} at {TIMES[-1]:.1f} s")
    assert kv["True impact (deg N, deg E, s since lift-off)"].startswith("the motor: ")
    head, rows = p.tables["rehearsal-forecasts"]
    by = {r[0]: dict(zip(head, r)) for r in rows}
    assert by["motor"]["First forecast (s)"] == "20.0"
    assert by["motor"]["First miss (m)"] == "400.0"
    assert by["motor"]["Last miss (m)"] == "4.0" and by["motor"]["Failed (count)"] == "1"
    assert by["sonde"]["Last miss (m)"] == f"{SONDE_MISS:,.1f}"
    assert by["sonde"]["Last status (-)"] == "held" and by["sonde"]["Held (count)"] == "3"
    # every alarm, with its time and the IIP's status (the CSV has no reason column)
    head, rows = p.tables["rehearsal-alarms"]
    assert [r[0] for r in rows] == ["0.017", *(f"{t:.3f}" for t in ALARM_T)]
    assert rows[0][1] == "below_surface" and rows[1][1] == "ok" and rows[1][3] == "no"
    assert "Reason (-)" not in head
    assert "carries no alarm reason" in page.read_text()
    for tid in ("rehearsal-summary", "rehearsal-forecasts", "rehearsal-alarms"):
        for h in p.tables[tid][0]:
            assert h in {"Value", "Body"} or ("(" in h and h.endswith(")")), (tid, h)


def test_an_alarm_reason_column_is_shown(rehearsed, tmp_path):
    d = tmp_path / "reasons"
    shutil.copytree(rehearsed[0], d)
    cols = list(csv.reader(open(d / "rehearsal.csv", newline="")))
    cols[0].append("reason")
    for r in cols[1:]:
        r.append("outside notional impact range" if r[7] == "1" else "")
    _write(d / "rehearsal.csv", cols[0], cols[1:])
    p = _parse(render_report(d))
    head, rows = p.tables["rehearsal-alarms"]
    assert head[-1] == "Reason (-)"
    assert {r[-1] for r in rows} == {"outside notional impact range"}


def test_without_the_rehearsal_there_is_no_section(rehearsed, base, tmp_path):
    d = tmp_path / "plain"
    shutil.copytree(rehearsed[0], d)
    for name in run_folder.REHEARSAL_FILES:
        (d / name).unlink()
    assert run_folder.read_run(d).rehearsal is None
    p = _parse(render_report(d))
    assert "rehearsal" not in p.ids and "rehearsal-summary" not in p.tables
    # the figures of the earlier rendering are gone with their data
    assert not any((d / "figures" / name).exists() for name in REHEARSAL_FIGURES)
    # a rehearsal without truth.csv: drawn, the true landings said to be unknown
    shutil.copy(rehearsed[0] / "rehearsal.csv", d / "rehearsal.csv")
    reh = run_folder.read_run(d).rehearsal
    assert reh.truth == () and reh.true_impact is None and reh.forecasts is None
    assert any("no truth.csv" in n for n in reh.notes)
    p = _parse(render_report(d))
    kv = dict((r[0], r[1]) for r in p.tables["rehearsal-summary"][1])
    assert kv["True impact (deg N, deg E, s since lift-off)"].startswith("not known")
    assert (d / "figures" / REHEARSAL_FIGURES[0]).is_file()
    assert not (d / "figures" / REHEARSAL_FIGURES[2]).exists()


@pytest.mark.parametrize("name, line, column, bad, message", [
    ("rehearsal.csv", 4, "miss_m", "far", r"line 4, column miss_m: expected a number, "
                                          r"got 'far'"),
    ("rehearsal.csv", 3, "alarm", "yes", r"line 3, column alarm: expected 1, 0 or empty"),
    ("rehearsal.csv", 5, "time_since_liftoff_s", "",
     r"line 5, column time_since_liftoff_s: expected a finite number"),
    ("landing_forecast.csv", 6, "miss_m", "1e", r"line 6, column miss_m: expected a number"),
    ("truth.csv", 2, "latitude_deg", "nan", r"line 2, column latitude_deg: expected a "
                                            r"finite number"),
    ("landing_forecast.csv", 3, None, None, r"line 3: 8 cells, the header has 9"),
    ("truth.csv", 1, "time_s", None, r"line 1: no column time_s"),
])
def test_a_damaged_rehearsal_file_is_refused_naming_file_line_and_column(
        rehearsed, tmp_path, name, line, column, bad, message):
    d = tmp_path / "damaged"
    shutil.copytree(rehearsed[0], d)
    rows = list(csv.reader(open(d / name, newline="")))
    if column is None:
        rows[line - 1] = rows[line - 1][:-1]                 # a cell short
    elif bad is None:
        j = rows[0].index(column)                            # the column dropped
        rows = [r[:j] + r[j + 1:] for r in rows]
    else:
        rows[line - 1][rows[0].index(column)] = bad
    _write(d / name, rows[0], rows[1:])
    with pytest.raises(run_folder.ReportError, match=_re(d / name) + ": " + message):
        render_report(d)


def _re(path: Path) -> str:
    import re
    return re.escape(str(path))


def test_the_range_file_is_the_trackers(rehearsed, tmp_path):
    """The tracker's range parameter (logs/flight_tracker.params.yaml) picks the range
    file; an ENU polygon is put on the ground at the launcher; a file that is not here is
    said, a damaged one refused."""
    d = tmp_path / "range"
    shutil.copytree(rehearsed[0], d)
    rng = tmp_path / "my_range.yaml"
    rng.write_text("name: test range\nsafety_area:\n  name: box\n  frame: enu\n"
                   "  vertices: [[-20000, -10000], [30000, -10000], [30000, 90000], "
                   "[-20000, 90000]]\nalarm_lead_time_s: 5\n")
    (d / "logs").mkdir(exist_ok=True)
    params = d / "logs" / "flight_tracker.params.yaml"
    params.write_text(f"/**:\n  ros__parameters:\n    range: {rng}\n    rocket: paper\n")
    reh = run_folder.read_run(d).rehearsal
    assert reh.range_name == "test range" and reh.alarm_lead_time_s == 5.0
    assert [p.name for p in reh.limits] == ["box"]
    # each vertex near where pyproj's geodesic from the launcher puts it: the tangent
    # plane is not the geodesic (measured: 11.4 m at 95 km, 1.2e-4 of the distance)
    from pyproj import Geod
    site = run_folder.read_mission(d).site
    for (lon, lat), (e, n) in zip(reh.limits[0].lonlat, [(-20e3, -10e3), (30e3, -10e3),
                                                         (30e3, 90e3), (-20e3, 90e3)]):
        glon, glat, _ = Geod(ellps="WGS84").fwd(site.lon_deg, site.lat_deg,
                                                math.degrees(math.atan2(e, n)),
                                                math.hypot(e, n))
        _, _, off = Geod(ellps="WGS84").inv(lon, lat, glon, glat)
        assert off < 2e-4 * math.hypot(e, n), (e, n, off)
    assert (d / "figures").is_dir() and render_report(d).is_file()
    rng.unlink()
    reh = run_folder.read_run(d).rehearsal
    assert reh.limits == () and any("is not here" in n for n in reh.notes)
    assert "is not here: no limit lines drawn" in render_report(d).read_text()
    rng.write_text("name: broken\nsafety_area:\n  vertices: [[1, 2], [3]]\n")
    with pytest.raises(run_folder.ReportError, match=_re(rng)):
        run_folder.read_run(d)


def test_the_report_reads_the_main_jobs_columns():
    """The files the report reads are the ones the main job writes, column for column."""
    for name, cols in run_folder.REHEARSAL_READ_COLUMNS.items():
        assert set(cols) <= set(_columns(name)), name
