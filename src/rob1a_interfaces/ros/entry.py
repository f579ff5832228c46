"""The Jazzy ``main()`` of every rob1a node, in one place.

init, construct, spin (EventsExecutor: several times the message rate of the
single-threaded executor), and on the way out ``destroy_node()`` and ``try_shutdown()``.
Errors the user can fix (bad parameter, bad file) print one line and exit 2.

The executor is spun in short ``spin_once`` slices rather than with ``spin()``: with the
rclpy 7.1.6 wheels, ``EventsExecutor.spin()`` never fires timers and does not return on
SIGINT or SIGTERM, while ``spin_once`` does both.
"""

from __future__ import annotations

import sys
from typing import Callable

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.experimental import EventsExecutor
from rclpy.node import Node

__all__ = ["USER_ERRORS", "run_node"]

USER_ERRORS: tuple[type[BaseException], ...] = (ValueError, FileNotFoundError)
"""Exception types whose message is meant for the user (ParameterError, ConfigError...)."""


def run_node(prog: str, factory: Callable[[], Node], args: list[str] | None = None) -> int:
    """Run one node until Ctrl-C or shutdown; returns the process exit code."""
    from rclpy.exceptions import ParameterException

    try:
        rclpy.init(args=sys.argv if args is None else args)
    except Exception as exc:  # rcl rejects malformed --ros-args before any node exists
        print(f"{prog}: error: bad --ros-args: {exc}", file=sys.stderr)
        return 2
    node = None
    try:
        node = factory()
        executor = EventsExecutor()
        executor.add_node(node)
        while rclpy.ok():
            executor.spin_once(timeout_sec=0.1)
        return 0
    except (KeyboardInterrupt, ExternalShutdownException):
        return 0
    except (*USER_ERRORS, ParameterException) as exc:
        print(f"{prog}: error: {exc}", file=sys.stderr)
        return 2
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
