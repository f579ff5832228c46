"""A learner's own ROS 2 node as the run's controller: ``rob1a run --node`` / ``--node-cmd``.

The run description ``node`` (sim + filters; any other description's ``control`` node is
left out) runs with the learner's node in place of the reference control node:

- ``--node SPEC`` (:mod:`rob1a_bringup.controllers.node_spec`): the class is built in this process as
  ``Class()`` on rclpy's default context, initialised for the run with the run's domain and
  ``--ros-args --params-file`` holding its parameters (``use_sim_time``, ``run_id`` and
  every ``-p node.NAME=VALUE``), and spun by its own executor in its own thread. So a plain
  ``def __init__(self): super().__init__("my_controller")`` works, its parameters reach
  only its own node, and an exception or ``rclpy.shutdown()`` in it ends the run, not the
  runner.
- ``--node-cmd COMMAND``: the command in its own process (the current folder, output in
  ``RUN_FOLDER/node.log``), with ``--ros-args --params-file FILE`` appended, as ``ros2
  launch`` would; the run waits until its node is in the graph.

Before the sim is built the run decides how it goes: a node that declares the parameter
``participant`` (``LockstepController`` and the control node do, and leave ``lockstep``
true) is waited for under that name (fast lockstep, exact); any other node is a plain
rclpy node that never acknowledges ticks, so the sim runs in ``realtime`` without lockstep
at ``--rtf`` (said in one line on stderr, in ``run.log`` and in ``summary.json``).
A command's node is asked through its parameter services (rcl_interfaces GetParameters).

The run ends at the node's ``control/result`` (JSON in ``std_msgs/String``), at
``--max-time`` (``time limit``), or when the node ends (``finished``: its process exited
with 0 or it shut its context down; ``crashed``: an exception or another exit code),
marked there (the runner then publishes the result, which freezes the sim's marks).

The request and its checks are :mod:`rob1a_bringup.controllers.node_request`; the node as the runner
sees it :mod:`rob1a_bringup.controllers.node`, in this process
:mod:`rob1a_bringup.controllers.node_in_process`, as a command :mod:`rob1a_bringup.controllers.node_command`. This
module checks and runs the whole run (:func:`prepare_node_run`, :func:`execute_node_run`,
:func:`run_node_controller`) and keeps the names it always exported.
"""

from __future__ import annotations

import dataclasses
import sys
from dataclasses import dataclass
from datetime import datetime
from pathlib import Path
from typing import Any

from rob1a_bringup.controllers.node import NO_TICK_TIMEOUT_S, LearnerNode, NodeStart
from rob1a_bringup.controllers.node_command import NODE_LOG, NODE_START_TIMEOUT_S, NodeProcess
from rob1a_bringup.controllers.node_in_process import InProcessNode
from rob1a_bringup.controllers.node_request import NodeRunRequest, node_run_argv, split_node_params
from rob1a_bringup.controllers.node_spec import load_node_class, parse_node_cmd, parse_node_spec
from rob1a_bringup.run.description import RunDescription
from rob1a_bringup.run.request import wall_limit
from rob1a_interfaces.errors import Rob1aError

__all__ = ["NODE_LOG", "NODE_START_TIMEOUT_S", "NO_TICK_TIMEOUT_S", "NodeRunRequest", "NodeStart",
           "PreparedNodeRun", "execute_node_run", "node_run_argv", "prepare_node_run", "run_node_controller",
           "run_node_lab", "split_node_params"]


def run_node_lab(args: Any) -> int:
    """``rob1a run --node`` / ``--node-cmd`` from the parsed command line; the exit code."""
    from rob1a_bringup.run.pipeline import LabRunError

    if args.node and args.node_cmd:
        raise LabRunError("--node and --node-cmd: give one (your node in this process, or its command)")
    if getattr(args, "program", None) or getattr(args, "lua", None):
        raise LabRunError(f"--{'program' if getattr(args, 'program', None) else 'lua'} and --node: give one controller")
    if args.processes:
        raise LabRunError("--node runs your node in this process and --node-cmd in its own: drop --processes")
    node_params, overrides = split_node_params(args.param)
    request = NodeRunRequest(
        scene=args.scene, robot=args.robot, seed=args.seed, mode=args.mode, rtf=args.rtf, max_time=args.max_time,
        node=parse_node_spec(args.node) if args.node else None,
        command=parse_node_cmd(args.node_cmd) if args.node_cmd else None,
        node_params=node_params, overrides=overrides, run=args.run, out=Path(args.out) if args.out else None,
        quiet=args.quiet, verbose=args.verbose)
    if getattr(args, "view", False):
        from rob1a_bringup.run.pipeline import _live_view  # the same --view as every run

        request = dataclasses.replace(request, attach=_live_view(args))
    return run_node_controller(request)


@dataclass(frozen=True)
class _NodeInPlace:
    """The learner's node where a scenario would be (its name in the summary, no collision limit)."""

    name: str
    max_collisions: int | None = None


@dataclass(frozen=True)
class PreparedNodeRun:
    """A checked node run, ready to start: its inputs, its nodes (the control node left out),
    its (created) run folder; the node's class when it runs in this process."""

    request: NodeRunRequest
    inputs: Any          # rob1a_bringup.run.pipeline.CheckedInputs, the node standing in the scenario's place
    description: RunDescription
    out: Path
    metadata: dict[str, str]
    node_class: type | None
    layout: str


def prepare_node_run(request: NodeRunRequest) -> PreparedNodeRun:
    """Check everything (the node can be built, the scene, robot and run description, the
    overrides) and create the run folder; raises LabRunError before anything starts."""
    from rob1a_bringup.run.pipeline import CheckedInputs, LabRunError
    from rob1a_bringup.run.output_folder import make_output_folder
    from rob1a_bringup.run.checks import RunCheckError, check_overrides
    from rob1a_bringup.run.description import load_run_description
    from rob1a_interfaces.config import ConfigError
    from rob1a_interfaces.robot import load_robot
    from rob1a_sim import check_start_clear, load_scene

    cls = load_node_class(request.node) if request.node is not None else None   # before anything starts
    if cls is not None and request.node is not None and request.node.class_name is None:
        request = dataclasses.replace(request, node=dataclasses.replace(request.node, class_name=cls.__name__))
    try:
        scene = load_scene(request.scene)
        robot = load_robot(request.robot or scene.robot or "rob1a")
        check_start_clear(scene, robot)
    except Rob1aError as exc:
        raise LabRunError(str(exc)) from None
    inputs = CheckedInputs(scene, robot, _NodeInPlace(request.label), Path(request.label))
    variables = {"scene": str(scene.file), "robot": str(robot.file), "scenario": "", "seed": request.seed,
                 "mode": request.mode, "real_time_factor": float(request.rtf), "max_sim_time": float(request.max_time),
                 "sonars": list(robot.sonar_names)}
    try:
        description = load_run_description(request.run or "node", variables, request.overrides)
        check_overrides(description, request.overrides)
    except (ConfigError, RunCheckError) as exc:
        raise LabRunError(str(exc)) from None
    # The learner's node takes the control node's place in any run description.
    description = RunDescription(description.name, description.file,
                                 tuple(n for n in description.nodes if n.name != "control"))
    if request.node is not None:
        stem = request.node.class_name or request.node.module
    else:
        assert request.command is not None
        stem = Path(request.command.argv[-1]).stem
    out = request.out or Path("runs") / f"{scene.name}-{stem}-seed{request.seed}-{datetime.now():%Y%m%d-%H%M%S}"
    make_output_folder(out, "run folder")
    layout = "one process" if request.node is not None else "node in its own process"
    metadata = {"scene": str(scene.file), "robot": robot.name, "scenario": request.label, "seed": str(request.seed),
                "layout": layout, "mode": request.mode, "node": request.label}
    return PreparedNodeRun(request, inputs, description, out, metadata, cls, layout)


def execute_node_run(prepared: PreparedNodeRun, stop: Any, *, status: Any = None) -> tuple[Any, dict[str, Any]]:
    """Start the prepared run with the learner's node and watch it to its end (``stop``: the
    StopRequests noting Ctrl-C and SIGTERM); returns the RunOutcome and the summary."""
    from rob1a_bringup.run.pipeline import LabRunError, summarize_run
    from rob1a_bringup.run.engine import RunSettings, execute_run
    from rob1a_interfaces.ros.shm_cleanup import clean_stale_shm

    request = prepared.request
    controller: LearnerNode = (InProcessNode(request, prepared.node_class) if prepared.node_class is not None
                               else NodeProcess(request))
    clean_stale_shm()
    settings = RunSettings(description=prepared.description, out_dir=prepared.out, run_metadata=prepared.metadata,
                           status=status, max_wall=wall_limit(request.max_time, request.rtf, realtime=request.realtime),
                           verbose=request.verbose, realtime=request.realtime, stop=stop,
                           node=controller, attach=request.attach)
    outcome = execute_run(settings)
    if status:
        sys.stderr.write("\r" + " " * 100 + "\r")
    if outcome.exit_problem:
        raise LabRunError(outcome.exit_problem)
    summary = summarize_run(outcome, prepared.inputs, seed=request.seed, mode=controller.mode,
                            layout=prepared.layout)
    summary["lockstep"] = controller.lockstep
    summary["node"] = {**controller.summary(), "result_message": outcome.control_result}
    return outcome, summary


def run_node_controller(request: NodeRunRequest) -> int:
    """Check everything, run, write the run folder, print the summary; the exit code (0: the
    node's result ``succeeded`` or it ``finished``; 1 otherwise; 2 bad input; 3 void; 130
    interrupted). Bad input raises :class:`~rob1a_interfaces.errors.Rob1aError`."""
    from rob1a_bringup.run.interrupts import StopRequests
    from rob1a_bringup.run.pipeline import EXIT_INTERRUPTED, EXIT_VOID, format_summary, write_run_folder

    prepared = prepare_node_run(request)
    out = prepared.out
    status = None if request.quiet or not sys.stderr.isatty() else _status_printer()
    with StopRequests() as stop:
        outcome, summary = execute_node_run(prepared, stop, status=status)
        written = write_run_folder(out, outcome, summary)
        if outcome.result == "interrupted":
            print(f"interrupted at t = {outcome.sim_time:.1f} s, bag closed; run folder {out} ({', '.join(written)})",
                  file=sys.stderr)
            return EXIT_INTERRUPTED
        print(format_summary(summary))
        print(f"run folder: {out}  (bag/, run.log, trajectory.csv, summary.json, "
              f"{NODE_LOG + ', ' if request.command else ''}plot: {out / 'plot.png'})")
        if outcome.result == "void":
            print(f"rob1a run: error: {outcome.reason}", file=sys.stderr)
            return EXIT_VOID
        return 0 if summary["result"] in ("succeeded", "finished") else 1


def _status_printer():
    def show(line: str) -> None:
        sys.stderr.write("\r" + line[:110])
        sys.stderr.flush()
    return show
