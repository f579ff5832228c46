"""``rob1a run``: one whole lab run from the command line (the run itself is
:mod:`rob1a_bringup.run.pipeline`)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

__all__ = ["add_run_arguments", "run_command", "run_request_from_args"]


def add_run_arguments(sub) -> None:
    """The ``run`` sub-command and its options."""
    run = sub.add_parser("run", help="a whole lab run: sim + filters + control, recorded and summarised")
    run.add_argument("--scene", default="basic", help="scene name or file (default basic)")
    run.add_argument("--robot", help="rob1a, p3dx or a robot file (default: the scene's robot, else rob1a)")
    run.add_argument("--scenario", default="square", help="scenario name or file (default square)")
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



def run_request_from_args(args: argparse.Namespace):
    """The :class:`~rob1a_bringup.run.request.RunRequest` of ``rob1a run``'s arguments
    (checked as it is built: a bad value raises LabRunError)."""
    from rob1a_bringup.run.request import RunRequest

    return RunRequest(scene=args.scene, scenario=args.scenario, program=args.program, lua=args.lua,
                      robot=args.robot, seed=args.seed, mode=args.mode, rtf=args.rtf, max_time=args.max_time,
                      processes=args.processes, run_description=args.run, params=tuple(args.param),
                      out=Path(args.out) if args.out else None, quiet=args.quiet, verbose=args.verbose,
                      view=args.view, view_host=args.view_host, view_port=args.view_port)


def run_command(args: argparse.Namespace) -> int:
    from rob1a_bringup.run.pipeline import run_lab
    from rob1a_interfaces.errors import Rob1aError

    try:
        if args.node or args.node_cmd:
            from rob1a_bringup.controllers.node_run import run_node_lab  # a learner's node: its own typed request

            return run_node_lab(args)
        return run_lab(run_request_from_args(args))
    except Rob1aError as exc:
        print(f"rob1a run: error: {exc}", file=sys.stderr)
        return 2


