"""A learner's own ROS 2 node as the run's controller: ``rob1a run --node`` / ``--node-cmd``.

The run description ``node`` (sim + filters; any other description's ``control`` node is
left out) runs with the learner's node in place of the reference control node:

- ``--node SPEC`` (:mod:`rob1a_bringup.node_spec`): the class is built in this process as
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
"""

from __future__ import annotations

import dataclasses
import json
import math
import signal
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field
from datetime import datetime
from pathlib import Path
from typing import Any, Mapping, Sequence

import yaml

from rob1a_bringup.node_spec import (NodeCommand, NodeSpec, NodeSpecError, describe_exception, load_node_class,
                                     parse_node_cmd, parse_node_spec)
from rob1a_bringup.program_run import ProgramEnd, stop_process, traceback_tail
from rob1a_bringup.run_description import RunDescription
from rob1a_interfaces.errors import Rob1aError

__all__ = ["NODE_LOG", "NODE_START_TIMEOUT_S", "NO_TICK_TIMEOUT_S", "NodeRunRequest", "NodeStart",
           "node_run_argv", "run_node_controller", "run_node_lab"]

NODE_LOG = "node.log"
NODE_START_TIMEOUT_S = 30.0
"""Wall seconds a ``--node-cmd`` process has to put its node in the ROS graph."""
NO_TICK_TIMEOUT_S = 20.0
"""Wall seconds a lockstep node has, once the sim started, to acknowledge its first tick."""
PARAM_SERVICE_TIMEOUT_S = 5.0
"""Wall seconds a discovered node has to offer its parameter services (else it counts as plain)."""
PARAM_NAMES = ("participant", "lockstep")
"""What tells a lockstep participant (LockstepController, ControlNode) from a plain node."""


@dataclass(frozen=True)
class NodeRunRequest:
    """One ``rob1a run`` with a learner's node (``node`` or ``command``, not both)."""

    scene: str
    node: NodeSpec | None = None
    command: NodeCommand | None = None
    robot: str | None = None
    seed: int = 0
    mode: str = "fast"
    rtf: float = 1.0
    max_time: float = 600.0
    node_params: Mapping[str, Any] = field(default_factory=dict)           # -p node.NAME=VALUE
    overrides: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)  # -p sim.X / filters.X
    run: str | None = None
    out: Path | None = None
    quiet: bool = False
    verbose: bool = False
    attach: Any = None   # RunSettings.attach (the live view of --view)

    @property
    def label(self) -> str:
        if self.node is not None:
            return self.node.label
        assert self.command is not None
        return " ".join(Path(w).name if i == 0 else w for i, w in enumerate(self.command.argv))


def node_run_argv(node: NodeSpec, *, scene: str | Path, seed: int, out: str | Path, max_time: float | None = None,
                  run: str | None = None, extra: Sequence[str] = ()) -> list[str]:
    """The command of one ``rob1a run --node`` in its own process (what a grader starts per
    track and seed: nothing of one learner's run is shared with the next)."""
    argv = [sys.executable, "-m", "rob1a_bringup.cli", "run", "--scene", str(scene), "--seed", str(seed),
            *node.cli_args(), "--quiet", "-o", str(out)]
    if max_time is not None:
        argv += ["--max-time", f"{max_time:g}"]
    if run:
        argv += ["--run", run]
    return [*argv, *extra]


def split_node_params(texts: Sequence[str]) -> tuple[dict[str, Any], dict[str, dict[str, Any]]]:
    """``-p`` texts of a node run: ``node.NAME=VALUE`` for the learner's node, the others per
    node of the run (``sim.X``, ``filters.X``); ``control.X`` is refused (no control node)."""
    from rob1a_bringup.lab_run import LabRunError
    from rob1a_bringup.run_description import parse_override

    node_params: dict[str, Any] = {}
    overrides: dict[str, dict[str, Any]] = {}
    for text in texts:
        try:
            name, param, value = parse_override(text)
        except ValueError as exc:
            raise LabRunError(str(exc)) from None
        if name == "control":
            raise LabRunError(f"-p {text}: with --node your node is the controller: its parameters are "
                              "-p node.NAME=VALUE")
        (node_params if name == "node" else overrides.setdefault(name, {}))[param] = value
    return node_params, overrides


def run_node_lab(args: Any) -> int:
    """``rob1a run --node`` / ``--node-cmd`` from the parsed command line; the exit code."""
    from rob1a_bringup.lab_run import LabRunError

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
        from rob1a_bringup.lab_run import _live_view  # the same --view as every run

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
    inputs: Any          # rob1a_bringup.lab_run.CheckedInputs, the node standing in the scenario's place
    description: RunDescription
    out: Path
    metadata: dict[str, str]
    node_class: type | None
    layout: str


def prepare_node_run(request: NodeRunRequest) -> PreparedNodeRun:
    """Check everything (the node can be built, the scene, robot and run description, the
    overrides) and create the run folder; raises LabRunError before anything starts."""
    from rob1a_bringup.lab_run import CheckedInputs, LabRunError
    from rob1a_bringup.output_folder import make_output_folder
    from rob1a_bringup.run_checks import RunCheckError, check_overrides
    from rob1a_bringup.run_description import load_run_description
    from rob1a_interfaces.config import ConfigError
    from rob1a_interfaces.robot import load_robot
    from rob1a_sim import check_start_clear, load_scene

    if not math.isfinite(request.rtf) or request.rtf <= 0 or request.rtf > 1000:
        raise LabRunError(f"--rtf must be a number in (0, 1000], got {request.rtf}")
    if not math.isfinite(request.max_time) or request.max_time <= 0:
        raise LabRunError(f"--max-time must be a positive number of sim seconds, got {request.max_time}")
    if not 0 <= request.seed <= 2**31 - 1:
        raise LabRunError(f"--seed must be an integer in [0, 2147483647], got {request.seed}")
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
    from rob1a_bringup.lab_run import LabRunError, summarize_run
    from rob1a_bringup.runner import RunSettings, execute_run
    from rob1a_interfaces.ros.shm_cleanup import clean_stale_shm

    request = prepared.request
    controller: _LearnerNode = (_InProcessNode(request, prepared.node_class) if prepared.node_class is not None
                                else _NodeProcess(request))
    clean_stale_shm()
    settings = RunSettings(description=prepared.description, out_dir=prepared.out, run_metadata=prepared.metadata,
                           status=status, max_wall=_max_wall(request, realtime=request.mode == "realtime"),
                           verbose=request.verbose, realtime=request.mode == "realtime", stop=stop,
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
    from rob1a_bringup.interrupts import StopRequests
    from rob1a_bringup.lab_run import EXIT_INTERRUPTED, EXIT_VOID, format_summary, write_run_folder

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


def _max_wall(request: NodeRunRequest, *, realtime: bool) -> float:
    return max(60.0, request.max_time / (request.rtf if realtime else 1.0) * 2 + 60)


def _status_printer():
    def show(line: str) -> None:
        sys.stderr.write("\r" + line[:110])
        sys.stderr.flush()
    return show


@dataclass
class NodeStart:
    """What a learner's node needs from the runner when the run starts (before the sim)."""

    settings: Any                  # the run's RunSettings (max_wall is adjusted to the mode)
    description: RunDescription    # with the run's identity (the sim is adapted to the node)
    monitor: Any                   # the run's RunMonitorNode (graph queries, the end result, the run log)
    spin: Any                      # spin(timeout_s): one turn of the run's executor
    domain_id: int
    child_env: dict[str, str]      # environment of a node process (the run's domain)
    pass_fds: tuple[int, ...]      # descriptors a node process keeps (the domain's lock)
    run_id: str
    stop: Any                      # StopRequests


class _LearnerNode:
    """The learner's node as the runner sees it (either kind): started before the sim,
    checked each turn of the run loop, closed at the end."""

    def __init__(self, request: NodeRunRequest) -> None:
        self.request = request
        self.lockstep = True
        self.participant = "control"
        self.names: list[str] = []
        self.mode = request.mode
        self.decision = ""
        self._monitor: Any = None
        self._result_pub: Any = None
        self._sim_started = 0.0
        self.exit_code: int | None = None

    # -- the runner's side -----------------------------------------------------------------

    def start(self, start: NodeStart) -> RunDescription:
        """Start the node, decide lockstep or realtime, return the description to run."""
        from std_msgs.msg import String

        from rob1a_interfaces import topics
        from rob1a_interfaces.ros import qos

        self._monitor = start.monitor
        self._result_pub = start.monitor.create_publisher(String, topics.CONTROL_RESULT, qos.STATUS)
        params_dir = start.settings.out_dir / "params"
        params_dir.mkdir(parents=True, exist_ok=True)
        params_file = params_dir / "node.yaml"
        params = {"use_sim_time": True, "run_id": start.run_id, **self.request.node_params}
        params_file.write_text(yaml.safe_dump({"/**": {"ros__parameters": params}}, sort_keys=False))
        found = self._launch(start, params_file)
        if found is None:
            return start.description   # stopped by the user while starting
        participant, lockstep = found
        self.lockstep = isinstance(participant, str) and bool(participant) and lockstep is not False
        if self.lockstep:
            self.participant = str(participant)
            self.decision = f"node {self.request.label}: lockstep participant {self.participant!r}"
        else:
            self.mode = "realtime"
            why = ("its parameter lockstep is false" if participant
                   else "it declares no 'participant' parameter; a LockstepController would")
            self.decision = (f"node {self.request.label} does not take part in the lockstep ({why}): the run is "
                             f"realtime without lockstep at {self.request.rtf:g}x (--rtf)")
            print(f"rob1a run: {self.decision}", file=sys.stderr, flush=True)
            start.settings.max_wall = _max_wall(self.request, realtime=True)
        from rob1a_bringup.monitor_node import LogLine

        start.monitor.log.append(LogLine(0.0, self.decision))
        self._sim_started = time.monotonic()
        return _adapt(start.description, lockstep=self.lockstep, participant=self.participant)

    def check(self) -> ProgramEnd | None:
        """The end of the run when the node ended it (or the time limit came), else None."""
        end = self._ended()
        if end is not None:
            return end
        monitor = self._monitor
        if monitor.sim_finished_at is not None:
            return ProgramEnd("time limit", f"the run reached --max-time (t = {monitor.sim_time:g} s) without a "
                              "control/result from the node")
        if (self.lockstep and monitor.first_tick is None
                and time.monotonic() - self._sim_started > NO_TICK_TIMEOUT_S):
            return ProgramEnd("crashed", f"the node declares the lockstep participant {self.participant!r} but "
                              f"acknowledged no tick within {NO_TICK_TIMEOUT_S:g} s (does its LockstepController "
                              "get spun?)")
        return None

    def finish(self, end: ProgramEnd) -> None:
        """The node's end as the run's result: the sim freezes the marks there."""
        from std_msgs.msg import String

        from rob1a_bringup.monitor_node import LogLine

        for line in end.log_lines:
            self._monitor.log.append(LogLine(self._monitor.sim_time, line))
        self._result_pub.publish(String(data=json.dumps({"result": end.result, "reason": end.reason,
                                                         "sim_time_s": round(self._monitor.sim_time, 4)})))

    def summary(self) -> dict[str, Any]:
        """What summary.json says about the node."""
        return {"node": self.request.label, "names": self.names, "lockstep": self.lockstep,
                "participant": self.participant if self.lockstep else None, "mode": self.mode,
                "decision": self.decision, "exit_code": self.exit_code}

    # -- per kind ----------------------------------------------------------------------------

    def _launch(self, start: NodeStart, params_file: Path) -> tuple[Any, Any] | None:
        raise NotImplementedError

    def _ended(self) -> ProgramEnd | None:
        raise NotImplementedError

    def close(self) -> None:
        raise NotImplementedError


def _adapt(description: RunDescription, *, lockstep: bool, participant: str) -> RunDescription:
    """The sim waits for the node's participant, or (a plain node) runs realtime, unlocked."""
    from rob1a_bringup.run_description import NodeDescription

    nodes = []
    for node in description.nodes:
        params = dict(node.parameters)
        if "lockstep_participants" in params:
            if lockstep:
                params["lockstep_participants"] = [participant]
            else:
                params.update(lockstep=False, mode="realtime")
        nodes.append(NodeDescription(node.name, node.entry, params))
    return dataclasses.replace(description, nodes=tuple(nodes))


class _InProcessNode(_LearnerNode):
    """``--node``: the class built on rclpy's default context, spun in its own thread."""

    def __init__(self, request: NodeRunRequest, cls: type) -> None:
        super().__init__(request)
        self.cls = cls
        self.node: Any = None
        self._executor: Any = None
        self._thread: threading.Thread | None = None
        self._quit = threading.Event()
        self._error: BaseException | None = None
        self._context: Any = None

    def _launch(self, start: NodeStart, params_file: Path) -> tuple[Any, Any] | None:
        import rclpy
        from rclpy.signals import SignalHandlerOptions

        from rob1a_interfaces.ros.entry import events_executor

        if rclpy.ok():
            raise NodeSpecError(f"--node {self.request.label}: rclpy's default context is already in use in this "
                                "process (run the node with --node-cmd)")
        log_args = [] if self.request.verbose else ["--log-level", "warn"]
        rclpy.init(args=["--ros-args", "--params-file", str(params_file), *log_args], domain_id=start.domain_id,
                   signal_handler_options=SignalHandlerOptions.NO)
        from rclpy.utilities import get_default_context

        self._context = get_default_context()
        try:
            self.node = self.cls()
        except Exception as exc:
            raise NodeSpecError(f"--node {self.request.label}: {self.cls.__name__}() raised "
                                f"{describe_exception(exc)}") from None
        self.names = [self.node.get_name()]
        unknown = sorted(name for name in self.request.node_params if not self.node.has_parameter(name))
        if unknown:
            names = ", ".join(sorted(self.node.get_parameters_by_prefix("")))
            raise NodeSpecError(f"-p node.{unknown[0]}: node {self.names[0]} ({self.request.label}) has no "
                                f"parameter {unknown[0]!r} (its parameters: {names})")
        participant = self.node.get_parameter("participant").value if self.node.has_parameter("participant") else None
        lockstep = self.node.get_parameter("lockstep").value if self.node.has_parameter("lockstep") else None
        self._executor = events_executor(context=self._context)
        self._executor.add_node(self.node)
        self._thread = threading.Thread(target=self._spin, name=f"node {self.request.label}", daemon=True)
        self._thread.start()
        return participant, lockstep

    def _spin(self) -> None:
        from rclpy.executors import ExternalShutdownException

        try:
            while not self._quit.is_set() and self._context.ok():
                self._executor.spin_once(timeout_sec=0.05)
        except ExternalShutdownException:
            pass   # the node shut its context down: its end
        except BaseException as exc:  # the learner's callback raised: the run's end, not the runner's
            self._error = exc

    def _ended(self) -> ProgramEnd | None:
        if self._thread is None or self._thread.is_alive():
            return None
        t = self._monitor.sim_time
        if self._error is not None:
            text = describe_exception(self._error)
            return ProgramEnd("crashed", f"the node raised {text} at t = {t:.2f} s", [f"node: {text}"])
        return ProgramEnd("finished", f"the node shut down at t = {t:.2f} s")

    def close(self) -> None:
        import rclpy

        self._quit.set()
        if self._thread is not None:
            self._thread.join(timeout=5.0)
        if self._executor is not None:
            self._executor.shutdown()
        if self.node is not None:
            try:
                self.node.destroy_node()
            except Exception:  # a node already destroyed with its context
                pass
        if self._context is not None:
            self._context.try_shutdown()
            rclpy.try_shutdown()   # and a fresh default context for the next run of this process


class _NodeProcess(_LearnerNode):
    """``--node-cmd``: the command in its own process; its node found in the graph."""

    def __init__(self, request: NodeRunRequest) -> None:
        super().__init__(request)
        assert request.command is not None
        self.command = request.command
        self.proc: subprocess.Popen | None = None
        self._log: Any = None
        self.log_path: Path | None = None
        self._ours: set[str] = set()

    def _launch(self, start: NodeStart, params_file: Path) -> tuple[Any, Any] | None:
        from rob1a_interfaces.children import ParentPipe, start_child

        self.log_path = log_path = start.settings.out_dir / NODE_LOG
        self._log = open(log_path, "wb")  # noqa: SIM115 - closed in close()
        self._pipe = ParentPipe()
        # The run's own nodes (the monitor, a live view) are in the graph already; the sim,
        # the filters and the recorder come after the learner's node.
        self._ours = {f"{ns.rstrip('/')}/{name}" for name, ns in start.monitor.get_node_names_and_namespaces()}
        self._ours |= {"/recorder", *(f"/{n.name}" for n in start.description.nodes)}
        self.proc = start_child([*self.command.argv, "--ros-args", "--params-file", str(params_file)],
                                pipe=self._pipe, pass_fds=start.pass_fds, env=start.child_env,
                                stdout=self._log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                start_new_session=True)
        return self._discover(start)

    def _discover(self, start: NodeStart) -> tuple[Any, Any] | None:
        """Wait for the command's node(s) in the graph and ask each for its lockstep parameters."""
        from rclpy.parameter_client import AsyncParameterClient

        monitor = start.monitor
        clients: dict[str, tuple[Any, Any]] = {}
        seen_at: dict[str, float] = {}
        answers: dict[str, tuple[Any, Any]] = {}
        deadline = time.monotonic() + NODE_START_TIMEOUT_S
        first_answer: float | None = None
        while True:
            start.spin(0.02)
            if start.stop.requested:
                return None
            assert self.proc is not None
            if self.proc.poll() is not None:
                raise NodeSpecError(f"--node-cmd {self.command.text!r}: exited with code {self.proc.returncode} "
                                    f"before its node started: {self._last_line()}")
            now = time.monotonic()
            if now > deadline:
                raise NodeSpecError(f"--node-cmd {self.command.text!r}: no ROS node appeared within "
                                    f"{NODE_START_TIMEOUT_S:g} s (does it create and spin an rclpy node? "
                                    f"its output: {self.log_path})")
            for name, ns in monitor.get_node_names_and_namespaces():
                full = f"{ns.rstrip('/')}/{name}"
                if full not in self._ours and full not in clients:
                    clients[full] = (AsyncParameterClient(monitor, full), None)
                    seen_at[full] = now
                    self.names.append(name)
            for full, (client, future) in list(clients.items()):
                if full in answers:
                    continue
                if future is None and client.services_are_ready():
                    clients[full] = (client, client.get_parameters(list(PARAM_NAMES)))
                elif future is None and now - seen_at[full] > PARAM_SERVICE_TIMEOUT_S:
                    answers[full] = (None, None)   # no parameter services: not a LockstepController node
                    first_answer = first_answer or now
                elif future is not None and future.done():
                    values = future.result().values if future.result() is not None else []
                    answers[full] = tuple(_plain(v) for v in values) if len(values) == 2 else (None, None)
                    first_answer = first_answer or now
            for participant, lockstep in answers.values():
                if participant:
                    return participant, lockstep
            # A process may start several nodes: give the others a moment to answer too.
            if answers and len(answers) == len(clients) and first_answer is not None and now - first_answer > 1.0:
                return None, None

    def _last_line(self) -> str:
        tail = traceback_tail(self.log_path) if self.log_path is not None else []
        return tail[-1].strip() if tail else "(no output)"

    def _ended(self) -> ProgramEnd | None:
        if self.proc is None:
            return None
        code = self.proc.poll()
        if code is None:
            return None
        self.exit_code = code
        t = self._monitor.sim_time
        if code == 0:
            return ProgramEnd("finished", f"the node's process ended at t = {t:.2f} s")
        tail = traceback_tail(self.log_path, 6) if self.log_path is not None else []
        return ProgramEnd("crashed", f"the node's process ended with exit code {code} at t = {t:.2f} s: "
                          f"{self._last_line()}", [f"node: {line.strip()}" for line in tail])

    def close(self) -> None:
        if self.proc is not None and self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)   # rclpy's own handler: its main() ends cleanly
            try:
                self.proc.wait(timeout=3.0)
            except subprocess.TimeoutExpired:
                stop_process(self.proc)
        if self.proc is not None and self.exit_code is None:
            self.exit_code = self.proc.returncode
        if getattr(self, "_pipe", None) is not None:
            self._pipe.close()
        if self._log is not None:
            self._log.close()
            self._log = None

    def summary(self) -> dict[str, Any]:
        return {**super().summary(), "command": list(self.command.argv), "log": NODE_LOG}


def _plain(value: Any) -> Any:
    """A rcl_interfaces ParameterValue as Python (None when not set)."""
    from rclpy.parameter import parameter_value_to_python

    return None if value.type == 0 else parameter_value_to_python(value)

