"""The Jazzy ``main()`` of every rob1a node, in one place.

init, construct, spin (EventsExecutor: several times the message rate of the
single-threaded executor), and on the way out ``destroy_node()`` and ``try_shutdown()``.
Errors the user can fix (bad parameter, bad file) print one line and exit 2.

The executor is spun in 0.1 s slices (:class:`~rob1a_interfaces.ros.spinning.SpinSlices`)
rather than with ``spin()``: with the rclpy 7.1.6 wheels, ``EventsExecutor.spin()`` never
fires timers and does not return on SIGINT or SIGTERM, while a slice does both, and costs
less per message than a ``spin_once`` per callback.
"""

from __future__ import annotations

import gc
import io
import os
import sys
from typing import Callable, Sequence

import rclpy
from rclpy.executors import Executor, ExternalShutdownException
from rclpy.experimental import EventsExecutor
from rclpy.node import Node

from rob1a_interfaces.errors import Rob1aError
from rob1a_interfaces.ros.params import ParamSpec
from rob1a_interfaces.ros.spinning import SpinSlices

__all__ = ["check_arguments", "events_executor", "run_node", "usage"]


def events_executor(context=None) -> Executor:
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


def usage(prog: str, description: str, parameters: Sequence[ParamSpec]) -> str:
    """The ``--help`` text of a node's console script: how to start it and its parameters."""
    lines = [f"usage: {prog} [-h] [--ros-args [-p NAME:=VALUE ...] [--params-file FILE] [-r FROM:=TO ...]]",
             "", description, "", "ROS parameters (-p NAME:=VALUE):"]
    for spec in parameters:
        default = spec.default if not isinstance(spec.default, str) or spec.default else "''"
        lines.append(f"  {spec.name} ({spec.allowed()}, default {default}){' read-only' if spec.read_only else ''}")
        lines.append(f"      {spec.description}")
    return "\n".join(lines)


def check_arguments(prog: str, argv: Sequence[str], description: str,
                    parameters: Sequence[ParamSpec]) -> int | None:
    """Handle the arguments before ``--ros-args``: ``-h``/``--help`` prints the usage (exit
    0), anything else is refused in one line (exit 2). None: go on and start the node."""
    own = list(argv[1:])
    if "--ros-args" in own:
        own = own[:own.index("--ros-args")]
    if any(a in ("-h", "--help") for a in own):
        print(usage(prog, description, parameters))
        return 0
    if own:
        print(f"{prog}: error: unrecognized arguments: {' '.join(own)} (parameters go after --ros-args "
              f"as -p NAME:=VALUE; see {prog} --help)", file=sys.stderr)
        return 2
    return None


def run_node(prog: str, factory: Callable[[], Node], args: list[str] | None = None, *,
             parameters: Sequence[ParamSpec] = (), description: str = "") -> int:
    """Run one node until Ctrl-C or shutdown; returns the process exit code."""
    from rclpy.exceptions import ParameterException

    from rob1a_interfaces.children import watch_parent

    watch_parent()  # started by a runner: end with it
    argv = sys.argv if args is None else args
    answered = check_arguments(prog, argv, description, parameters)
    if answered is not None:
        return answered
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
        slices = SpinSlices(executor, node, 0.1)
        while rclpy.ok():
            slices.spin()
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
