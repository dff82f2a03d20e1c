"""The reference of the graph: nodes, topics, services, actions, parameters, interfaces.

``python -m sounding_ros.app.reference`` (or ``sounding reference``) writes
``docs/reference.md``; ``--check`` compares the file with what would be written and
exits 1, with a summary of the differences, when it is stale. Everything in it comes
from the code and the interface files, so that it cannot drift:

* each node's role is the first sentence of its module's docstring, and its parameters
  are its module's ``PARAMS`` table (``sounding_ros.ros.params.Param``);
* the topics, services and actions come from :data:`ENDPOINTS` below, the one list kept
  by hand (its names are the constants of ``sounding_ros.ros.qos`` where there is one,
  its QoS the names of that module's profiles); ``test/test_reference.py`` starts the
  nodes and compares what each advertises on the graph with :func:`expected_graph`;
* the QoS profiles are those of ``sounding_ros.ros.qos``, with their ``#:`` comments;
* the interfaces are ``msg/``, ``srv/`` and ``action/``, shown as written, comments and
  all.

The output is deterministic: no time stamps, everything in a fixed order.
"""

from __future__ import annotations

import argparse
import ast
import difflib
import importlib
import inspect
import re
import sys
from dataclasses import dataclass
from pathlib import Path

__all__ = ["COMMON_ENDPOINTS", "COMMON_PARAMETERS", "ENDPOINTS", "Endpoint", "build",
           "check", "expected_graph", "expected_qos", "main", "node_names"]

PACKAGE = "sounding_ros_interfaces"
COMMAND = "python -m sounding_ros.app.reference"
_REPO = Path(__file__).resolve().parents[2]
DEFAULT_OUTPUT = _REPO / "docs" / "reference.md"

#: the nodes when setup.py is not at hand (an installed package): its NODES, in order
_NODES = ("wind_profile_publisher", "wind_compensator", "trajectory_simulator",
          "recovery_predictor", "launch_window", "mission_recorder", "flight_tracker",
          "tracking_simulator")


@dataclass(frozen=True)
class Endpoint:
    """One topic, service or action of a node, as the node names it.

    ``name``: relative (resolved in the node's namespace), ``~/...`` (private to the
    node) or absolute; ``<body>`` stands for each body that lands, ``<station>`` for each
    radar station the node is given. ``qos``: the name of
    a profile of ``sounding_ros.ros.qos``, or None for rclpy's own. ``requires``: a
    Python package without which the node leaves this one out."""

    role: str           # publishes | subscribes | serves | calls | serves action
    name: str
    type: str           # pkg/msg/Name, pkg/srv/Name or pkg/action/Name
    qos: str | None
    note: str = ""
    requires: str = ""


ROLES = ("publishes", "subscribes", "serves", "calls", "serves action", "calls action")


def _names():
    from sounding_ros.ros import qos
    return qos


def _endpoints() -> dict[str, tuple[Endpoint, ...]]:
    q = _names()
    msg, srv, act = f"{PACKAGE}/msg/", f"{PACKAGE}/srv/", f"{PACKAGE}/action/"
    return {
        "wind_profile_publisher": (
            Endpoint("publishes", q.WIND_TOPIC, msg + "WindProfile", "WIND",
                     "the current profile, latched; again when the source changes"),
        ),
        "wind_compensator": (
            Endpoint("subscribes", q.WIND_TOPIC, msg + "WindProfile", "WIND",
                     "each new profile is solved; a lapsed liveliness turns it STALE"),
            Endpoint("publishes", q.LAUNCH_SOLUTION_TOPIC, msg + "LaunchSolution", "LATCHED",
                     "the solution of the last profile (or goal), latched"),
            Endpoint("calls", q.SIMULATE_SERVICE, srv + "SimulateTrajectory", "SERVICE",
                     "every trajectory evaluation of the compensation"),
            Endpoint("serves action", "mission/compensate", act + "Compensate", "FEEDBACK",
                     "the compensation on request (one goal at a time); QoS of its feedback"),
        ),
        "trajectory_simulator": (
            Endpoint("serves", q.SIMULATE_SERVICE, srv + "SimulateTrajectory", "SERVICE",
                     "one flight per request; busy when its queue is full"),
            Endpoint("publishes", q.SIMULATE_SERVICE + "/_service_event",
                     srv + "SimulateTrajectory_Event", "SERVICE_EVENTS",
                     "service introspection: every request and response, with contents"),
        ),
        "recovery_predictor": (
            Endpoint("subscribes", q.LAUNCH_SOLUTION_TOPIC, msg + "LaunchSolution", "LATCHED",
                     "each successful solution is dispersed; a newer one cancels the run"),
            Endpoint("publishes", q.DISPERSION_TOPIC, msg + "LandingDispersion", "LATCHED",
                     "the dispersion of the last solution, latched"),
            Endpoint("publishes", q.VERDICT_TOPIC, msg + "LaunchVerdict", "LATCHED",
                     "the launch decision (Go/No-Go) on the last solution and its "
                     "dispersion, latched; again when a criterion changes state"),
            Endpoint("publishes", "recovery/<body>/nominal_fix", "sensor_msgs/msg/NavSatFix",
                     "LATCHED", "nominal landing of each body (for map tools)"),
            Endpoint("publishes", "recovery/<body>/mean_fix", "sensor_msgs/msg/NavSatFix",
                     "LATCHED", "mean landing of each body, with its ENU covariance"),
            Endpoint("publishes", "recovery/markers", "visualization_msgs/msg/MarkerArray",
                     "LATCHED", "trajectories, ellipses, samples, safety area, launcher, "
                     "in frame launcher_enu"),
            Endpoint("publishes", "recovery/landing_geojson", "foxglove_msgs/msg/GeoJSON",
                     "LATCHED", "the landing areas for Foxglove's Map panel (only when "
                     "foxglove_msgs is installed)", requires="foxglove_msgs"),
            Endpoint("serves action", "recovery/disperse", act + "Disperse", "FEEDBACK",
                     "a dispersion on request (one goal at a time); QoS of its feedback"),
        ),
        "launch_window": (
            Endpoint("subscribes", q.LAUNCH_SOLUTION_TOPIC, msg + "LaunchSolution", "LATCHED",
                     "each solution opens an entry of the window"),
            Endpoint("subscribes", q.VERDICT_TOPIC, msg + "LaunchVerdict", "LATCHED",
                     "each verdict is filed under the solution it names"),
            Endpoint("publishes", q.WINDOW_TOPIC, msg + "LaunchWindow", "LATCHED",
                     "the whole window (every solution and its verdict), latched; again "
                     "whenever it changes"),
        ),
        "tracking_simulator": (
            Endpoint("subscribes", q.LAUNCH_SOLUTION_TOPIC, msg + "LaunchSolution", "LATCHED",
                     "the first usable solution is flown with one dispersion draw (a "
                     "rehearsal's true flight); later ones are counted and ignored"),
            Endpoint("publishes", "tracking/gnss_fix", "sensor_msgs/msg/NavSatFix",
                     "MEASUREMENTS", "simulated GNSS fixes, stamped at their measurement "
                     "time, published after their latency"),
            Endpoint("publishes", "tracking/gnss_velocity",
                     "geometry_msgs/msg/TwistWithCovarianceStamped", "MEASUREMENTS",
                     "simulated GNSS velocity, east/north/up at the receiver"),
            Endpoint("publishes", "tracking/radar/<station>", msg + "RadarTrack",
                     "MEASUREMENTS", "each radar station's measurements"),
            Endpoint("publishes", "tracking/truth/liftoff", "std_msgs/msg/Header", "LATCHED",
                     "the true lift-off stamp"),
            Endpoint("publishes", "tracking/truth/<body>", "sensor_msgs/msg/NavSatFix",
                     "LATCHED", "where and when each body truly landed (for the review)"),
        ),
        "mission_recorder": (
            Endpoint("subscribes", "*", "*", None,
                     "every topic of the graph (raw CDR) but those in exclude, found every "
                     "discovery_period_s; QoS matching the topic's publishers"),
        ),
        "flight_tracker": (
            Endpoint("subscribes", "tracking/gnss_fix", "sensor_msgs/msg/NavSatFix", None,
                     "GNSS fixes with their covariance; rclpy's sensor-data QoS (best "
                     "effort, depth 5: it takes reliable publishers too)"),
            Endpoint("subscribes", "tracking/gnss_velocity",
                     "geometry_msgs/msg/TwistWithCovarianceStamped", None,
                     "GNSS velocities, east/north/up at the receiver; sensor-data QoS"),
            Endpoint("subscribes", "tracking/radar/<station>", msg + "RadarTrack", None,
                     "each station of radar_stations (RadarTrack, its own topic); the "
                     "sensor-data QoS, reliable keep-all with reliable_inputs"),
            Endpoint("subscribes", q.WIND_TOPIC, msg + "WindProfile", "WIND",
                     "the process model's environment: each new profile from then on"),
            Endpoint("subscribes", q.LAUNCH_SOLUTION_TOPIC, msg + "LaunchSolution",
                     "LATCHED", "the launcher setting (rail axis, plan), taken before "
                     "lift-off only"),
            Endpoint("publishes", "tracking/landing_forecast", msg + "LandingForecast",
                     "LATCHED", "at most every landing_period_s: each body's landing "
                     "under the planned sequence from the tracked state (ok/held/failed)"),
            Endpoint("publishes", "tracking/impact_prediction", msg + "ImpactPrediction",
                     "LATCHED", "at every used measurement: the IIP with drag, its "
                     "ellipse, time to impact, ground velocity, the vacuum IIP, the state"),
            Endpoint("publishes", "tracking/range_safety", msg + "RangeSafetyStatus",
                     "LATCHED", "at every used measurement: the IIP against the range "
                     "file's limit lines (inside, distance, time to crossing, alarm)"),
            Endpoint("publishes", "tracking/iip_fix", "sensor_msgs/msg/NavSatFix", "LATCHED",
                     "the IIP with drag, with its ground covariance (for map tools)"),
            Endpoint("publishes", "tracking/vacuum_iip_fix", "sensor_msgs/msg/NavSatFix",
                     "LATCHED", "the vacuum IIP"),
            Endpoint("publishes", "tracking/markers", "visualization_msgs/msg/MarkerArray",
                     "LATCHED", "vehicle, IIPs, ellipses, limit lines, in frame "
                     "launcher_enu"),
            Endpoint("publishes", "tracking/iip_geojson", "foxglove_msgs/msg/GeoJSON",
                     "LATCHED", "IIPs, ellipse, track and limit lines for Foxglove's Map "
                     "panel (only when foxglove_msgs is installed)", requires="foxglove_msgs"),
        ),
    }


#: the topics, services and actions of each node beyond :data:`COMMON_ENDPOINTS`: the
#: one list of the reference kept by hand (``test/test_reference.py`` checks it against
#: the running nodes)
ENDPOINTS = _endpoints()

_PARAMETER_SERVICES = ("describe_parameters", "get_parameter_types", "get_parameters",
                       "get_type_description", "list_parameters", "set_parameters",
                       "set_parameters_atomically")
_PARAMETER_TYPES = {"describe_parameters": "rcl_interfaces/srv/DescribeParameters",
                    "get_parameter_types": "rcl_interfaces/srv/GetParameterTypes",
                    "get_parameters": "rcl_interfaces/srv/GetParameters",
                    "get_type_description":
                        "type_description_interfaces/srv/GetTypeDescription",
                    "list_parameters": "rcl_interfaces/srv/ListParameters",
                    "set_parameters": "rcl_interfaces/srv/SetParameters",
                    "set_parameters_atomically":
                        "rcl_interfaces/srv/SetParametersAtomically"}

#: what every node of the graph has: its status (``sounding_ros.ros.status``) and what
#: rclpy gives every node
COMMON_ENDPOINTS = (
    Endpoint("publishes", "~/status", f"{PACKAGE}/msg/Status", "STATUS",
             "the node's state, on change and every second, latched"),
    Endpoint("publishes", "/diagnostics", "diagnostic_msgs/msg/DiagnosticArray",
             "DIAGNOSTICS", "the same state for diagnostics tools, named after the node"),
    Endpoint("publishes", "/rosout", "rcl_interfaces/msg/Log", None, "rclpy: the log"),
    Endpoint("publishes", "/parameter_events", "rcl_interfaces/msg/ParameterEvent", None,
             "rclpy: parameter changes"),
) + tuple(Endpoint("serves", f"~/{s}", _PARAMETER_TYPES[s], None, "rclpy: parameters"
                   if s != "get_type_description" else "rclpy: type descriptions")
          for s in _PARAMETER_SERVICES)

#: the parameters rclpy declares on every node: (name, type, default, description)
COMMON_PARAMETERS = (
    ("start_type_description_service", "bool", "true",
     "rclpy: start the ~/get_type_description service (read-only)."),
    ("use_sim_time", "bool", "false", "rclpy: take the time from /clock."),
)


# -- reading the code ----------------------------------------------------------------------
def node_names() -> list[str]:
    """setup.py's NODES (the executables), in its order; the known five without it."""
    setup = _REPO / "setup.py"
    if not setup.exists():
        return list(_NODES)
    for stmt in ast.parse(setup.read_text()).body:
        if isinstance(stmt, ast.Assign) and any(
                isinstance(t, ast.Name) and t.id == "NODES" for t in stmt.targets):
            return list(ast.literal_eval(stmt.value))
    raise ValueError(f"{setup}: no NODES list")


def _module(node: str):
    return importlib.import_module(f"sounding_ros.nodes.{node}")


def _rst(text: str) -> str:
    return text.replace("``", "`")


def _role(node: str) -> str:
    """The first sentence of the node module's docstring, without its "name: "."""
    doc = inspect.getdoc(_module(node)) or ""
    para = " ".join(doc.split("\n\n")[0].split())
    para = re.sub(rf"^{re.escape(node)}\s*:\s*", "", para)
    m = re.match(r"(.+?\.)(\s|$)", para)
    sentence = m.group(1) if m else para
    return _rst(sentence[:1].upper() + sentence[1:])


def _params(node: str):
    return list(_module(node).PARAMS)


def _qos_comments() -> dict[str, str]:
    """The ``#:`` comment of each name of sounding_ros.ros.qos (a comment covers the
    assignments that follow it up to a blank line)."""
    src = inspect.getsource(_names()).splitlines()
    out, block, current = {}, [], None
    for line in src:
        if line.startswith("#:"):
            if current is not None:
                block, current = [], None
            block.append(line[2:].strip())
        elif not line.strip():
            block, current = [], None
        else:
            m = re.match(r"([A-Z][A-Z0-9_]*)\s*=", line)
            if m and block:
                current = " ".join(block)
                out[m.group(1)] = current
    return out


def _first_sentence(text: str) -> str:
    m = re.match(r"(.+?\.)(\s|$)", text)
    return m.group(1) if m else text


# -- rendering -------------------------------------------------------------------------------
def _cell(text) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def _type_of(p) -> str:
    d = p.default
    if isinstance(d, bool):
        t = "bool"
    elif isinstance(d, int):
        t = "integer"
    elif isinstance(d, float):
        t = "double"
    elif isinstance(d, str):
        t = "string"
    elif isinstance(d, (list, tuple)) and d and all(isinstance(x, str) for x in d):
        t = "string[]"
    elif isinstance(d, (list, tuple)) and d and all(isinstance(x, float) for x in d):
        t = "double[]"
    else:
        t = type(d).__name__
    if p.dynamic_typing:
        t += " (dynamic)"
    return t


def _value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return '""' if not v else f'"{v}"'
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    return repr(v)


def _range(p) -> str:
    if p.range is None:
        return ""
    lo, hi = p.range
    if isinstance(p.default, int) and not isinstance(p.default, bool):
        return f"[{int(lo)}, {int(hi)}]"
    return f"[{float(lo):g}, {float(hi):g}]"


def _describe_qos(profile) -> str:
    from rclpy.qos import HistoryPolicy
    parts = []
    if profile.history == HistoryPolicy.KEEP_ALL:
        parts.append("keep all")
    else:
        parts.append(f"keep last {profile.depth}")
    parts.append(profile.reliability.name.lower().replace("_", " "))
    parts.append(profile.durability.name.lower().replace("_", "-"))
    lease = profile.liveliness_lease_duration.nanoseconds
    if lease:
        parts.append(f"liveliness {profile.liveliness.name.lower()}, lease {lease * 1e-9:g} s")
    return ", ".join(parts)


def _profiles() -> dict[str, object]:
    from rclpy.qos import QoSProfile
    q = _names()
    return {n: v for n, v in sorted(vars(q).items()) if isinstance(v, QoSProfile)}


def _interface_files() -> list[tuple[str, Path]]:
    """(pkg/kind/Name, file) for msg/, srv/ and action/, sorted."""
    from sounding_ros.paths import msg_dir
    base = msg_dir().parent
    out = []
    for kind, ext in (("msg", "msg"), ("srv", "srv"), ("action", "action")):
        for f in sorted((base / kind).glob(f"*.{ext}")):
            out.append((f"{PACKAGE}/{kind}/{f.stem}", f))
    return out


def _field_types(files: list[tuple[str, Path]]) -> dict[str, set[str]]:
    """The interfaces of this package that each one's fields have (pkg/msg/Name)."""
    ours = {t.rsplit("/", 1)[1]: t for t, _ in files if "/msg/" in t}
    out: dict[str, set[str]] = {}
    for type_name, path in files:
        used = set()
        for line in path.read_text().splitlines():
            words = line.split("#", 1)[0].split()
            if len(words) < 2 or "=" in line.split("#", 1)[0]:
                continue
            t = re.sub(r"\[.*\]$", "", words[0]).replace(f"{PACKAGE}/msg/", "")
            t = t.replace(f"{PACKAGE}/", "")
            if t in ours:
                used.add(ours[t])
        out[type_name] = used
    return out


def _anchor(type_name: str) -> str:
    pkg, kind, name = type_name.split("/")
    return f"{kind}{name}".lower()


def _type_link(type_name: str, ours: set[str]) -> str:
    base = re.sub(r"_Event$", "", type_name)   # a service's introspection events
    if base in ours:
        return f"[`{type_name}`](#{_anchor(base)})"
    return f"`{type_name}`" if type_name != "*" else "any"


def _qos_cell(e: Endpoint) -> str:
    if e.name == "*":
        return "its publishers'"
    return f"[`{e.qos}`](#qos-profiles)" if e.qos else "rclpy's"


def _endpoint_rows(endpoints, ours: set[str]) -> list[str]:
    rows = ["| role | name | type | QoS | note |", "|---|---|---|---|---|"]
    order = {r: i for i, r in enumerate(ROLES)}
    for e in sorted(endpoints, key=lambda e: (order[e.role], e.name)):
        name = "every topic" if e.name == "*" else f"`{e.name}`"
        rows.append(f"| {e.role} | {name} | {_type_link(e.type, ours)} | "
                    f"{_qos_cell(e)} | {_cell(e.note)} |")
    return rows


def build() -> str:
    """The text of docs/reference.md."""
    nodes = node_names()
    missing = sorted(set(nodes) ^ set(ENDPOINTS))
    if missing:
        raise ValueError("sounding_ros.app.reference.ENDPOINTS and setup.py's NODES "
                         f"differ: {', '.join(missing)}; list each node's topics, "
                         "services and actions there")
    profiles = _profiles()
    unknown = sorted({e.qos for n in nodes for e in ENDPOINTS[n] + COMMON_ENDPOINTS
                      if e.qos and e.qos not in profiles})
    if unknown:
        raise ValueError(f"ENDPOINTS names QoS profiles that sounding_ros.ros.qos does not "
                         f"have: {', '.join(unknown)}")
    files = _interface_files()
    ours = {t for t, _ in files}
    qos_notes = _qos_comments()
    out = [
        "<!-- Generated by `" + COMMAND + "` from the code and the interface files: do "
        "not edit. -->",
        "",
        "# Reference: nodes, topics, services, actions, parameters, interfaces",
        "",
        "Generated by `" + COMMAND + "` (or `sounding reference`) from each node's "
        "module (its docstring and `PARAMS` table), `sounding_ros/app/reference.py` "
        "(the topics, services and actions), `sounding_ros/ros/qos.py` and the files of "
        "`msg/`, `srv/` and `action/`. `test/test_reference.py` fails when this file is "
        "stale and checks the lists against the running nodes; regenerate it with "
        "`" + COMMAND + "`.",
        "",
        "Names are as the nodes use them: relative ones resolve in the node's namespace "
        "(`--ros-args -r __ns:=/pad_a` moves a whole graph), `~/` ones under the node's "
        "own name, absolute ones (`/diagnostics`) stay as they are. A parameter marked "
        "*read-only* is read once, at start; a *live* one may be set at run time (`ros2 "
        "param set`, any `SetParameters` client), checked and refused with the reason if "
        "bad. A `double` parameter also takes an integer.",
        "",
        "## Contents",
        "",
    ]
    out += [f"- [{n}](#{n})" for n in nodes]
    out += ["- [Every node](#every-node)", "- [QoS profiles](#qos-profiles)",
            "- [Interfaces](#interfaces)", ""]
    out += ["## Nodes", ""]
    for n in nodes:
        out += [f"### {n}", "", _role(n), "",
                f"Executable `{n}` (`ros2 run sounding_ros {n}`), module "
                f"`sounding_ros.nodes.{n}`.", "", "Parameters:", "",
                "| name | type | default | range | at run time | description |",
                "|---|---|---|---|---|---|"]
        for p in _params(n):
            out.append(f"| `{p.name}` | {_type_of(p)} | `{_cell(_value(p.default))}` | "
                       f"{_range(p)} | {'live' if p.live else 'read-only'} | "
                       f"{_cell(_rst(p.description))} |")
        out += ["", "Topics, services and actions (and those of [every node](#every-node)):",
                ""]
        out += _endpoint_rows(ENDPOINTS[n], ours)
        out.append("")
    out += ["## Every node", "",
            "Each node also has these (`~/status` and `/diagnostics` from "
            "`sounding_ros.ros.status`, the rest from rclpy); an action server adds its "
            "`<action>/_action/{send_goal,get_result,cancel_goal}` services and "
            "`<action>/_action/{feedback,status}` topics.", ""]
    out += _endpoint_rows(COMMON_ENDPOINTS, ours)
    out += ["", "Parameters rclpy declares on every node:", "",
            "| name | type | default | description |", "|---|---|---|---|"]
    out += [f"| `{n}` | {t} | `{d}` | {_cell(desc)} |" for n, t, d, desc in COMMON_PARAMETERS]
    out += ["", "## QoS profiles", "",
            "From `sounding_ros/ros/qos.py` (its comments say why each is so).", "",
            "| profile | policies | used by | why |", "|---|---|---|---|"]
    used: dict[str, set[str]] = {}
    for n in nodes:
        for e in ENDPOINTS[n]:
            if e.qos:
                used.setdefault(e.qos, set()).add(n)
    for e in COMMON_ENDPOINTS:
        if e.qos:
            used.setdefault(e.qos, set()).add("every node")
    for name, prof in profiles.items():
        users = ", ".join(sorted(used.get(name, ()))) or "-"
        out.append(f"| `{name}` | {_describe_qos(prof)} | {users} | "
                   f"{_cell(_rst(_first_sentence(qos_notes.get(name, ''))))} |")
    out += ["", "## Interfaces", "",
            f"The package `{PACKAGE}` (compiled by `interfaces/`), as written in `msg/`, "
            "`srv/` and `action/`.", ""]
    users: dict[str, list[str]] = {}
    for n in nodes:
        for e in ENDPOINTS[n]:
            base = re.sub(r"_Event$", "", e.type)
            users.setdefault(base, []).append(f"{n} {e.role} `{e.name}`")
    for e in COMMON_ENDPOINTS:
        users.setdefault(e.type, []).append(f"every node {e.role} `{e.name}`")
    fields_of = _field_types(files)
    for type_name, path in files:
        kind, name = type_name.split("/")[1:]
        within = sorted(f"[`{t.split('/', 1)[1]}`](#{_anchor(t)})"
                        for t, used in fields_of.items() if type_name in used)
        said = ([f"{u}" for u in sorted(users.get(type_name, ()))]
                + ([f"a field of {', '.join(within)}"] if within else []))
        out += [f"### {kind}/{name}", "",
                f"`{type_name}`" + (": " + "; ".join(said) if said else "") + ".", "",
                "```"]
        out += [line.rstrip() for line in path.read_text().rstrip().splitlines()]
        out += ["```", ""]
    return "\n".join(out).rstrip() + "\n"


# -- the graph the nodes should show ------------------------------------------------------------
def _resolve(name: str, node: str, namespace: str) -> str:
    ns = "/" + namespace.strip("/") if namespace.strip("/") else ""
    if name.startswith("/"):
        return name
    if name.startswith("~/"):
        return f"{ns}/{node}/{name[2:]}"
    return f"{ns}/{name}"


def _installed(module: str) -> bool:
    if not module:
        return True
    try:
        importlib.import_module(module)
    except ImportError:
        return False
    return True


def _expanded(node: str, bodies) -> list[Endpoint]:
    out = []
    for e in ENDPOINTS[node] + COMMON_ENDPOINTS:
        if not _installed(e.requires):
            continue
        if "<body>" in e.name:
            out += [Endpoint(e.role, e.name.replace("<body>", b), e.type, e.qos, e.note)
                    for b in bodies]
        elif "<station>" in e.name:
            continue            # one per radar station of a parameter: none by default
        else:
            out.append(e)
    return out


def expected_graph(node: str, namespace: str = "", bodies=("motor", "sonde")
                   ) -> dict[str, set[tuple[str, str]] | None]:
    """What ``node`` (started with its name, in ``namespace``) should advertise, as the
    graph API returns it: ``publishers``, ``subscribers``, ``services``, ``clients``,
    ``action_servers``, ``action_clients`` -> {(full name, type)}; None for a set that
    depends on the graph (the recorder's subscriptions: every topic). ``bodies``: the bodies that
    land (``recovery/<body>/...``), those of the node's rocket."""
    g: dict[str, set | None] = {k: set() for k in ("publishers", "subscribers", "services",
                                                   "clients", "action_servers",
                                                   "action_clients")}
    for e in _expanded(node, bodies):
        full = _resolve(e.name, node, namespace)
        if e.name == "*":
            # subscribing to every topic, actions' feedback and status too, it looks
            # like a client of every action to the graph
            g["subscribers"] = g["action_clients"] = None
            continue
        if e.role in ("serves action", "calls action"):
            server = e.role == "serves action"
            g["action_servers" if server else "action_clients"].add((full, e.type))
            topics = {(f"{full}/_action/feedback", f"{e.type}_FeedbackMessage"),
                      (f"{full}/_action/status", "action_msgs/msg/GoalStatusArray")}
            services = {(f"{full}/_action/send_goal", f"{e.type}_SendGoal"),
                        (f"{full}/_action/get_result", f"{e.type}_GetResult"),
                        (f"{full}/_action/cancel_goal", "action_msgs/srv/CancelGoal")}
            g["publishers" if server else "subscribers"] |= topics
            g["services" if server else "clients"] |= services
            continue
        key = {"publishes": "publishers", "subscribes": "subscribers", "serves": "services",
               "calls": "clients"}[e.role]
        if g[key] is not None:
            g[key].add((full, e.type))
    return g


def expected_qos(node: str, namespace: str = "", bodies=("motor", "sonde")
                 ) -> list[tuple[str, str, str, object]]:
    """(role, full topic name, profile name, QoSProfile) of each topic the node publishes
    or subscribes with a profile of sounding_ros.ros.qos (an action's: its feedback)."""
    q = _names()
    out = []
    for e in _expanded(node, bodies):
        if e.qos is None or e.name == "*":
            continue
        full = _resolve(e.name, node, namespace)
        if e.role == "serves action":
            out.append(("publishes", f"{full}/_action/feedback", e.qos, getattr(q, e.qos)))
        elif e.role in ("publishes", "subscribes"):
            out.append((e.role, full, e.qos, getattr(q, e.qos)))
    return sorted(out, key=lambda x: x[:3])


# -- the command -------------------------------------------------------------------------------
def check(path: Path) -> tuple[bool, str]:
    """(up to date, a summary of the differences)."""
    want = build()
    shown = _shown(path)
    try:
        have = path.read_text()
    except OSError as exc:
        return False, (f"{shown}: cannot be read ({exc.strerror or exc}); write it with "
                       f"`{COMMAND}`")
    if have == want:
        return True, f"{shown} is up to date"
    diff = list(difflib.unified_diff(have.splitlines(), want.splitlines(),
                                     f"{shown} (committed)", f"{shown} (generated now)",
                                     lineterm="", n=1))
    added = sum(1 for d in diff if d.startswith("+") and not d.startswith("+++"))
    removed = sum(1 for d in diff if d.startswith("-") and not d.startswith("---"))
    head = diff[:60]
    text = (f"{shown} is stale: {removed} line(s) would go, {added} would come; "
            f"regenerate it with `{COMMAND}`\n" + "\n".join(head)
            + (f"\n... ({len(diff) - len(head)} more diff lines)"
               if len(diff) > len(head) else ""))
    return False, text


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--check", action="store_true",
                   help="exit 1, with a summary of the differences, if the file is stale")
    p.add_argument("--output", type=Path, default=None,
                   help="the file (default: docs/reference.md of this checkout)")


def _shown(path: Path) -> str:
    """``path`` relative to the working directory when it is below it."""
    try:
        return str(path.resolve().relative_to(Path.cwd()))
    except ValueError:
        return str(path)


def run(args) -> int:
    """``args.check``, ``args.output`` (None: docs/reference.md of this checkout)."""
    path = Path(args.output) if args.output else DEFAULT_OUTPUT
    if args.check:
        ok, text = check(path)
        print(text, file=sys.stdout if ok else sys.stderr)
        return 0 if ok else 1
    if not path.parent.is_dir():
        raise ValueError(f"{_shown(path.parent)} is not a folder (an installed package "
                         "has no docs/): name the file with --output")
    from sounding_ros.files import write_text_atomic
    write_text_atomic(path, build())
    print(f"wrote {_shown(path)}")
    return 0


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m sounding_ros.app.reference",
                                description=__doc__.split("\n")[0])
    add_arguments(p)
    try:
        return run(p.parse_args(argv))
    except (ValueError, OSError) as exc:
        print(f"{p.prog}: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
