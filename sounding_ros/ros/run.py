"""The ``main()`` of every node: build it, spin it, shut it down cleanly.

As in ros2/examples: the node is built first (a configuration error is reported and
exits 2, after destroying what the failed constructor had already made), spun (on a
multi-threaded executor when it asks for threads) until SIGINT, SIGTERM or an external
shutdown, then destroyed and rclpy shut down. The exit is bounded (EXIT_WATCHDOG_S).
"""

from __future__ import annotations

import faulthandler
import signal
import sys
from collections.abc import Callable

import rclpy
from rclpy._rclpy_pybind11 import RCLError
from rclpy.executors import ExternalShutdownException, MultiThreadedExecutor
from rclpy.node import Node

from sounding_ros.config import ConfigError

__all__ = ["run_node", "EXIT_WATCHDOG_S"]

# A node told to stop must stop: if its teardown and the interpreter's exit together take
# longer than this, every thread's stack is written to stderr and the process exits 1
# (faulthandler), so a supervisor or a test sees where it hung instead of waiting on it.
# Assumed bound: a teardown takes well under a second here; the recorder's close of a
# large recording writes only its summary and indexes.
EXIT_WATCHDOG_S = 60.0


def _quiet_sigint(signum, frame) -> None:
    """SIGINT without KeyboardInterrupt: rclpy's own handler (which chains to this one)
    shuts the context down and the executor returns; a KeyboardInterrupt raised at an
    arbitrary point (a Future's __del__, say) would only print a traceback."""


def _build(cls: type[Node]) -> Node:
    """``cls()``, except that a constructor failing after rclpy's ``Node.__init__`` ran
    (the nodes check their parameters once they are declared) has its node destroyed
    before the error goes on, entities first and then the node, as ``destroy_node`` does
    to avoid a known hang (ros2/build_cop#248), instead of in whatever order its
    references happen to drop."""
    node = cls.__new__(cls)
    try:
        node.__init__()
    except BaseException:
        if hasattr(node, "_type_description_service"):  # Node.__init__ had finished
            # the base class's teardown: the subclass's own destroy_node may rely on
            # state its constructor never reached
            Node.destroy_node(node)
        raise
    return node


def run_node(make: type[Node], name: str, *, args: list[str] | None = None,
             threads: int | Callable[[Node], int] = 0) -> int:
    signal.signal(signal.SIGINT, _quiet_sigint)
    rclpy.init(args=args)
    node = None
    executor = None
    try:
        try:
            node = _build(make)
        except (ConfigError, ValueError, FileExistsError) as exc:
            print(f"{name}: configuration error: {exc}", file=sys.stderr)
            return 2
        n = threads(node) if callable(threads) else threads
        if n:
            executor = MultiThreadedExecutor(num_threads=n)
            executor.add_node(node)
            executor.spin()
        else:
            rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except RCLError:
        # SIGINT shut the context down between two checks of the executor: a shutdown
        # like the others (a real error with the context still valid is raised)
        if rclpy.ok():
            raise
    finally:
        faulthandler.dump_traceback_later(EXIT_WATCHDOG_S, exit=True)
        if executor is not None:
            executor.shutdown(timeout_sec=EXIT_WATCHDOG_S / 2)
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    # a node that failed at its job (the recorder after a failed write) says so in its
    # exit status, even when the failure came at shutdown
    return int(getattr(node, "exit_code", 0) or 0)
