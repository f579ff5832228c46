"""Runs a whole lab run: the nodes of a run description, recorded, watched, summarised.

Two layouts give the same run for the same seed (the lockstep sees to it):
- in-process (default): every node in this process on one EventsExecutor;
- ``processes``: each node in its own ``python -m <module>`` process over DDS, as a
  learner starts them in three terminals; the recorder and the monitor stay here.

Each run claims its own ROS domain id (:mod:`rob1a_interfaces.ros.domain`) and uses
localhost-only discovery, so parallel runs (a batch grader, parallel tests) never hear each
other; a node that is not the run's own and publishes on its topics makes the run void
(:mod:`rob1a_bringup.foreign_traffic`). Node processes die with the runner whatever kills
it (:mod:`rob1a_interfaces.children`). Ctrl-C and SIGTERM stop the run without raising
anywhere (:mod:`rob1a_bringup.interrupts`).
"""

from __future__ import annotations

import gc
import os
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable


from rob1a_bringup.interrupts import StopRequests
from rob1a_bringup.node_processes import start_node_processes, stop_node_processes
from rob1a_bringup.run_description import RunDescription, with_run_identity
from rob1a_bringup.run_watch import RunWatch
from rob1a_interfaces.children import ParentPipe
from rob1a_interfaces.errors import Rob1aError
from rob1a_interfaces.ros.domain import DomainClaim, process_domain

__all__ = ["RunOutcome", "RunSettings", "execute_run", "pick_domain_id"]


@dataclass
class RunSettings:
    """What to run and how."""

    description: RunDescription
    out_dir: Path
    processes: bool = False
    domain_id: int | None = None
    max_wall: float = 600.0          # wall seconds before the run is abandoned
    status: Callable[[str], None] | None = None   # live one-line status sink
    record: bool = True
    verbose: bool = False            # show the nodes' INFO log lines (in-process)
    realtime: bool = False           # paced by the wall clock (lowers this process's priority
                                     # below the node processes' with --processes)
    run_metadata: dict[str, str] = field(default_factory=dict)   # stored in the bag
    # Called with (context, executor) once they exist, e.g. to start the live view; what it
    # returns is called when the run ends.
    attach: Callable[[Any, Any], Callable[[], None]] | None = None
    stop: StopRequests | None = None  # Ctrl-C / SIGTERM noted by the caller (else by the run itself)
    foreign_check_period: float = 1.0  # wall seconds between looks for foreign traffic
    program: Path | None = None      # a student's program as the controller (rob1a_bringup.program_run)
    node: Any = None                 # a learner's node as the controller (rob1a_bringup.node_run)


@dataclass
class RunOutcome:
    """How a run ended and what the monitor saw."""

    result: str                       # succeeded | failed | interrupted | crashed | timeout | void
    reason: str
    sim_time: float
    wall_time: float
    control_result: dict | None
    marks: dict[str, str]
    marks_final: bool
    status: dict[str, str]
    log: list = field(default_factory=list)
    bag: Path | None = None
    exit_problem: str = ""
    subscribers: dict[str, int] = field(default_factory=dict)   # per topic, at the end of the run
    running_real_time_factor: float | None = None   # first tick to result, start-up left out
    domain_id: int | None = None
    program: dict[str, Any] | None = None   # the program's path, exit code, log (with RunSettings.program)


def pick_domain_id() -> int:
    """The domain id of this process's run, claimed for the process's life: the exported
    ROS_DOMAIN_ID when no other rob1a run holds it, else a free one (said in one line)."""
    return _claim().domain_id


def _claim() -> DomainClaim:
    claim = process_domain()
    if claim.note:
        print(claim.note, file=sys.stderr)
        claim.note = ""
    return claim


class _NodeRefused(Exception):
    pass


SPIN_BATCH = 32
"""Turns of a program's loop (a request served, or a slice) between the run's checks."""
LOOK_PERIOD = 0.05
"""Wall seconds of spinning between the run's checks (time, children, status, Ctrl-C). Each
return from the executor costs: 5 ms slices made a fast lab run about a quarter slower than
one slice for the whole run (6 alternating rounds, one process); at 50 ms no difference
shows."""


def execute_run(settings: RunSettings) -> RunOutcome:
    """Run to the controller's result (or a timeout, crash or Ctrl-C); record the bag."""
    import rclpy
    from rclpy.context import Context
    from rclpy.exceptions import ParameterException
    from rclpy.parameter import Parameter
    from rclpy.signals import SignalHandlerOptions

    from rob1a_bringup.foreign_traffic import find_foreign_traffic
    from rob1a_bringup.monitor_node import RunMonitorNode
    from rob1a_interfaces.ros.entry import events_executor
    from rob1a_interfaces.ros.spinning import SpinSlices
    from rob1a_recording.recorder_node import RecorderNode

    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    if settings.stop is None:
        with StopRequests() as stop:
            settings.stop = stop
            try:
                return execute_run(settings)
            finally:
                settings.stop = None
    stop = settings.stop
    claim = _claim() if settings.domain_id is None else DomainClaim(settings.domain_id)
    domain_id = claim.domain_id
    settings.out_dir.mkdir(parents=True, exist_ok=True)
    context = Context()
    # Without --verbose only warnings and errors: the run log and the summary say the rest.
    ros_args = [] if settings.verbose else ["--ros-args", "--log-level", "warn"]
    rclpy.init(args=ros_args, context=context, domain_id=domain_id, signal_handler_options=SignalHandlerOptions.NO)
    nodes: list[Any] = []
    children: list[tuple[str, subprocess.Popen, Path]] = []
    recorder = None
    executor = events_executor(context=context)
    started = time.monotonic()
    outcome_result, reason = "timeout", f"no result within {settings.max_wall:g} wall seconds"
    monitor = None
    detach: Callable[[], None] | None = None
    problem = ""
    subscribers: dict[str, int] = {}
    own_names = ["run_monitor"]
    pipe = ParentPipe() if settings.processes else None
    program = None
    try:
        monitor = RunMonitorNode(context=context)
        executor.add_node(monitor)
        from rob1a_interfaces.lockstep import new_run_id

        run_id = new_run_id()
        description = with_run_identity(settings.description, run_id, "recorder" if settings.record else None)
        if settings.attach is not None:
            detach = settings.attach(context, executor)
        learner = settings.node
        if learner is not None:
            # Before the sim: whether the learner's node takes part in the lockstep decides how it runs.
            description = _start_learner(learner, settings, description, monitor, executor, claim, run_id, stop)
            own_names += learner.names
        if settings.record:
            # The recorder acknowledges the first tick once every topic is subscribed: the
            # sim does not start before, so the bag holds the whole run in either layout.
            # Across processes it also waits until every node is discovered with all it publishes.
            recorder = RecorderNode(context=context, output=settings.out_dir / "bag",
                                    run_metadata={**settings.run_metadata, "run_id": run_id},
                                    lockstep_participant="recorder", run_id=run_id,
                                    wait_for_nodes=([n.name for n in description.nodes] if settings.processes
                                                    else []) + (learner.names if learner is not None else [])
                                    or None)
            executor.add_node(recorder)
            own_names.append(recorder.get_name())
        if settings.processes:
            assert pipe is not None
            own_names += [n.name for n in description.nodes]
            start_node_processes(children, description, settings.out_dir, claim, pipe, settings.verbose,
                                 settings.realtime)
            if settings.realtime:
                # The monitor and the recorder are not in the control chain: let the node
                # processes have the cores first, so the wall-clock period stays regular.
                os.nice(10)
        else:
            for node in description.nodes:
                cls = node.load_class()
                try:
                    instance = cls(context=context,
                                   parameter_overrides=[Parameter(k, value=v) for k, v in node.parameters.items()])
                except (Rob1aError, ParameterException) as exc:
                    # A node refused its parameters or files: bad input, said in one line.
                    raise _NodeRefused(f"node {node.name}: {exc}") from None
                nodes.append(instance)
                own_names.append(instance.get_name())
                executor.add_node(instance)
        # The executor runs in slices that a result (or a tick held for the program) ends
        # at once: see rob1a_interfaces.ros.spinning for what that saves against spin_once.
        slices = SpinSlices(executor, monitor, LOOK_PERIOD)
        monitor.on_result = slices.wake
        turn = slices.spin
        batch = 1
        if settings.program is not None:
            program = _start_program(settings, nodes, slices, stop, started, monitor)
            turn = program.turn
            batch = SPIN_BATCH
        controllers = []  # what ends by itself, with what to do then
        if program is not None:
            controllers.append((program, lambda end: _log_program_end(monitor, program, end)))
        if learner is not None:
            controllers.append((learner, learner.finish))
        watch = RunWatch(monitor=monitor, stop=stop, started=started, max_wall=settings.max_wall,
                         find_foreign=lambda: find_foreign_traffic(monitor, own_names, domain_id),
                         foreign_check_period=settings.foreign_check_period, controllers=controllers,
                         children=children)
        last_status = 0.0
        # Everything built so far lives as long as the run: keep it out of the garbage
        # collector's scans (as each node process does, rob1a_interfaces.ros.entry).
        gc.freeze()
        while True:
            # A program's turn is one request or one slice: the checks below every
            # SPIN_BATCH turns (a few ms of a fast run) rather than after each, which would
            # cost as much as a good part of the turns themselves; the result ends the batch.
            for _ in range(batch):
                turn()
                if monitor.result is not None:
                    break
            now = time.monotonic()
            end = watch.end(now)
            if end is not None:
                outcome_result, reason = end.result, end.reason
                break
            if settings.status and now - last_status > 0.2:
                last_status = now
                settings.status(_status_line(monitor, now - started))
        # Let the final marks and the last messages in flight arrive (not after a Ctrl-C:
        # a result that came stays, but nothing more is waited for).
        deadline = time.monotonic() + 2.0
        while time.monotonic() < deadline and not (monitor.marks.final or not monitor.marks.values) \
                and not stop.requested:
            executor.spin_once(timeout_sec=0.02)
        _spin_for(executor, 0.1)
        subscribers = {topic: monitor.count_subscribers(topic) for topic, _ in monitor.get_topic_names_and_types()}
    except KeyboardInterrupt:  # a Ctrl-C from before the StopRequests were installed
        outcome_result, reason = "interrupted", "stopped by the user (SIGINT)"
    except _NodeRefused as exc:
        outcome_result, reason, problem = "refused", str(exc), str(exc)
    finally:
        gc.unfreeze()  # the run's objects can be collected again once it is over
        if program is not None:
            program.close()
        if settings.node is not None:
            settings.node.close()
        stop_node_processes(children)
        if detach is not None:
            detach()
        if pipe is not None:
            pipe.close()
        if recorder is not None:
            try:
                _spin_for(executor, 0.05)
            except Exception:
                pass
            recorder.close()
        wall = time.monotonic() - started
        for node in [*nodes, recorder, monitor]:
            if node is not None:
                try:
                    executor.remove_node(node)
                except Exception:
                    pass
                node.destroy_node()
        executor.shutdown()
        rclpy.try_shutdown(context=context)
    return RunOutcome(
        result=outcome_result, reason=reason, sim_time=monitor.sim_time if monitor else 0.0,
        wall_time=wall, control_result=monitor.result if monitor else None,
        marks=dict(monitor.marks.values) if monitor else {}, marks_final=bool(monitor and monitor.marks.final),
        status=dict(monitor.status) if monitor else {}, log=list(monitor.log) if monitor else [],
        bag=(settings.out_dir / "bag") if settings.record else None, subscribers=subscribers,
        running_real_time_factor=monitor.running_real_time_factor if monitor else None,
        exit_problem=problem, domain_id=domain_id, program=program.summary() if program is not None else None,
    )


def _start_program(settings: RunSettings, nodes: list, slices, stop: StopRequests, started: float, monitor):
    """Start the run's program (a ``.lua`` child script: rob1a_bringup.lua_run) against its
    bridge node (the one with ``publish_result``)."""
    from rob1a_bringup.program_run import ProgramRun

    bridges = [n for n in nodes if hasattr(n, "publish_result") and hasattr(n, "holding")]
    if not bridges or settings.program is None:
        raise _NodeRefused(f"run description {settings.description.name!r} has no program bridge node "
                           "(rob1a_vrep.node:ProgramBridge): use --run program")
    bridge = bridges[0]

    def keep_waiting() -> bool:
        return not stop.requested and time.monotonic() - started < settings.max_wall

    bridge.wake = slices.wake   # a tick held for the program ends the slice at once
    spin = slices.spin
    from rob1a_bringup.monitor_node import LogLine

    def log(text: str) -> None:
        monitor.log.append(LogLine(bridge.sim_time, text))

    if settings.program.suffix == ".lua":
        from rob1a_bringup.lua_run import LuaRun

        return LuaRun(settings.program, settings.out_dir, bridge, spin, keep_waiting, log=log)
    return ProgramRun(settings.program, settings.out_dir, bridge, spin, keep_waiting, log=log)


def _start_learner(learner, settings: RunSettings, description: RunDescription, monitor, executor,
                   claim: DomainClaim, run_id: str, stop: StopRequests) -> RunDescription:
    """Start the learner's node (rob1a_bringup.node_run); the description adapted to it."""
    from rob1a_bringup.node_run import NodeStart

    env = claim.pass_to(dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", PYTHONUNBUFFERED="1"))
    try:
        return learner.start(NodeStart(
            settings=settings, description=description, monitor=monitor,
            spin=lambda timeout: executor.spin_once(timeout_sec=timeout), domain_id=claim.domain_id,
            child_env=dict(env), pass_fds=() if claim.fd is None else (claim.fd,), run_id=run_id, stop=stop))
    except Rob1aError as exc:   # cannot be built or started: bad input, said in one line
        raise _NodeRefused(str(exc)) from None


def _log_program_end(monitor, program, end) -> None:
    """The program's end: its result to the sim (which freezes the marks), lines to the run log."""
    from rob1a_bringup.monitor_node import LogLine

    for line in end.log_lines:
        monitor.log.append(LogLine(monitor.sim_time, line))
    program.bridge.publish_result(end.result, end.reason)


def _spin_for(executor, seconds: float) -> None:
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.01)


def _status_line(monitor, wall: float) -> str:
    rtf = monitor.sim_time / wall if wall > 0 else 0.0
    marks = ""
    if monitor.marks.values:
        marks = f" | marks {float(monitor.marks.values.get('score', 0)):.2f}/{monitor.marks.values.get('points', '0')}"
    state = monitor.state_text or "starting"
    return f"t={monitor.sim_time:7.2f} s | {state[:48]:48s} | {rtf:6.1f}x{marks}"


