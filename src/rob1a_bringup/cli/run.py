"""``rob1a run``: one whole lab run from the command line (the run itself is
:mod:`rob1a_bringup.run.pipeline`)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Callable

from rob1a_bringup.cli.foxglove import start_run_server
from rob1a_bringup.run.request import LabRunError

if TYPE_CHECKING:
    from rclpy.context import Context
    from rclpy.executors import Executor

    from rob1a_bringup.run.controller import Attach, Controller
    from rob1a_bringup.run.pipeline import FinishedRun
    from rob1a_bringup.run.request import RunRequest

__all__ = ["add_run_arguments", "print_run_end", "run_command", "run_request_from_args"]


def add_run_arguments(sub) -> None:
    """The ``run`` sub-command and its options."""
    run = sub.add_parser("run", help="a whole lab run: sim + filters + control, recorded and summarised")
    run.add_argument("--scene", default="basic", help="scene name or file (default basic)")
    run.add_argument("--robot", help="rob1a, p3dx or a robot file (default: the scene's robot, else rob1a)")
    run.add_argument("--scenario", help="scenario name or file (default square, when no other controller is given)")
    run.add_argument("--seed", type=int, default=0, help="seed of every random draw (default 0)")
    run.add_argument("--mode", choices=("fast", "realtime"), default="fast")
    run.add_argument("--rtf", type=float, default=1.0, help="real-time factor in realtime mode")
    run.add_argument("--max-time", type=float, default=600.0, help="sim seconds before the run is stopped")
    run.add_argument("--processes", action="store_true", help="each node in its own process, over DDS")
    run.add_argument("--run", help="run description under config/runs (default lab; program with --program, node with --node)")
    run.add_argument("--program", metavar="PROGRAM.py", help="run your own program (rob1a_v02, vrep/sim or the "
                     "ZMQ client) as the controller, in place of the filters and control (docs/programs.md)")
    run.add_argument("--lua", metavar="SCRIPT.lua", help="run a CoppeliaSim child script as the controller "
                     "(sysCall_init, sysCall_actuation, ...; docs/vrep.md)")
    run.add_argument("--node", metavar="MODULE:CLASS", help="your own rclpy node class as the controller, in this "
                     "process (my_node:MyNode or path/my_node.py:MyNode; docs/own_controller.md)")
    run.add_argument("--node-cmd", metavar="COMMAND", help="your own node's command as the controller, in its own "
                     "process (e.g. \"python my_node.py\"; docs/own_controller.md)")
    run.add_argument("-p", "--param", action="append", default=[], metavar="NODE.PARAM=VALUE",
                     help="override a node parameter, e.g. -p control.period=0.1 (repeatable)")
    run.add_argument("-o", "--out", help="run folder (default runs/<scene>-<scenario>-seed<N>-<time>)")
    run.add_argument("--quiet", action="store_true", help="no live status line")
    run.add_argument("--verbose", action="store_true", help="show the nodes' log messages")
    run.add_argument("--view", action="store_true", help="serve the live web view of the run (docs/view.md)")
    run.add_argument("--view-host", default="127.0.0.1", help="address of the live view (default 127.0.0.1)")
    run.add_argument("--view-port", type=int, default=8765, help="port of the live view, 0 = any free one")
    run.add_argument("--foxglove", action="store_true", help="serve the run to Foxglove (WebSocket, every topic "
                     "as on the wire; docs/tools.md#foxglove)")
    run.add_argument("--foxglove-host", default="127.0.0.1", help="address of the Foxglove server (default 127.0.0.1)")
    run.add_argument("--foxglove-port", type=int, default=8765,
                     help="port of the Foxglove server, or the next free one; 0 = any free one (default 8765)")


def controller_from_args(args: argparse.Namespace) -> Controller:
    """The one controller ``rob1a run``'s options name (none: the scenario ``square``)."""
    from rob1a_bringup.controllers.choice import choose_controller

    if args.node and args.node_cmd:
        raise LabRunError("--node and --node-cmd: give one (your node in this process, or its command)")
    given = [f"--{name.replace('_', '-')}" for name in ("scenario", "program", "lua", "node", "node_cmd")
             if getattr(args, name)]
    if len(given) > 1:
        raise LabRunError(f"{' and '.join(given)}: give one controller")
    return choose_controller(scenario=args.scenario, program=args.program, lua=args.lua, node=args.node,
                             node_cmd=args.node_cmd, verbose=args.verbose)


def run_request_from_args(args: argparse.Namespace) -> RunRequest:
    """The :class:`~rob1a_bringup.run.request.RunRequest` of ``rob1a run``'s arguments
    (checked as it is built: a bad value raises a Rob1aError)."""
    from rob1a_bringup.run.request import RunRequest

    return RunRequest(scene=args.scene, controller=controller_from_args(args), robot=args.robot, seed=args.seed,
                      mode=args.mode, rtf=args.rtf, max_time=args.max_time, processes=args.processes,
                      run_description=args.run, params=tuple(args.param), out=Path(args.out) if args.out else None,
                      verbose=args.verbose)


def run_command(args: argparse.Namespace) -> int:
    """``rob1a run``: the exit code (0: succeeded, or a program or node finished; 1 otherwise;
    2 bad input; 3 void; 130 interrupted)."""
    from rob1a_bringup.run import pipeline
    from rob1a_interfaces.errors import Rob1aError
    from rob1a_interfaces.ros.domain import use_localhost_discovery

    use_localhost_discovery()
    status = None if args.quiet or not sys.stderr.isatty() else _status_printer()
    server = None
    taps: tuple = ()
    try:
        request = run_request_from_args(args)
        if args.foxglove:
            # The live view takes its port when the run starts: the same port (both default
            # to 8765) leaves it to the view, the Foxglove server takes the next free one.
            clash = args.view and args.view_port == args.foxglove_port and args.foxglove_port != 0
            server, taps = start_run_server(args.foxglove_host, args.foxglove_port + clash)
            print(f"foxglove: {server.url}  (open it in Foxglove: Open connection > Foxglove WebSocket)", flush=True)
        finished = pipeline.run(request, status=status, notice=_notice,
                                attach=_live_view(args) if args.view else None, recording_taps=taps)
    except Rob1aError as exc:
        _clear_status(status)
        print(f"rob1a run: error: {exc}", file=sys.stderr)
        return 2
    finally:
        if server is not None:
            server.stop()
    _clear_status(status)
    return print_run_end(finished)


def print_run_end(finished: FinishedRun) -> int:
    """What ``rob1a run`` prints at the end (the summary table and the run folder, or the
    interruption); returns the exit code."""
    from rob1a_bringup.run.map_files import map_line
    from rob1a_bringup.run.pipeline import controller_files
    from rob1a_bringup.run.results import exit_code, format_summary

    outcome, summary, out = finished.outcome, finished.summary, finished.prepared.out
    if outcome.result == "interrupted":
        print(f"interrupted at t = {outcome.sim_time:.1f} s, bag closed; run folder {out} "
              f"({', '.join(finished.written)})", file=sys.stderr)
        return exit_code(outcome, summary)
    print(format_summary(summary) + (f"\n{map_line(summary['map'])}" if summary.get("map") else ""))
    print(f"run folder: {out}  (bag/, run.log, trajectory.csv, summary.json, "
          f"{controller_files(summary)}plot: {out / 'plot.png'})")
    if outcome.result == "void":
        print(f"rob1a run: error: {outcome.reason}", file=sys.stderr)
    return exit_code(outcome, summary)


def _notice(text: str) -> None:
    print(f"rob1a run: {text}", file=sys.stderr, flush=True)


def _live_view(args: argparse.Namespace) -> Attach:
    """``--view``: the live web view next to the run (rob1a_bringup.view, docs/view.md)."""
    def attach(context: Context, executor: Executor) -> Callable[[], None]:
        from rob1a_bringup.view import ViewError, start_live_view

        try:
            url, stop = start_live_view(context, executor, args.view_host, args.view_port)
        except ViewError as exc:  # the live view could not start (port in use): bad input
            raise LabRunError(str(exc)) from None
        print(f"live view: {url}", flush=True)
        return stop
    return attach


def _status_printer() -> Callable[[str], None]:
    def show(line: str) -> None:
        sys.stderr.write("\r" + line[:110])
        sys.stderr.flush()
    return show


def _clear_status(status: Callable[[str], None] | None) -> None:
    if status is not None:
        sys.stderr.write("\r" + " " * 100 + "\r")
