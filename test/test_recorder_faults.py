"""The recorder under faults, as real processes on real DDS: kill -9, a full disk, a
restart that is replayed latched samples.

What a recording holds is read back by independent readers (mcap's own stream and
indexed readers, rosbags) as well as by the project's tools (``read_wind_bag``,
``sounding simulate --wind <bag>``, ``sounding bag-repair``).
"""

from __future__ import annotations

import subprocess
import sys
import time
import uuid

import pytest

pytestmark = [pytest.mark.ros, pytest.mark.slow]


def _stream_count(mcap_path, topic: str) -> int:
    """Messages on ``topic`` that mcap's stream reader finds before the file ends."""
    from mcap.exceptions import McapError
    from mcap.records import Channel, Message
    from mcap.stream_reader import StreamReader
    channels, n = {}, 0
    with open(mcap_path, "rb") as fh:
        try:
            for record in StreamReader(fh).records:
                if isinstance(record, Channel):
                    channels[record.id] = record.topic
                elif isinstance(record, Message) and channels.get(record.channel_id) == topic:
                    n += 1
        except (McapError, EOFError, ValueError):
            pass  # the cut last chunk
    return n


def _flood_qos():
    """Reliable with a deep history: a burst is delivered whole, none overwritten."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    return QoSProfile(depth=1000, history=HistoryPolicy.KEEP_LAST,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE)


def _wait_until(cond, timeout: float, what: str):
    deadline = time.monotonic() + timeout
    while True:
        value = cond()
        if value:
            return value
        if time.monotonic() > deadline:
            raise TimeoutError(f"timed out after {timeout} s waiting for {what}")
        time.sleep(0.05)


def _cli(*args, env=None, timeout=240):
    return subprocess.run([sys.executable, "-c", "from sounding_ros.app.cli import main; "
                           "raise SystemExit(main())", *args], capture_output=True,
                          text=True, timeout=timeout, env=env)


#: the MCAP magic, first and last 8 bytes of a file (mcap.dev/spec: "Magic")
MCAP_MAGIC = b"\x89MCAP0\r\n"


def test_a_kill_9_recording_is_read_and_repaired_by_our_own_tools(ros_graph, tmp_path):
    from mcap.exceptions import RecordLengthLimitExceeded
    from mcap.reader import make_reader
    from rosbags.highlevel import AnyReader
    from sounding_ros_interfaces.msg import Status

    from sounding_ros.io.bags import read_wind_bag
    bag = tmp_path / "bag"
    rec = ros_graph.start("mission_recorder", name="mission_recorder",
                          params={"output": str(bag), "chunk_size_bytes": 2048})
    ros_graph.start("wind_profile_publisher", name="wind_profile_publisher",
                    params={"wind": "profile_b"})
    from sounding_ros.ros.qos import STATUS
    # the wind is in the recorder before the flood: the flood's chunks push it to disk
    rec_status = ros_graph.probe.subscribe(Status, "/mission_recorder/status", STATUS)
    ros_graph.take(rec_status, timeout=30, where=lambda m: "/wind/profile (1)" in m.message)
    pub = ros_graph.probe.publisher(Status, "/flood", _flood_qos())
    ros_graph.probe.wait_for_subscribers("/flood", timeout=30)
    for i in range(400):
        pub.publish(Status(node="flood", state=f"n{i}", message="x" * 100))
    mcap = _wait_until(lambda: next(bag.glob("*.mcap"), None), 30, "the MCAP file")
    # wait on the file itself: the complete chunks hold nearly all 400
    _wait_until(lambda: _stream_count(mcap, "/flood") >= 350, 30, "350 recorded messages")
    rec.kill()
    rec.expected_returncodes = (-9,)
    assert not (bag / "metadata.yaml").exists()
    on_disk = _stream_count(mcap, "/flood")
    # the cut file starts as an MCAP file and has no ending: not the closing magic
    # (the MCAP spec: a file is its magic, records, then a footer and the magic again)
    data = mcap.read_bytes()
    assert data[:8] == MCAP_MAGIC and data[-8:] != MCAP_MAGIC
    # ... so mcap's indexed reader, which starts from the footer, refuses it. It reads
    # the footer 37 bytes (footer and magic) before the end; the recorder writes whole
    # records unbuffered, so the file ends with a chunk (its last bytes message data)
    # or a chunk's message index (timestamps and offsets), whose bytes there read as
    # a record length beyond the reader's 4 GiB limit
    with open(mcap, "rb") as fh, pytest.raises(RecordLengthLimitExceeded,
                                               match=r"record has length \d+ that exceeds"):
        list(make_reader(fh).iter_messages())
    # ... our reader takes the wind from it and says what it is
    found = read_wind_bag(bag)
    assert len(found) == 1 and len(found[0][1].wind.altitude_m) > 10
    assert any("no metadata.yaml" in r for r in found[0][1].remarks)
    r = _cli("simulate", "--wind", str(bag), "--stop", "apogee", env=ros_graph.env)
    assert r.returncode == 0, r.stderr
    assert "no metadata.yaml" in r.stdout + r.stderr
    # the repaired copy opens in every reader, with every message the file held whole
    r = _cli("bag-repair", str(bag), env=ros_graph.env)
    assert r.returncode == 0, r.stderr
    fixed = tmp_path / "bag-repaired"
    with open(fixed / "bag-repaired_0.mcap", "rb") as fh:
        reader = make_reader(fh)
        assert reader.get_summary() is not None
        flood = sum(1 for _, ch, _ in reader.iter_messages(topics=["/flood"]))
    assert flood == on_disk
    with AnyReader([fixed]) as reader:
        conns = [c for c in reader.connections if c.topic == "/flood"]
        assert sum(1 for _ in reader.messages(connections=conns)) == on_disk


def test_messages_lost_before_the_recorder_got_them_are_counted_and_kept_known(
        ros_graph, tmp_path):
    """A recorder frozen (SIGSTOP, as a starved process; for less than the 3 s discovery
    lease) through a burst from a keep-last-1 writer cannot be given what the writer no
    longer holds. DDS tells it so (sample-lost status): every message of the burst is
    either in the recording or counted lost -- the two add up to what was published --
    and the count is on ~/status, in the file (an MCAP metadata record), in
    metadata.yaml, in what our reader says of the file and in a repaired copy."""
    import json
    import os
    import signal

    import yaml
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    from sounding_ros_interfaces.msg import Status

    from sounding_ros.io.recording import read_recording, recorder_counts, repair_recording
    from sounding_ros.ros.qos import STATUS
    bag = tmp_path / "bag"
    rec = ros_graph.start("mission_recorder", name="mission_recorder",
                          params={"output": str(bag)})
    pub = ros_graph.probe.publisher(Status, "/burst", QoSProfile(
        depth=1, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.VOLATILE))
    rec_status = ros_graph.probe.subscribe(Status, "/mission_recorder/status", STATUS)
    # one message in, so the recorder has subscribed and matched before the burst
    ros_graph.probe.wait_for_subscribers("/burst", timeout=30)
    pub.publish(Status(node="burst", state="first"))
    ros_graph.recorded({"/burst": 1})

    def counts(m):
        says = recorder_counts(m.message)
        return says.received.get("/burst", 0), says.lost.get("/burst", 0)

    def frozen_burst() -> int:
        """Up to 3000 messages, but for at most 1.5 s of publishing, so that the recorder
        stays frozen well under the 3 s lease on a slow or loaded machine too (a keep-
        last-1 writer loses samples to a frozen reader once the reader's receive buffers
        are full; the count sent is what the accounting below checks)."""
        n, burst_s = 0, 1.5
        os.kill(rec.pid, signal.SIGSTOP)
        t0 = time.monotonic()
        try:
            while n < 3000 and time.monotonic() - t0 < burst_s:
                pub.publish(Status(node="burst", state=f"n{n}", message="x" * 10_000))
                n += 1
            time.sleep(0.3)
        finally:
            os.kill(rec.pid, signal.SIGCONT)
        frozen_s = time.monotonic() - t0
        assert frozen_s < 2.5, f"frozen {frozen_s:.1f} s: near the lease, the test says nothing"
        return n

    # Every message of each burst is accounted for, recorded or lost. A burst can lose
    # nothing: a clean-clone pass (25 Dec) saw one whose writes took a second each, 2
    # sent and both held in the reader's buffers (the writer's cause not found; a
    # loopback experiment saw it in 2 of 12 bursts, each in a process of its own, and in
    # none of 54 bursts repeated in one: bench/RESULTS.md, 25 Dec afternoon). So the
    # bursts go on, each accounted, until one has lost messages, up to ``rounds`` of
    # them: a burst at speed sends 3000 of 10 kB, and the reader's buffers held 51-184
    # of them in that experiment.
    rounds, sent, lost = 5, 1, 0
    for _ in range(rounds):
        sent += frozen_burst()
        last = ros_graph.take(rec_status, timeout=60,
                              where=lambda m: sum(counts(m)) >= sent)
        held, lost = counts(last)
        assert held + lost == sent, (held, lost, sent)
        if lost:
            break
    assert lost > 0, f"{rounds} frozen bursts ({sent} messages) lost none"
    assert last.level == Status.WARN
    assert rec.stop() == 0
    assert "LOST before they were received: /burst (%d)" % lost in rec.log()
    assert yaml.safe_load((bag / "metadata.yaml").read_text())[
        "rosbag2_bagfile_information"]["custom_data"] == {
            "sounding_ros.messages_lost": json.dumps({"/burst": lost})}
    got = read_recording(next(bag.glob("*.mcap")))
    assert got.lost == {"/burst": lost}
    assert any(f"{lost} messages were lost before it received them: /burst ({lost})" in x
               for x in got.notes), got.notes
    ch = next(c.id for c in got.channels.values() if c.topic == "/burst")
    assert sum(1 for m in got.messages if m.channel_id == ch) == held
    from rosbags.highlevel import AnyReader  # and rosbags still opens the bag
    with AnyReader([bag]) as reader:
        assert [c.msgcount for c in reader.connections if c.topic == "/burst"] == [held]
    fixed = repair_recording(bag, tmp_path / "fixed")
    assert read_recording(next((tmp_path / "fixed").glob("*.mcap"))).lost == {
        "/burst": lost}
    assert not any("lost" in x for x in fixed.notes), fixed.notes
    assert fixed.lost == {"/burst": lost} and f"/burst ({lost})" in fixed.describe()


def _mount_small(tmp_path, size: str):
    import os
    if os.geteuid() != 0:
        pytest.fail("the full-disk tests mount a tmpfs: run as root (CI is)")
    d = tmp_path / f"small-{uuid.uuid4().hex[:6]}"
    d.mkdir()
    subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(d)],
                   check=True)
    return d


@pytest.fixture
def small_disk(tmp_path):
    """A 1 MiB tmpfs of the test's own (root only; CI runs as root)."""
    d = _mount_small(tmp_path, "1m")
    try:
        yield d
    finally:
        subprocess.run(["umount", "-l", str(d)], capture_output=True)


def test_a_full_disk_stops_the_recording_with_a_clear_error_and_a_readable_file(
        ros_graph, small_disk):
    from mcap.reader import make_reader
    from sounding_ros_interfaces.msg import Status

    from sounding_ros.io.recording import read_recording
    from sounding_ros.ros.qos import STATUS
    bag = small_disk / "bag"
    ros_graph.expect_errors("mission_recorder", r"recording stopped: cannot write")
    status = ros_graph.probe.subscribe(Status, "/mission_recorder/status", STATUS)
    rec = ros_graph.start("mission_recorder", name="mission_recorder",
                          params={"output": str(bag), "chunk_size_bytes": 4096})
    ros_graph.take(status, timeout=30, where=lambda m: m.state == "recording")
    pub = ros_graph.probe.publisher(Status, "/flood", _flood_qos())
    ros_graph.probe.wait_for_subscribers("/flood", timeout=30)
    sent = 0
    failed = None
    deadline = time.monotonic() + 60
    while failed is None and time.monotonic() < deadline:
        for _ in range(10):             # ~20 KB a message: 1 MiB fills after about 50
            pub.publish(Status(node="flood", state=f"n{sent}", message="y" * 20000))
            sent += 1
        try:
            failed = ros_graph.probe.take(status, timeout=0.2,
                                          where=lambda m: m.state == "write_failed")
        except TimeoutError:
            pass
    assert failed is not None, f"no write_failed status after {sent} messages"
    assert failed.level == Status.ERROR
    assert "No space left on device" in failed.message and str(bag) in failed.message
    assert rec.running()               # it stays up and says so
    ros_graph.take(status, timeout=5, where=lambda m: m.state == "write_failed")
    rec.signal(2)
    assert rec.popen.wait(20) == 1          # its job failed: said in its exit status too
    rec.expected_returncodes = (1,)
    mcap = next(bag.glob("*.mcap"))
    # closed at its last complete chunk: mcap reads it (linearly, no summary) ...
    with open(mcap, "rb") as fh:
        reader = make_reader(fh)
        n_mcap = sum(1 for _, ch, _ in reader.iter_messages() if ch.topic == "/flood")
    assert 10 < n_mcap < sent
    # ... and so does ours, with nothing missing between the two
    got = read_recording(mcap)
    assert got.scan.closed
    assert sum(1 for m in got.messages if got.channels[m.channel_id].topic == "/flood") \
        == n_mcap


def test_a_restarted_recorder_keeps_the_publish_times_of_replayed_samples(ros_graph,
                                                                          tmp_path):
    """Latched samples (the wind, the simulation's service events) replayed to a recorder
    started later keep the time they were published; only their log time is new."""
    from sounding_ros_interfaces.srv import SimulateTrajectory

    from sounding_ros.io.recording import iter_messages, read_recording
    from sounding_ros.ros.qos import SIMULATE_SERVICE
    ros_graph.start("wind_profile_publisher", name="wind_profile_publisher",
                    params={"wind": "profile_a"})
    ros_graph.start("trajectory_simulator", name="trajectory_simulator")
    from sounding_ros.env.site import LaunchSite
    from sounding_ros.io.winds import load_wind
    from sounding_ros.ros.convert import wind_to_msg
    req = SimulateTrajectory.Request(elevation_deg=85.0, azimuth_deg=0.0, ascent_only=True,
                                     wind=wind_to_msg(load_wind("profile_a"), LaunchSite()))
    t_call = time.time_ns()
    resp = ros_graph.probe.call(SimulateTrajectory, SIMULATE_SERVICE, req, timeout=120)
    assert resp.success
    time.sleep(1.0)                 # a gap: the recorder starts a second later
    t_start = time.time_ns()
    bag = tmp_path / "late"
    # 1 KiB chunks: each of these samples (a few KiB) completes a chunk on arrival, so
    # the growing file shows it
    rec = ros_graph.start("mission_recorder", name="mission_recorder",
                          params={"output": str(bag), "chunk_size_bytes": 1024})
    mcap = bag / "late_0.mcap"
    want = {"/wind/profile", "/trajectory/simulate/_service_event"}

    def replayed():
        rows = {}
        try:
            for topic, _, m in iter_messages(read_recording(mcap)):
                rows.setdefault(topic, m)
        except ValueError:
            return None
        return rows if want <= set(rows) else None
    rows = _wait_until(replayed, 30, "the replayed samples in the recording")
    rec.signal(2)
    assert rec.popen.wait(20) == 0
    for topic in want:
        m = rows[topic]
        assert m.log_time_ns >= t_start, topic
        assert m.publish_time_ns < t_start, (topic, m.publish_time_ns, t_start)
    assert rows["/trajectory/simulate/_service_event"].publish_time_ns >= t_call


@pytest.mark.parametrize("size", ["100k", "2m"])
def test_the_main_job_on_a_full_disk_says_what_it_could_not_write(tmp_path, size):
    """--out on a small disk: the main job prints its results, names each file it could
    not write and exits 1; no traceback, no truncated file, a readable recording."""
    import csv
    import re

    from harness import next_domain_id
    from mcap.reader import make_reader

    from sounding_ros.app.processes import local_dds_env
    from sounding_ros.io.recording import read_recording
    disk = _mount_small(tmp_path, size)
    try:
        out = disk / "run"
        env = local_dds_env(next_domain_id())
        r = _cli("mission", "--samples", "20", "--out", str(out), "--timeout-s", "300",
                 env=env, timeout=400)
        text = r.stdout + r.stderr
        assert r.returncode == 1, text[-3000:]
        assert "LAUNCH SOLUTION" in r.stdout and "LANDING DISPERSION" in r.stdout
        assert "No space left on device" in text, text[-3000:]
        # which file meets the full disk first varies (the logs, the bag, the report
        # files race for it); each one that does is named
        assert f"cannot write {out}/" in text, text[-3000:]
        # and the recording's fate is said, whichever way the race went. The recorder
        # exits 1 exactly when one of its MCAP writes failed, and then it has sealed
        # the file at its last complete chunk (a footer without a summary); otherwise
        # it finished it with its summary. A recording the job calls incomplete is one
        # whose write failed: each such verdict (at most one, and only with the exit
        # 1) is the recorder's own message, naming the bag's file and the full disk
        closed = re.findall(r"recording closed \((cleanly|exit -?\d+)\)", text)
        assert len(closed) == 1 and closed[0] in ("cleanly", "exit 1"), text[-3000:]
        with open(next((out / "bag").glob("*.mcap")), "rb") as fh:
            sealed = make_reader(fh).get_summary() is None
        assert sealed == (closed[0] == "exit 1"), (closed, sealed)
        verdicts = re.findall(r"RECORDING INCOMPLETE: ([^\n]*)", text)
        assert len(verdicts) <= int(sealed), verdicts
        assert all(v.startswith(f"recording stopped: cannot write "
                                f"{out / 'bag' / 'bag_0.mcap'}: No space left")
                   for v in verdicts), verdicts
        logs = "".join(p.read_text(errors="replace") for p in (out / "logs").glob("*.log"))
        assert "Traceback" not in text + logs
        assert not list(out.rglob("*.part")), list(out.rglob("*.part"))
        for f in out.rglob("*.csv"):             # each CSV there is whole
            rows = list(csv.reader(f.open(newline="")))
            assert rows and len({len(row) for row in rows}) == 1, f
        rec = read_recording(next((out / "bag").glob("*.mcap")))
        assert rec.scan.closed and rec.messages
        with open(rec.path, "rb") as fh:
            assert sum(1 for _ in make_reader(fh).iter_messages()) == len(rec.messages)
    finally:
        subprocess.run(["umount", "-l", str(disk)], capture_output=True)
