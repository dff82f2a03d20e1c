"""Test-suite set-up: DDS stays on loopback, each graph test gets its own domain."""

from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest

# Before anything imports rclpy: no discovery beyond this machine, no inherited peers.
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.pop("ROS_STATIC_PEERS", None)

sys.path.insert(0, str(Path(__file__).parent))

import shipped_data  # noqa: E402
from harness import RosGraphHarness, release_domains  # noqa: E402
from leak_guard import GuardUnavailable, LeakGuard  # noqa: E402

ARTIFACTS = Path(__file__).resolve().parent.parent / "test-artifacts"


@pytest.fixture
def shipped_soundings() -> Path:
    """The five shipped soundings' folder; the test fails, naming a missing file."""
    shipped_data.require(*shipped_data.ALL_SOUNDINGS)
    return shipped_data.SOUNDINGS


@pytest.fixture
def shipped_nesc() -> Path:
    """The NESC check-case folder; the test fails, naming a missing file."""
    shipped_data.require(shipped_data.NESC / "README.md")
    return shipped_data.NESC


@pytest.fixture(autouse=True)
def _dds_domains():
    """The DDS domains a test takes (harness.next_domain_id) are its own until it ends:
    set up before, torn down after every other fixture of the test (its graph's)."""
    yield
    release_domains()


@pytest.fixture
def ros_graph(request, tmp_path):
    """A :class:`harness.RosGraphHarness`; its checks run when the test ends."""
    harness = RosGraphHarness(tmp_path / "logs")
    try:
        yield harness
    finally:
        problems = harness.shutdown()
        failed = getattr(request.node, "rep_call", None)
        if problems or (failed is not None and failed.failed):
            print(harness.logs())
        if problems:
            pytest.fail("graph teardown: " + "; ".join(problems), pytrace=False)


#: Under CI (``CI`` set, as ``.ci/run`` runs) a skipped test is a failure: the set-up
#: installs everything the suite needs, so a skip there hides a missing step or file.
SKIPS_FAIL = bool(os.environ.get("CI"))


@pytest.hookimpl(hookwrapper=True, tryfirst=True)
def pytest_runtest_makereport(item, call):
    outcome = yield
    rep = outcome.get_result()
    if SKIPS_FAIL and rep.skipped and not hasattr(rep, "wasxfail"):
        reason = rep.longrepr[2] if isinstance(rep.longrepr, tuple) else str(rep.longrepr)
        rep.outcome = "failed"
        rep.longrepr = f"skipped under CI, where a skip is a failure: {reason}"
    setattr(item, f"rep_{rep.when}", rep)


@pytest.fixture(scope="module")
def module_weighting_cache(tmp_path_factory):
    """A weighting-factor cache of the module's own (SOUNDING_CACHE_DIR): the module's
    first compensation computes the factors, the later ones find them cached, and no
    test reads a cache another module or an earlier run left."""
    d = tmp_path_factory.mktemp("weighting-cache")
    mp = pytest.MonkeyPatch()
    mp.setenv("SOUNDING_CACHE_DIR", str(d))
    yield d
    mp.undo()


@pytest.fixture(scope="session")
def rehearsal_run(tmp_path_factory):
    """One accelerated rehearsal of the main job (``sounding mission --rehearse``, 20
    dispersion samples), with a radar station besides the GNSS: the shipped example at
    2 Hz of flight time (the rehearsal's GNSS rate; its own 10 Hz is 200 tracks a second
    of wall time at 20x). Run once for the session: test_rehearsal.py checks it against
    the truth, test_track_replay.py replays its bag; each only reads it. (out folder,
    the station's file, the finished process)."""
    import subprocess
    from types import SimpleNamespace

    from harness import next_domain_id

    from sounding_ros.app.processes import local_dds_env
    from sounding_ros.paths import config_dir
    d = tmp_path_factory.mktemp("rehearsal")
    station = d / "radar_sw.yaml"
    station.write_text((config_dir() / "radar" / "example_station.yaml").read_text()
                       .replace("rate_hz: 10.0", "rate_hz: 2.0"))
    out = d / "run"
    r = subprocess.run([sys.executable, "-c", "from sounding_ros.app.cli import main; "
                        "raise SystemExit(main())", "mission", "--samples", "20",
                        "--rehearse", "--rehearse-radar", str(station), "--out", str(out),
                        "--timeout-s", "300"],
                       capture_output=True, text=True, timeout=500,
                       env=local_dds_env(next_domain_id()))
    return SimpleNamespace(out=out, station=station, result=r)


@pytest.fixture
def artifacts_dir(request) -> Path:
    """A folder kept after the run (test-artifacts/<test name>) for screenshots, files."""
    d = ARTIFACTS / request.node.name
    d.mkdir(parents=True, exist_ok=True)
    return d


# -- DDS leak guard ---------------------------------------------------------------------
# For the whole session, tcpdump watches every interface for RTPS packets (and packets to
# the DDS multicast groups) that do not come from loopback; any such packet fails the run
# (test/leak_guard.py says what counts and why). Without tcpdump (or root) the guard says
# so; .ci/run installs tcpdump, so CI always has it.
_guard: dict = {}


def pytest_sessionstart(session):
    if os.environ.get("PYTEST_XDIST_WORKER"):
        return      # a worker of a parallel run: the controller's guard watches for all
    pcap = Path(os.environ.get("TMPDIR", "/tmp")) / f"sounding-dds-guard-{os.getpid()}.pcap"
    try:
        guard = LeakGuard(pcap)
        guard.start()
    except GuardUnavailable as exc:
        _guard["skipped"] = str(exc)
        return
    _guard["guard"] = guard


def pytest_sessionfinish(session, exitstatus):
    guard = _guard.get("guard")
    if guard is None:
        if "skipped" in _guard:
            print(f"\nDDS leak guard not active: {_guard['skipped']}")
        return
    packets = guard.stop()
    if packets:
        print(f"\nDDS leak guard: {len(packets)} RTPS packet(s) left loopback:")
        print("\n".join(packets[:20]))
        session.exitstatus = 1
    else:
        print("\nDDS leak guard: no RTPS traffic outside loopback during the session")


# -- parallel runs (pytest-xdist, ``-n``) -------------------------------------------------
# The test command runs the suite on every core (scripts/dev.sh: ``-n auto --dist
# loadgroup``). A worker takes whole files, so that a module's fixtures are built once;
# the files that share a session fixture go to one worker together, so that it is built
# once too. Graph tests of two workers never meet: each takes DDS domains no other process
# holds (harness.next_domain_id). Files are handed out longest first (a guess from their
# marks, which only orders the work: a wrong guess costs time, never a result).
_SHARED_SESSION_FIXTURES = ("rehearsal_run",)


def _file_weight(items) -> float:
    return sum(10.0 if it.get_closest_marker("ros") else
               3.0 if it.get_closest_marker("slow") else 0.2 for it in items)


@pytest.hookimpl(tryfirst=True)   # before xdist's own, which reads the marks
def pytest_collection_modifyitems(session, config, items):
    by_file: dict[str, list] = {}
    for it in items:
        by_file.setdefault(it.nodeid.split("::", 1)[0], []).append(it)
    group = {f: ("shared-" + fx) for f, its in by_file.items() for fx in
             _SHARED_SESSION_FIXTURES if any(fx in it.fixturenames for it in its)}
    groups: dict[str, list] = {}
    for f, its in by_file.items():
        groups.setdefault(group.get(f, f), []).extend(its)
    ordered = sorted(groups.items(), key=lambda kv: -_file_weight(kv[1]))
    if os.environ.get("PYTEST_XDIST_WORKER"):
        items[:] = [it for _, its in ordered for it in its]
    for name, its in ordered:
        for it in its:
            it.add_marker(pytest.mark.xdist_group(name=name))
