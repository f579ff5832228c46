"""The Jazzy ``main()`` of every rob1a node, in one place.

init, construct, spin (EventsExecutor: several times the message rate of the
single-threaded executor), and on the way out ``destroy_node()`` and ``try_shutdown()``.
Errors the user can fix (bad parameter, bad file) print one line and exit 2.

The executor is spun in short ``spin_once`` slices rather than with ``spin()``: with the
rclpy 7.1.6 wheels, ``EventsExecutor.spin()`` never fires timers and does not return on
SIGINT or SIGTERM, while ``spin_once`` does both.
"""

from __future__ import annotations

import gc
import io
import os
import sys
from typing import Callable

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.experimental import EventsExecutor
from rclpy.node import Node

from rob1a_interfaces.errors import Rob1aError

__all__ = ["events_executor", "run_node"]


def events_executor(context=None) -> EventsExecutor:
    """An EventsExecutor, also where ``sys.stderr`` is no real file (pytest's capture, Jupyter):
    rclpy enables ``faulthandler`` on ``sys.stderr`` when it builds one, which needs a file
    descriptor, so the real standard error is lent for that moment."""
    try:
        return EventsExecutor(context=context)
    except io.UnsupportedOperation:
        saved = sys.stderr
        sys.stderr = sys.__stderr__
        try:
            return EventsExecutor(context=context)
        finally:
            sys.stderr = saved


def run_node(prog: str, factory: Callable[[], Node], args: list[str] | None = None) -> int:
    """Run one node until Ctrl-C or shutdown; returns the process exit code."""
    from rclpy.exceptions import ParameterException

    from rob1a_interfaces.children import watch_parent

    watch_parent()  # started by a runner: end with it
    argv = sys.argv if args is None else args
    for flag, path in zip(argv, argv[1:]):
        if flag == "--params-file" and not os.path.isfile(path):
            # rcl would print its own multi-line error first; say it in one line.
            print(f"{prog}: error: --params-file {path!r}: no such file", file=sys.stderr)
            return 2
    try:
        rclpy.init(args=argv)
    except Exception as exc:  # rcl rejects malformed --ros-args before any node exists
        print(f"{prog}: error: bad --ros-args: {exc}", file=sys.stderr)
        return 2
    node = None
    try:
        node = factory()
        executor = events_executor()
        executor.add_node(node)
        # Everything built at start-up lives as long as the node: keep it out of the
        # garbage collector's scans, so a full collection cannot stall a control period.
        gc.freeze()
        while rclpy.ok():
            executor.spin_once(timeout_sec=0.1)
        return 0
    except (KeyboardInterrupt, ExternalShutdownException):
        return 0
    except (Rob1aError, ParameterException) as exc:
        print(f"{prog}: error: {exc}", file=sys.stderr)
        return 2
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
