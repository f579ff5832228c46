"""The ``rob1a`` command line.

- ``rob1a run``: a whole lab run (sim + filters + control), recorded, with a live status
  line, a summary table and a run folder (bag, log, trajectory CSV, summary, plot).
- ``rob1a drive``: a Rob1A drives a square by wheel ticks through SimNode (a small demo of
  the lockstep without the filter and control packages).
- ``rob1a track``: write a new lab track from a seed.
- ``rob1a record``, ``rob1a bag info|repair``, ``rob1a plot``: recording tools.
- ``rob1a grade``: the batch grader.
- ``rob1a topic|node|param``: ros2cli look-alikes (:mod:`rob1a_bringup.cli.ros_tools`).
- ``rob1a view [bag]``: the live web view of a running stack, or a bag's replay.
- ``rob1a foxglove [bag]``: the stack (or a bag's replay) served to Foxglove; ``--layout PATH``
  writes the shipped Foxglove layout.
- ``rob1a compare``: report 003's Table II over wall-follow variants (no ROS; :mod:`rob1a_bringup.labs.compare`).
- ``rob1a map``: report 001's sonar map of a run (no ROS; :mod:`rob1a_bringup.labs.mapping`).

Every bad input gives one line naming what is wrong and exit code 2, no traceback. A run
stopped by Ctrl-C or SIGTERM exits 130 (its folder written from what was recorded); a run
made void by foreign ROS traffic in its domain exits 3.

The only room of rob1a_bringup with argparse, printing to the terminal and exit codes: one
module per command (``run``, ``grade``, ``labs``, ``view``, ``foxglove``, ``ros_tools``), each with its
``add_*_arguments`` and its ``*_command(args) -> exit code``.
"""

from __future__ import annotations

# Nothing of rob1a is imported with the package: a Ctrl-C that comes while `python -m
# rob1a_bringup.cli` starts must reach main()'s handler, not the import machinery.
import os
import sys

__all__ = ["main"]

_RECORDING_COMMANDS = {"record": "main_record", "bag": "main_bag", "plot": "main_plot"}
_ROS_TOOLS = ("topic", "node", "param")


def main(argv: list[str] | None = None) -> int:
    """The ``rob1a`` command; returns the exit code. A Ctrl-C before a run has taken over
    the signals (e.g. during imports) ends it quietly with exit code 130."""
    try:
        from rob1a_interfaces.children import watch_parent

        watch_parent()  # started by a grader: end with it
        return _main(argv)
    except KeyboardInterrupt:
        _interrupted()
    except ImportError as exc:
        # A Ctrl-C inside a C extension's import (rclpy's) comes back as an ImportError.
        if not _caused_by_interrupt(exc):
            raise
        _interrupted()
    return 130


def _caused_by_interrupt(exc: BaseException) -> bool:
    """True when a KeyboardInterrupt is among ``exc``'s causes or contexts."""
    seen: BaseException | None = exc
    while seen is not None:
        if isinstance(seen, KeyboardInterrupt):
            return True
        seen = seen.__cause__ or seen.__context__
    return False


def _interrupted() -> None:
    """A Ctrl-C before any run took over the signals: one line, exit 130, at once (nothing is
    recorded yet; the interpreter's shutdown is skipped, as a half-done import of rclpy's C
    extension could otherwise turn the exit into a death by SIGINT)."""
    print("rob1a: interrupted", file=sys.stderr, flush=True)
    sys.stdout.flush()
    os._exit(130)


def _main(argv: list[str] | None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    if argv and argv[0] in _RECORDING_COMMANDS:
        # The recording commands parse their own arguments (and --ros-args for record).
        import rob1a_recording as recording

        return getattr(recording, _RECORDING_COMMANDS[argv[0]])(argv[1:])
    if argv and argv[0] in _ROS_TOOLS:
        # ros2cli look-alikes: their own parser, verbs and options.
        from rob1a_bringup.cli.ros_tools import main as ros_tools_main

        return ros_tools_main(argv)
    from rob1a_bringup.cli import foxglove, grade, labs, run, view
    from rob1a_bringup.cli.parser import Parser

    parser = Parser(prog="rob1a", description="rob1a: the Rob1A lab on ROS 2; also: rob1a record | "
                    "bag info|repair <bag> | plot <bag> | topic | node | param (see rob1a record --help ...)")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=Parser)
    run.add_run_arguments(sub)
    labs.add_lab_arguments(sub)
    grade.add_grade_arguments(sub)
    view.add_view_arguments(sub.add_parser("view", help="web view of the running stack (or replay of a bag)"))
    foxglove.add_foxglove_arguments(sub)
    args = parser.parse_args(argv)
    handlers = {"run": run.run_command, "drive": labs.drive_command, "track": labs.track_command,
                "grade": grade.grade_command, "view": view.main_view, "foxglove": foxglove.foxglove_command,
                "map": labs.map_command,
                "compare": labs.compare_command, "vrep-files": labs.vrep_files_command,
                "vrep-run": labs.vrep_run_command}
    return handlers[args.command](args)

