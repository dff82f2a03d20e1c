"""Start and stop the graph's nodes as separate OS processes.

There is no ``launch`` on the package index, so this is the small part of it that the
main job and the integration tests need: each node runs as its own process (its own
session, so that its whole group can be signalled; a parent-death signal, so that it
cannot outlive a crashed parent), with parameters written to a params file, output in a
log file, SIGINT for a clean shutdown and escalation to SIGTERM and SIGKILL when a
process does not stop in time.

Nothing here imports rclpy.
"""

from __future__ import annotations

import ctypes
import os
import re
import shutil
import signal
import subprocess
import sys
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

__all__ = ["NodeProcess", "ProcessGraph", "local_dds_env", "find_executable"]

_PR_SET_PDEATHSIG = 1
_LOG_LEVEL_RE = re.compile(r"^\[(DEBUG|INFO|WARN|ERROR|FATAL)\]")


def _die_with_parent() -> None:  # runs in the child between fork and exec
    try:
        libc = ctypes.CDLL("libc.so.6", use_errno=True)
        libc.prctl(_PR_SET_PDEATHSIG, signal.SIGTERM)
    except OSError:
        pass


def dds_profiles_file() -> Path:
    """The graph's Fast DDS participant profile (config/dds/fastdds_profiles.xml)."""
    from sounding_ros.paths import config_dir
    return config_dir() / "dds" / "fastdds_profiles.xml"


def local_dds_env(domain_id: int, base: Mapping[str, str] | None = None) -> dict[str, str]:
    """An environment whose DDS traffic stays on loopback, in its own domain."""
    env = dict(os.environ if base is None else base)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env["ROS_DOMAIN_ID"] = str(int(domain_id))
    env.pop("ROS_STATIC_PEERS", None)
    env.setdefault("PYTHONUNBUFFERED", "1")
    # a 3 s discovery lease: a peer killed or cut off is seen gone in seconds, not 20 s
    env.setdefault("FASTRTPS_DEFAULT_PROFILES_FILE", str(dds_profiles_file()))
    # rclpy's console output: one line per record, level first, easy to scan for errors.
    env["RCUTILS_CONSOLE_OUTPUT_FORMAT"] = "[{severity}] [{time}] [{name}]: {message}"
    env["RCUTILS_COLORIZED_OUTPUT"] = "0"
    return env


def find_executable(name: str) -> str:
    """A console script of this package: next to the running interpreter, or on PATH."""
    here = Path(sys.executable).parent / name
    if here.exists():
        return str(here)
    found = shutil.which(name)
    if found is None:
        raise FileNotFoundError(f"executable {name!r} not found next to {sys.executable} "
                                "nor on PATH; run the README's set-up first")
    return found


@dataclass
class NodeProcess:
    """One running node process and its log."""

    name: str
    argv: list[str]
    log_path: Path
    popen: subprocess.Popen
    expected_returncodes: tuple[int, ...] = (0,)
    started_at: float = field(default_factory=time.monotonic)
    ended_on_purpose: bool = False      # stopped or killed by its owner, not crashed

    @property
    def pid(self) -> int:
        return self.popen.pid

    def running(self) -> bool:
        return self.popen.poll() is None

    @property
    def returncode(self) -> int | None:
        return self.popen.poll()

    def log(self) -> str:
        try:
            return self.log_path.read_text(errors="replace")
        except OSError:
            return ""

    def error_lines(self) -> list[str]:
        """Lines logged at ERROR or FATAL, and Python tracebacks."""
        out = []
        for line in self.log().splitlines():
            m = _LOG_LEVEL_RE.match(line)
            if (m and m.group(1) in ("ERROR", "FATAL")) or line.startswith("Traceback"):
                out.append(line)
        return out

    def wait_for_log(self, pattern: str, timeout: float) -> re.Match:
        """Wait until the log holds a line matching ``pattern`` (a regex)."""
        rx = re.compile(pattern, re.M)
        deadline = time.monotonic() + timeout
        while True:
            m = rx.search(self.log())
            if m:
                return m
            if not self.running():
                raise RuntimeError(f"{self.name} exited ({self.returncode}) before logging "
                                   f"{pattern!r}; log:\n{self.log()[-3000:]}")
            if time.monotonic() > deadline:
                raise TimeoutError(f"{self.name} did not log {pattern!r} in {timeout} s")
            time.sleep(0.05)

    def signal(self, sig: int) -> None:
        if self.running():
            try:
                os.killpg(self.popen.pid, sig)
            except ProcessLookupError:
                pass

    def stop(self, timeout: float = 10.0) -> int:
        """SIGINT to the node (as ``ros2 launch`` does: its own workers are its to stop,
        a SIGINT to the whole group would interrupt them mid-import), then SIGTERM and
        SIGKILL to the process group; the exit code."""
        self.ended_on_purpose = True
        for sig, grace in ((signal.SIGINT, timeout), (signal.SIGTERM, 5.0),
                           (signal.SIGKILL, 5.0)):
            if not self.running():
                break
            if sig == signal.SIGINT:
                try:
                    os.kill(self.popen.pid, sig)
                except ProcessLookupError:
                    pass
            else:
                self.signal(sig)
            try:
                self.popen.wait(grace)
            except subprocess.TimeoutExpired:
                continue
        # Reap any stragglers left in the group (children of the node).
        try:
            os.killpg(self.popen.pid, signal.SIGKILL)
        except (ProcessLookupError, PermissionError):
            pass
        return self.popen.wait()

    def kill(self) -> None:
        """SIGKILL, as a crash would."""
        self.ended_on_purpose = True
        self.signal(signal.SIGKILL)
        self.popen.wait()


def _params_file(path: Path, params: Mapping[str, Any]) -> Path:
    path.write_text(yaml.safe_dump({"/**": {"ros__parameters": dict(params)}},
                                   default_flow_style=False))
    return path


class ProcessGraph:
    """A set of node processes sharing one environment and one log folder."""

    def __init__(self, log_dir: Path, env: Mapping[str, str]) -> None:
        self.log_dir = Path(log_dir)
        self.log_dir.mkdir(parents=True, exist_ok=True)
        self.env = dict(env)
        self.processes: list[NodeProcess] = []

    def start(self, executable: str, *, name: str | None = None,
              params: Mapping[str, Any] | None = None,
              params_files: list[str | Path] = (), remap: Mapping[str, str] | None = None,
              args: list[str] = (), env: Mapping[str, str] | None = None,
              expected_returncodes: tuple[int, ...] = (0,),
              netns: str | None = None, namespace: str = "") -> NodeProcess:
        """Start ``executable`` as a node process.

        ``name`` renames the node (``__node:=``) and names its log file; ``namespace``
        puts it (and every relative name it uses) under that ROS namespace (``__ns:=``);
        ``params`` are written to a params file; ``netns`` runs it inside that network
        namespace.
        """
        label = name or executable
        if namespace:
            label = f"{namespace.strip('/').replace('/', '.')}.{label}"
        n = sum(1 for p in self.processes if p.name == label)
        tag = label if n == 0 else f"{label}-{n}"
        argv = [find_executable(executable), *args, "--ros-args"]
        if name:
            argv += ["-r", f"__node:={name}"]
        if namespace:
            argv += ["-r", f"__ns:=/{namespace.strip('/')}"]
        for f in params_files:
            argv += ["--params-file", str(f)]
        if params:
            argv += ["--params-file", str(_params_file(self.log_dir / f"{tag}.params.yaml",
                                                       params))]
        for a, b in (remap or {}).items():
            argv += ["-r", f"{a}:={b}"]
        if netns:
            argv = ["ip", "netns", "exec", netns, *argv]
        log_path = self.log_dir / f"{tag}.log"
        out = open(log_path, "w")
        try:
            popen = subprocess.Popen(argv, stdout=out, stderr=subprocess.STDOUT,
                                     stdin=subprocess.DEVNULL,
                                     env=dict(self.env, **(env or {})),
                                     start_new_session=True, preexec_fn=_die_with_parent)
        finally:
            out.close()
        proc = NodeProcess(tag, argv, log_path, popen, tuple(expected_returncodes))
        self.processes.append(proc)
        return proc

    def stop_all(self, timeout: float = 10.0) -> dict[str, int]:
        """Stop every process, most recently started first; their exit codes."""
        codes = {}
        for proc in reversed(self.processes):
            codes[proc.name] = proc.stop(timeout)
        return codes

    def __enter__(self) -> ProcessGraph:
        return self

    def __exit__(self, *exc) -> None:
        self.stop_all()
