"""The bad-input corpus: every family of input a user or a peer can get wrong.

Families: rocket files, wind files and soundings, bags, command-line options, wind
messages, service requests, node parameters and watched files. Each case ends in an
error that names the file, the field or the option, and the offending value -- at once,
in little memory -- or, for damaged-but-usable input, in a result that says what was
dropped. None may give a traceback, a hang or a silent success. (test_bad_inputs.py
holds the cases that need more than one line to set up: alias bombs, damaged
soundings, ...)

Time and memory are measured per case in a fresh process of its own
(``bad_input_child.run_case``; the CLI cases are processes already): a peak measured in
the pytest process could not fail once that process had peaked higher.
"""

from __future__ import annotations

import math
import subprocess
import sys
import time
from pathlib import Path

import pytest
from bad_input_child import GROWTH_LIMIT_MB, LIMIT_S, run_case

from sounding_ros.vehicle.rocket import ROCKETS_DIR

ROOT = Path(__file__).resolve().parent.parent
PAPER = (ROCKETS_DIR / "paper.yaml").read_text()


def _refused(kind: str, arg, error: str) -> str:
    """Run one case in its own process: it must raise ``error`` (a class name of the
    exception's MRO) at once and in little memory; its message."""
    res = run_case(kind, arg)
    assert res["error"] is not None, f"{kind} {arg}: no error (a silent success)"
    assert error in res["error"], res
    assert res["elapsed_s"] < LIMIT_S, res
    assert res["growth_mb"] < GROWTH_LIMIT_MB, res
    return res["message"]


def test_the_memory_measure_sees_what_a_case_allocates():
    """The measure of each case is its own: 48 MiB touched in a fresh process show as
    about 48 MiB of growth, whatever this process's own peak (which the old in-process
    ru_maxrss measure compared against, and could never exceed once it had peaked)."""
    big = run_case("allocate", 48)
    assert 44.0 < big["growth_mb"] < 60.0, big
    assert big["growth_mb"] > GROWTH_LIMIT_MB        # the bound would fail such a case
    small = run_case("allocate", 1)
    assert small["growth_mb"] < 4.0, small


# -- rocket files ------------------------------------------------------------------------
# (name, (old, new) replaced in the paper rocket's file -- or a list of such pairs --,
# substrings the error must hold: the field and the offending value)
PARACHUTE_REEFING = ("    k_s: 0.08333", "    k_s: 0.08333\n    reefing:\n"
                     "      - {drag_area_ratio: 0.5, disreef_time_s: 1.0}\n"
                     "      - {drag_area_ratio: 0.2, disreef_time_s: 2.0}")
ROCKET_CASES = [
    ("missing field", ("  diameter_m: 0.20\n", ""), ["geometry.diameter_m", "missing"]),
    ("misspelt field", ("  diameter_m: 0.20", "  diamter_m: 0.20"),
     ["geometry.diameter_m", "'diamter_m'"]),
    ("negative mass", ("burnout_kg: 70.0", "burnout_kg: -5.0"),
     ["mass.burnout_kg", "-5.0"]),
    ("text for a number", ("diameter_m: 0.20", "diameter_m: wide"),
     ["geometry.diameter_m", "'wide'", "number"]),
    ("true for a number", ("diameter_m: 0.20", "diameter_m: true"),
     ["geometry.diameter_m", "True"]),
    ("NaN", ("length_m: 3.15", "length_m: .nan"), ["geometry.length_m", "nan"]),
    ("infinity", ("length_m: 3.15", "length_m: .inf"), ["geometry.length_m", "inf"]),
    ("not YAML", ("geometry:", "geometry: [unclosed"),
     ["not valid YAML", "line 15", "geometry: [unclosed"]),
    ("Mach not increasing", ("mach: [0.0, 0.5, 0.8,", "mach: [0.0, 0.8, 0.5,"),
     ["aerodynamics.mach", "[0.0, 0.8, 0.5,", "increase"]),
    ("burnout above lift-off", ("burnout_kg: 70.0", "burnout_kg: 170.0"),
     ["mass.burnout_kg", "170.0", "151.0"]),
    ("thrust curve one short", ("thrust_n: [0.0, 15600.0,", "thrust_n: [15600.0,"),
     ["motor.thrust_n", "[15600.0, 17110.0,", "needs 9 values"]),
    ("negative thrust", ("thrust_n: [0.0, 15600.0,", "thrust_n: [0.0, -15600.0,"),
     ["motor.thrust_n[1]", "-15600.0"]),
    ("times not increasing", ("time_s:   [0.0, 0.16, 0.44,", "time_s:   [0.0, 0.44, 0.16,"),
     ["motor.time_s", "[0.0, 0.44, 0.16,", "increase"]),
    ("CM outside the body", ("cm_liftoff_from_nose_m: 1.80", "cm_liftoff_from_nose_m: 9.0"),
     ["mass.cm_liftoff_from_nose_m", "9.0", "3.15"]),
    ("negative inertia", ("{xx: 0.75, yy: 118.0", "{xx: -0.75, yy: 118.0"),
     ["mass.inertia_liftoff_kgm2.xx", "-0.75"]),
    ("negative rail", ("  length_m: 6.0", "  length_m: -6.0"), ["rail.length_m", "-6.0"]),
    ("no canopy", ("nominal_diameter_m: 5.0", "nominal_diameter_m: 0.0"),
     ["recovery.parachute.nominal_diameter_m", "0.0"]),
    ("unknown trigger", ("trigger: dynamic_pressure", "trigger: whenever"),
     ["recovery.separation.trigger", "'whenever'", "apogee"]),
    ("list for a number", ("drag_coefficient: 0.75", "drag_coefficient: [1, 2]"),
     ["recovery.parachute.drag_coefficient", "[1, 2]"]),
    ("propellant that does not add up", ("propellant_mass_kg: 81.0",
                                         "propellant_mass_kg: 200.0"),
     ["motor.propellant_mass_kg", "200.0", "81 kg"]),
    ("negative nozzle area", ("nozzle_exit_area_m2: 0.018", "nozzle_exit_area_m2: -0.018"),
     ["motor.nozzle_exit_area_m2", "-0.018"]),
    ("unknown field", ("  misalignment_deg: 0.0", "  misalignment_deg: 0.0\n  colour: red"),
     ["motor.colour", "'red'", "unknown field"]),
    ("top level a list", None, ["top level must be a mapping", "not a list", "[1, 2]"]),
    # a propellant mass in g written as kg (and the masses to match): 2x10^7 s of
    # specific impulse, which no chemical rocket delivers
    ("a propellant mass of 1 g", [("burnout_kg: 70.0", "burnout_kg: 150.999"),
                                  ("propellant_mass_kg: 81.0", "propellant_mass_kg: 0.001")],
     ["motor.propellant_mass_kg = 0.001", "specific impulse of 19,454,278 s", "190,781 N s",
      "no chemical rocket"]),
    # a thrust curve in lbf read as N, at x 4.45 -- the whole motor, so the masses add up
    ("thrust in lbf", ("thrust_scale: 1.0", "thrust_scale: 4.448"),
     ["motor.propellant_mass_kg = 81.0", "specific impulse of 1,068 s"]),
    # a canopy that shrinks as it disreefs
    ("reefing that shrinks", PARACHUTE_REEFING,
     ["recovery.parachute.reefing[1].drag_area_ratio = 0.2", "reefing[0].drag_area_ratio = "
      "0.5", "grows"]),
    ("reefing stages at one time", (PARACHUTE_REEFING[0], PARACHUTE_REEFING[1].replace(
        "0.2, disreef_time_s: 2.0", "0.8, disreef_time_s: 1.0")),
     ["recovery.parachute.reefing[1].disreef_time_s = 1.0", "repeats reefing[0]"]),
]


@pytest.mark.parametrize("name,edit,expect", ROCKET_CASES, ids=[c[0] for c in ROCKET_CASES])
def test_rocket_file(tmp_path, name, edit, expect):
    f = tmp_path / "rocket.yaml"
    if edit is None:
        f.write_text("- 1\n- 2\n")
    else:
        text = PAPER
        for old, new in (edit if isinstance(edit, list) else [edit]):
            assert old in text, old
            text = text.replace(old, new, 1)
        f.write_text(text)
    msg = _refused("rocket", f, "ConfigError")
    assert msg.startswith(str(f)), msg
    for part in expect:
        assert part in msg, (part, msg)
    assert "np.float64" not in msg


# -- wind files and soundings ------------------------------------------------------------
LAYER = "source: file\nlayers:\n  - {{altitude_m: {alt}, {wind}}}\n"
WIND_CASES = [
    ("no layers", "w.yaml", "source: file\nlayers: []\n", ["layers = []", "no layers"]),
    ("a repeated altitude", "w.yaml", "source: file\nlayers:\n"
     "  - {altitude_m: 1000, east_mps: 1, north_mps: 1}\n"
     "  - {altitude_m: 1000, east_mps: 2, north_mps: 1}\n",
     ["layer 1", "altitude_m = 1000 m", "repeats layer 0"]),
    ("text for a wind", "w.yaml", LAYER.format(alt=1000, wind="east_mps: fast, north_mps: 1"),
     ["layers[0].east_mps", "'fast'"]),
    ("NaN wind", "w.yaml", LAYER.format(alt=1000, wind="east_mps: .nan, north_mps: 1"),
     ["layer 0", "east_mps = nan"]),
    ("NaN north wind", "w.yaml", LAYER.format(alt=1000, wind="east_mps: 1, north_mps: .nan"),
     ["layer 0", "north_mps = nan"]),
    ("500 m/s", "w.yaml", LAYER.format(alt=1000, wind="east_mps: 500, north_mps: 1"),
     ["layer 0", "east_mps, north_mps = 500.0, 1.0", "500.0 m/s", "implausible"]),
    ("60 m/s up", "w.yaml",
     LAYER.format(alt=1000, wind="east_mps: 5, north_mps: 1, up_mps: 60"),
     ["layer 0", "up_mps = 60.0", "implausible"]),
    ("5 km below sea level", "w.yaml",
     LAYER.format(alt=-5000, wind="east_mps: 5, north_mps: 1"),
     ["layer 0", "altitude_m = -5000 m"]),
    ("direction 400 deg", "w.yaml",
     LAYER.format(alt=1000, wind="speed_mps: 3, direction_from_deg: 400"),
     ["direction_from_deg", "400"]),
    ("negative speed", "w.yaml",
     LAYER.format(alt=1000, wind="speed_mps: -3, direction_from_deg: 40"),
     ["speed_mps", "-3"]),
    ("both wind forms", "w.yaml",
     LAYER.format(alt=1000, wind="east_mps: 5, speed_mps: 3, direction_from_deg: 10"),
     ["layer 0", "both", "east_mps = 5.0", "speed_mps = 3.0"]),
    ("layers a mapping", "w.yaml", "source: file\nlayers: {a: 1}\n",
     ["layers = {'a': 1}", "list"]),
    ("empty YAML", "w.yaml", "", ["layers", "missing"]),
    ("CSV header only", "w.csv", "altitude_m,east_mps,north_mps\n",
     ["layers = []", "no layers"]),
    ("CSV text cell", "w.csv", "altitude_m,east_mps,north_mps\n1000,abc,2\n",
     ["data row 1", "east_mps", "'abc'"]),
    ("CSV NaN cell", "w.csv", "altitude_m,east_mps,north_mps\n1000,nan,2\n",
     ["layer 0", "east_mps = nan"]),
    ("CSV unknown column", "w.csv", "height_ft,u,v\n1,2,3\n",
     ["'height_ft'", "altitude_m"]),
    ("empty file", "w.txt", "", ["empty"]),
    ("Wyoming header without rows", "w.txt",
     "72357 OUN Norman Observations at 12Z 22 Dec 2018\n" + "-" * 77 + "\n"
     "   PRES   HGHT   TEMP   DWPT   RELH   MIXR   DRCT   SKNT   THTA   THTE   THTV\n"
     "    hPa     m      C      C      %    g/kg    deg   knot     K      K      K \n"
     + "-" * 77 + "\n", ["no data rows"]),
    ("SPC without a table", "w.txt", "%TITLE%\n OAX   140616/1900\n\n%END%\n",
     ["unrecognised sounding format"]),
    ("prose", "w.txt", "hello\nworld\n1 2 3\n", ["unrecognised sounding format"]),
    ("UTF-16 text", "w.csv", None, ["UTF-16", "byte-order mark ff fe", "UTF-8"]),
    ("UTF-16 sounding", "w.txt", None, ["UTF-16", "byte-order mark ff fe"]),
    ("binary", "w.yaml", b"\x00\x01\x02\xff" * 300, ["not a text file", "byte 3, 0xff"]),
]


@pytest.mark.parametrize("name,fname,text,expect", WIND_CASES,
                         ids=[c[0] for c in WIND_CASES])
def test_wind_file(tmp_path, name, fname, text, expect):
    f = tmp_path / fname
    if text is None:     # a wind CSV saved as UTF-16 (with its byte-order mark)
        f.write_bytes("altitude_m,east_mps,north_mps\n1000,1,2\n".encode("utf-16"))
    elif isinstance(text, bytes):
        f.write_bytes(text)
    else:
        f.write_text(text)
    msg = _refused("wind", f, "WindError")
    assert str(f) in msg, msg
    for part in expect:
        assert part in msg, (part, msg)


@pytest.mark.parametrize("what", ["no such name", "a folder"])
def test_wind_source_that_is_not_there(tmp_path, what):
    src = "no_such_wind" if what == "no such name" else str(tmp_path)
    msg = _refused("wind", src, "WindError")
    assert src in msg, msg
    if what == "no such name":
        assert "wind = 'no_such_wind'" in msg and "profile_a" in msg, msg   # the built-ins
    else:
        assert "not a rosbag2 folder" in msg, msg


# -- bags ---------------------------------------------------------------------------------

def _bag_case(tmp_path, name):
    if name == "text called .mcap":
        p = tmp_path / "x.mcap"
        p.write_text("not mcap")
        return p, ["not an MCAP file"]
    if name == "empty .mcap":
        p = tmp_path / "x.mcap"
        p.write_bytes(b"")
        return p, ["not an MCAP file"]
    if name == "metadata.yaml not rosbag2":
        p = tmp_path / "bag"
        p.mkdir()
        (p / "metadata.yaml").write_text("hello: world\n")
        return p, ["cannot read the bag", "rosbag2_bagfile_information"]   # the field
    if name == "metadata lists a missing file":
        p = tmp_path / "bag"
        p.mkdir()
        (p / "metadata.yaml").write_text("rosbag2_bagfile_information:\n  "
                                         "storage_identifier: mcap\n  "
                                         "relative_file_paths: [gone_0.mcap]\n")
        return p, ["gone_0.mcap", "missing"]
    if name == "garbage ROS 1 bag":
        p = tmp_path / "x.bag"
        p.write_text("#ROSBAG V2.0\ngarbage")
        return p, ["cannot read the bag", "Header could not be read"]     # what is wrong
    if name == "empty folder":
        p = tmp_path / "bag"
        p.mkdir()
        return p, ["not a rosbag2 folder"]
    if name == "no wind topic":
        from mcap.writer import Writer
        p = tmp_path / "other.mcap"
        with open(p, "wb") as fh:
            w = Writer(fh)
            w.start(profile="ros2")
            sid = w.register_schema("std_msgs/msg/String", "ros2msg", b"string data\n")
            cid = w.register_channel("/chatter", "cdr", sid)
            w.add_message(cid, log_time=1, publish_time=1, data=b"\0\1\0\0\1\0\0\0\0")
            w.finish()
        return p, ["/chatter (std_msgs/msg/String)", "no sounding_ros_interfaces"]
    raise AssertionError(name)


BAG_CASES = ["text called .mcap", "empty .mcap", "metadata.yaml not rosbag2",
             "metadata lists a missing file", "garbage ROS 1 bag", "empty folder",
             "no wind topic"]


@pytest.mark.parametrize("name", BAG_CASES)
def test_bag(tmp_path, name):
    path, expect = _bag_case(tmp_path, name)
    msg = _refused("bag", path, "WindError")
    assert str(path) in msg, msg
    for part in expect:
        assert part in msg, (part, msg)


# -- command-line options -----------------------------------------------------------------
# Each runs the CLI as a separate process whose own peak memory is printed last.
_DRIVER = ("import resource, sys\n"
           "from sounding_ros.app.cli import main\n"
           "try:\n"
           "    rc = main(sys.argv[1:])\n"
           "except SystemExit as e:\n"
           "    rc = e.code\n"
           "print(f'PEAK_RSS_MB={resource.getrusage(resource.RUSAGE_SELF).ru_maxrss/1024:.0f}',"
           " file=sys.stderr)\n"
           "sys.exit(rc)\n")
#: everything a sub-command imports before it can refuse an input (the CLI's modules,
#: the simulator, the planners, rclpy for echo): the baseline of a CLI process's peak
_IMPORTS = ("import resource, sounding_ros.app.cli, sounding_ros.app.options, "
            "sounding_ros.app.dispersion_cmd, sounding_ros.app.report_cmd, "
            "sounding_ros.app.echo, sounding_ros.sim.mission, "
            "sounding_ros.planning.compensation, sounding_ros.planning.dispersion, "
            "sounding_ros.ros.schemas, rclpy; "
            "print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024)")


@pytest.fixture(scope="module")
def cli_peak_limit_mb() -> float:
    """A CLI process that refuses an input may peak at its imports' own peak (measured
    here, once, in a process that imports them all) plus what refusing an input may
    take (GROWTH_LIMIT_MB, bad_input_child); not at a fixed figure that an import more
    or less would move."""
    r = subprocess.run([sys.executable, "-c", _IMPORTS], capture_output=True, text=True,
                       timeout=120, cwd=ROOT, check=True)
    return float(r.stdout.split()[-1]) + GROWTH_LIMIT_MB


CLI_CASES = [  # (args, exit code, substrings of stderr: the option and the value)
    (["simulate", "--elevation-deg", "95"], 2, ["--elevation-deg", "95.0", "(0, 90]"]),
    (["simulate", "--elevation-deg", "nan"], 2, ["--elevation-deg", "'nan'", "finite"]),
    (["simulate", "--azimuth-deg", "1e300"], 2, ["--azimuth-deg", "1e+300"]),
    (["simulate", "--rtol", "0"], 2, ["--rtol", "0.0"]),
    (["simulate", "--rtol", "abc"], 2, ["--rtol", "'abc'", "not a number"]),
    (["simulate", "--q-pa", "-5"], 2, ["--q-pa", "-5.0"]),
    (["simulate", "--q-pa", "10", "inf"], 2, ["--q-pa", "'inf'"]),
    (["simulate", "--separation-time-s", "-3"], 2, ["--separation-time-s", "-3.0"]),
    (["simulate", "--separation-q-pa", "0"], 2, ["--separation-q-pa", "0.0"]),
    (["simulate", "--separation-altitude-m", "nan"], 2, ["--separation-altitude-m", "'nan'"]),
    (["simulate", "--json", "/nonexistent/dir/x.json"], 2,
     ["--json", "/nonexistent/dir", "does not exist"]),
    (["simulate", "--json", "/tmp"], 2, ["--json", "/tmp", "folder"]),
    (["simulate", "--history", "/nonexistent/h.csv"], 2, ["--history", "/nonexistent"]),
    (["simulate", "--rocket", "no_such_rocket"], 2, ["rocket = 'no_such_rocket'", "calisto"]),
    (["simulate", "--wind", "no_such_wind"], 2, ["wind = 'no_such_wind'", "profile_a"]),
    (["simulate", "--above-top", "nonsense"], 2, ["--above-top", "'nonsense'"]),
    (["simulate", "--earth", "mars"], 2, ["--earth", "'mars'"]),
    (["compensate", "--target-q-pa", "-1"], 2, ["--target-q-pa", "-1.0"]),
    (["compensate", "--target-altitude-m", "nan"], 2, ["--target-altitude-m", "'nan'"]),
    (["compensate", "--nominal-elevation-deg", "100"], 2,
     ["--nominal-elevation-deg", "100.0"]),
    (["compensate", "--json", "/nonexistent/c.json"], 2, ["--json", "/nonexistent"]),
    (["compensate", "--max-tilt-deg", "85"], 2, ["--max-tilt-deg", "85.0", "(0, 80]"]),
    (["dispersion", "--samples", "0"], 2, ["--samples", "0", "20,000"]),
    (["dispersion", "--samples", "10000000"], 2, ["--samples", "10000000"]),
    (["dispersion", "--samples", "abc"], 2, ["--samples", "'abc'"]),
    (["dispersion", "--samples", "2", "--seed", "-1"], 2, ["--seed", "-1"]),
    (["dispersion", "--chunk-size", "-2"], 2, ["--chunk-size", "-2", ">= 1"]),
    (["dispersion", "--chunk-size", "0"], 2, ["--chunk-size", "0", ">= 1"]),
    (["dispersion", "--workers", "0"], 2, ["--workers", "0", "[1, 256]"]),
    (["dispersion", "--workers", "100000"], 2, ["--workers", "100000", "[1, 256]"]),
    (["dispersion", "--rtol", "nan"], 2, ["--rtol", "'nan'"]),
    (["dispersion", "--elevation-deg", "-5"], 2, ["--elevation-deg", "-5.0"]),
    (["dispersion", "--samples", "2", "--csv", "/nonexistent/s.csv"], 2,
     ["--csv", "/nonexistent"]),
    (["mission", "--samples", "0"], 2, ["--samples", "0"]),
    (["mission", "--timeout-s", "-1"], 2, ["--timeout-s", "-1.0"]),
    (["mission", "--timeout-s", "nan"], 2, ["--timeout-s", "'nan'"]),
    (["mission", "--seed", "-1"], 2, ["--seed", "-1"]),
    (["mission", "--target-q-pa", "inf"], 2, ["--target-q-pa", "'inf'"]),
    (["report", "/nonexistent_run"], 2, ["/nonexistent_run", "no such run folder"]),
    (["report", "/tmp/never_written", "--from-bag", "/nonexistent_bag"], 2,
     ["/nonexistent_bag", "no such recording"]),
    (["bag-repair", "/nonexistent_bag"], 2, ["/nonexistent_bag", "no such recording"]),
    (["echo", "/x", "nosuch/msg/Foo"], 2, ["nosuch/msg/Foo", "not an installed interface"]),
    (["echo", "/x", "not a type!"], 2, ["argument type", "'not a type!'"]),
    (["echo", "/x", "std_msgs/msg/String", "--count", "-1"], 2, ["--count", "-1"]),
    (["echo", "not a topic!", "sounding_ros_interfaces/msg/Status"], 2,
     ["argument topic", "'not a topic!'", "not a ROS topic name", "character 4"]),
    (["echo", "/a//b", "sounding_ros_interfaces/msg/Status"], 2,
     ["argument topic", "'/a//b'", "repeated '/'"]),
    (["echo", "/x", "std_msgs/msg/String", "--cuont", "3"], 2,
     ["unrecognized arguments", "--cuont"]),
    (["echo", "/x", "std_msgs/msg/String", "--output", "/nonexistent/e.jsonl"], 2,
     ["--output", "/nonexistent"]),
]


@pytest.mark.parametrize("args,code,expect", CLI_CASES,
                         ids=[" ".join(c[0]) for c in CLI_CASES])
def test_command_line_option(args, code, expect, cli_peak_limit_mb):
    t0 = time.monotonic()
    r = subprocess.run([sys.executable, "-c", _DRIVER, *args], capture_output=True,
                       text=True, timeout=60, cwd=ROOT)
    elapsed = time.monotonic() - t0
    err = r.stderr
    assert r.returncode == code, (r.returncode, r.stdout[-500:], err[-1500:])
    assert "Traceback" not in err + r.stdout, err
    for part in expect:
        assert part in err, (part, err[-1500:])
    peak = float(err.rsplit("PEAK_RSS_MB=", 1)[1].split()[0])
    assert peak < cli_peak_limit_mb, (peak, cli_peak_limit_mb)
    assert elapsed < 20.0, elapsed     # the interpreter and numba's import included


# -- wind messages ------------------------------------------------------------------------

def _msg_case(name):
    from sounding_ros.env.site import LaunchSite
    from sounding_ros.io.winds import load_wind
    from sounding_ros.ros.convert import wind_to_msg
    m = wind_to_msg(load_wind("profile_a"), LaunchSite())
    edits = {
        "no layers": (lambda: setattr(m, "layers", []), ["layers = []", "no layers"]),
        "NaN altitude": (lambda: setattr(m.layers[3], "altitude_m", math.nan),
                         ["layer 3", "altitude_m = nan"]),
        "altitude going down": (lambda: setattr(m.layers[3], "altitude_m",
                                                m.layers[2].altitude_m - 10.0),
                                ["layer 3", "altitude_m = 1990 m", "below layer 2"]),
        "latitude 200": (lambda: setattr(m.site, "latitude_deg", 200.0),
                         ["latitude_deg", "200.0"]),
        "longitude NaN": (lambda: setattr(m.site, "longitude_deg", math.nan),
                          ["longitude_deg", "nan"]),
        "site in orbit": (lambda: setattr(m.site, "altitude_m", 1e7),
                          ["altitude_m", "10000000.0"]),
        "NED frame": (lambda: setattr(m.header, "frame_id", "ned"), ["'ned'", "enu"]),
        "negative temperature": (lambda: setattr(m.layers[2], "temperature_k", -5.0),
                                 ["layer 2", "temperature_k", "-5.0"]),
        "negative pressure": (lambda: setattr(m.layers[2], "pressure_pa", -5.0),
                              ["layer 2", "pressure_pa", "-5.0"]),
        "infinite density": (lambda: setattr(m.layers[2], "density_kgpm3", math.inf),
                             ["layer 2", "density_kgpm3", "inf"]),
        "unknown source": (lambda: setattr(m, "source", 99), ["source 99"]),
        "a million m/s": (lambda: setattr(m.layers[2], "wind_east_mps", 1e6),
                          ["layer 2", "east_mps, north_mps = 1000000.0", "implausible"]),
        "400 m/s up": (lambda: setattr(m.layers[2], "wind_up_mps", 400.0),
                       ["layer 2", "up_mps = 400.0", "vertical wind"]),
    }
    edit, expect = edits[name]
    edit()
    return m, expect


MSG_CASES = ["no layers", "NaN altitude", "altitude going down", "latitude 200",
             "longitude NaN", "site in orbit", "NED frame", "negative temperature",
             "negative pressure", "infinite density", "unknown source", "a million m/s",
             "400 m/s up"]


@pytest.mark.parametrize("name", MSG_CASES)
def test_wind_message(name):
    _, expect = _msg_case(name)
    msg = _refused("msg", name, "WindError")
    for part in expect:
        assert part in msg, (part, msg)


# -- service requests (a live simulator) ----------------------------------------------------

@pytest.mark.ros
def test_bad_service_requests_are_answered_and_the_simulator_keeps_serving(ros_graph):
    from sounding_ros_interfaces.srv import SimulateTrajectory as S

    from sounding_ros.env.site import LaunchSite
    from sounding_ros.io.winds import load_wind
    from sounding_ros.ros.convert import wind_to_msg
    from sounding_ros.ros.qos import SIMULATE_SERVICE
    wind = wind_to_msg(load_wind("profile_a"), LaunchSite())
    ros_graph.start("trajectory_simulator", name="trajectory_simulator")
    # matched both ways first, so that each call below is one request's round trip
    ros_graph.probe.handshake(S, SIMULATE_SERVICE, timeout=120)
    R = S.Request
    dq = R.TRIGGER_DYNAMIC_PRESSURE
    cases = [
        (dict(elevation_deg=0.0), ["elevation_deg", "0.0"]),
        (dict(elevation_deg=math.nan), ["elevation_deg", "nan"]),
        (dict(elevation_deg=120.0), ["elevation_deg", "120.0"]),
        (dict(azimuth_deg=math.inf), ["azimuth_deg", "inf"]),
        (dict(q_crossings_pa=[float(q) for q in range(1, 30)]), ["q_crossings_pa", "29"]),
        (dict(q_crossings_pa=[10.0, -1.0]), ["q_crossings_pa", "-1.0"]),
        (dict(q_crossings_pa=[math.nan]), ["q_crossings_pa", "nan"]),
        (dict(separation_trigger=9), ["separation_trigger", "9"]),
        (dict(separation_trigger=dq, separation_value=-1.0), ["separation_value", "-1.0"]),
        (dict(separation_trigger=R.TRIGGER_TIME, separation_value=math.nan),
         ["separation_value", "nan"]),
        (dict(wind=S.Request().wind), ["wind", "no layers"]),
    ]
    for fields, expect in cases:
        req = R(elevation_deg=85.0, azimuth_deg=0.0, wind=wind, ascent_only=True)
        for k, v in fields.items():
            setattr(req, k, v)
        t0 = time.monotonic()
        resp = ros_graph.probe.call(S, SIMULATE_SERVICE, req, timeout=30)
        assert time.monotonic() - t0 < LIMIT_S
        assert not resp.success and not resp.busy, (fields, resp.message)
        for part in expect:
            assert part in resp.message, (part, resp.message)
    ok = ros_graph.probe.call(S, SIMULATE_SERVICE,
                              R(elevation_deg=85.0, azimuth_deg=0.0, wind=wind,
                                ascent_only=True), timeout=60)
    assert ok.success, ok.message
    ros_graph.expect_errors("trajectory_simulator", r"bad_request")


# -- node parameters ---------------------------------------------------------------------------
PARAM_CASES = [
    ("trajectory_simulator", {"earth": "mars"}, ["earth", "'mars'"]),
    ("trajectory_simulator", {"rtol": -1.0}, ["rtol", "-1.0"]),
    ("trajectory_simulator", {"rocket": "no_such_rocket"},
     ["rocket = 'no_such_rocket'", "calisto"]),
    ("trajectory_simulator", {"descent_model": "nonsense"}, ["descent_model", "nonsense"]),
    ("wind_compensator", {"objective": "nonsense"}, ["objective", "nonsense"]),
    ("wind_compensator", {"target_q_pa": "ten"}, ["target_q_pa", "ten"]),
    ("recovery_predictor", {"samples": 0}, ["samples", "0"]),
    ("wind_profile_publisher", {"site_latitude_deg": 95.0}, ["site_latitude_deg", "95.0"]),
]


@pytest.mark.ros
def test_bad_node_parameters_end_the_start_with_the_parameter_named(tmp_path):
    """All cases start at once (separate processes): each exits 2, naming the
    parameter and its value, with no traceback."""
    from harness import next_domain_id

    from sounding_ros.app.processes import find_executable, local_dds_env
    env = local_dds_env(next_domain_id())
    procs = []
    for i, (node, params, expect) in enumerate(PARAM_CASES):
        pf = tmp_path / f"p{i}.yaml"
        import yaml
        pf.write_text(yaml.safe_dump({node: {"ros__parameters": params}}))
        procs.append((subprocess.Popen(
            [find_executable(node), "--ros-args", "--params-file", str(pf)],
            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env),
            node, params, expect))
    for p, node, params, expect in procs:
        out, _ = p.communicate(timeout=120)
        assert p.returncode == 2, (node, params, p.returncode, out[-1500:])
        assert "Traceback" not in out, out
        for part in expect:
            assert part in out, (node, part, out[-1500:])
    # the recorder refuses an output that exists (it never overwrites a recording)
    existing = tmp_path / "bag"
    existing.mkdir()
    r = subprocess.run([find_executable("mission_recorder"), "--ros-args", "-p",
                        f"output:={existing}"], capture_output=True, text=True,
                       timeout=60, env=env)
    assert r.returncode == 2 and str(existing) in r.stderr and "exists" in r.stderr


# -- watched files -----------------------------------------------------------------------------

GOOD = {".csv": "altitude_m,east_mps,north_mps\n1000,1,2\n20000,5,6\n",
        ".yaml": "source: file\nlayers:\n  - {altitude_m: 1000, east_mps: 1, north_mps: 2}\n"
                 "  - {altitude_m: 20000, east_mps: 5, north_mps: 6}\n"}
FRESH = {".csv": "altitude_m,east_mps,north_mps\n1000,1,2\n5000,3,3\n30000,7,8\n",
         ".yaml": "source: file\nlayers:\n  - {altitude_m: 1000, east_mps: 1, north_mps: 2}\n"
                  "  - {altitude_m: 5000, east_mps: 3, north_mps: 3}\n"
                  "  - {altitude_m: 30000, east_mps: 7, north_mps: 8}\n"}
WATCHED_BAD = {
    ".csv": [
        ("binary", b"\x00\xff\x10" * 500, "not a text file"),
        ("an extra field", b"altitude_m,east_mps,north_mps\n1000,1,2,3\n", "4 fields"),
        ("a short row", b"altitude_m,east_mps,north_mps\n1000,1\n", "lacks column"),
        ("NaN wind", b"altitude_m,east_mps,north_mps\n1000,nan,2\n", "nan"),
        ("descending", b"altitude_m,east_mps,north_mps\n2000,1,2\n1000,1,2\n", "below"),
    ],
    ".yaml": [
        ("an alias bomb", b"a: &a [x, x, x, x, x, x, x, x, x]\nb: &b [*a, *a, *a, *a]\n"
         b"c: &c [*b, *b, *b, *b]\nlayers: *c\n", "alias"),
        ("empty", b"", "layers"),
        ("not YAML", b"layers: [unclosed\n", "not valid YAML"),
        ("a 500 m/s wind", b"source: file\nlayers:\n  - {altitude_m: 1000, east_mps: 500, "
         b"north_mps: 0}\n", "implausible"),
    ],
}


@pytest.mark.ros
@pytest.mark.parametrize("suffix", [".csv", ".yaml"])
def test_a_watched_wind_file_that_goes_bad_is_reported_and_the_last_profile_kept(
        ros_graph, tmp_path, suffix):
    from sounding_ros_interfaces.msg import Status, WindProfile

    from sounding_ros.ros.qos import STATUS, WIND, WIND_TOPIC
    f = tmp_path / f"wind{suffix}"
    f.write_text(GOOD[suffix])
    status = ros_graph.probe.subscribe(Status, "/wind_profile_publisher/status", STATUS)
    winds = ros_graph.probe.subscribe(WindProfile, WIND_TOPIC, WIND)
    pub = ros_graph.start("wind_profile_publisher", name="wind_profile_publisher",
                          params={"wind": str(f), "watch_period_s": 0.1})
    first = ros_graph.take(winds, timeout=60)
    assert len(first.layers) == 2
    ros_graph.expect_errors("wind_profile_publisher", r"bad_profile")
    for what, data, expect in WATCHED_BAD[suffix]:
        f.write_bytes(data)
        msg = ros_graph.take(status, timeout=15, where=lambda m: m.state == "bad_profile"
                             and expect in m.message)
        assert msg.level == Status.ERROR and str(f) in msg.message, (what, msg.message)
        assert pub.running(), what
    f.unlink()
    ros_graph.take(status, timeout=15, where=lambda m: m.state == "bad_profile"
                   and str(f) in m.message and "no such file" in m.message)
    assert pub.running()
    # nothing bad was published meanwhile: the next profile is the good one
    f.write_text(FRESH[suffix])
    fresh = ros_graph.take(winds, timeout=15)
    assert len(fresh.layers) == 3 and fresh.layers[2].wind_east_mps == pytest.approx(7.0)
