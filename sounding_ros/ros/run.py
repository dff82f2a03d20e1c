"""The ``main()`` of every node: build it, spin it, shut it down cleanly.

As in ros2/examples: the node is built first (a configuration error is reported and
exits 2), spun (on a multi-threaded executor when it asks for threads) until SIGINT,
SIGTERM or an external shutdown, then destroyed and rclpy shut down.
"""

from __future__ import annotations

import signal
import sys
from collections.abc import Callable

import rclpy
from rclpy._rclpy_pybind11 import RCLError
from rclpy.executors import ExternalShutdownException, MultiThreadedExecutor
from rclpy.node import Node

from sounding_ros.config import ConfigError

__all__ = ["run_node"]


def _quiet_sigint(signum, frame) -> None:
    """SIGINT without KeyboardInterrupt: rclpy's own handler (which chains to this one)
    shuts the context down and the executor returns; a KeyboardInterrupt raised at an
    arbitrary point (a Future's __del__, say) would only print a traceback."""


def run_node(make: Callable[[], Node], name: str, *, args: list[str] | None = None,
             threads: int | Callable[[Node], int] = 0) -> int:
    signal.signal(signal.SIGINT, _quiet_sigint)
    rclpy.init(args=args)
    node = None
    try:
        try:
            node = make()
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
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    # a node that failed at its job (the recorder after a failed write) says so in its
    # exit status, even when the failure came at shutdown
    return int(getattr(node, "exit_code", 0) or 0)
