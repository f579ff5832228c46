"""Runs a whole lab run: the nodes of a run description, recorded, watched, summarised.

Two layouts give the same run for the same seed (the lockstep sees to it):
- in-process (default): every node in this process on one EventsExecutor;
- ``processes``: each node in its own ``python -m <module>`` process over DDS, as a
  learner starts them in three terminals; the recorder and the monitor stay here.

Each run gets its own ROS domain id and localhost-only discovery, so parallel runs
(a batch grader, parallel tests) never hear each other.
"""

from __future__ import annotations

import gc
import os
import random
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import yaml

from rob1a_bringup.run_description import RunDescription
from rob1a_interfaces.errors import Rob1aError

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


@dataclass
class RunOutcome:
    """How a run ended and what the monitor saw."""

    result: str                       # succeeded | failed | interrupted | crashed | timeout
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


def pick_domain_id() -> int:
    """A domain id for one run: ROS_DOMAIN_ID when set, else a random one in 1..100."""
    env = os.environ.get("ROS_DOMAIN_ID")
    if env and env.isdigit():
        return int(env)
    return random.SystemRandom().randint(1, 100)


class _Interrupted(Exception):
    pass


class _NodeRefused(Exception):
    pass


SPIN_BATCH = 32
"""Callbacks the run loop lets the executor run between its checks (time, children, status)."""


def execute_run(settings: RunSettings) -> RunOutcome:
    """Run to the controller's result (or a timeout, crash or Ctrl-C); record the bag."""
    import rclpy
    from rclpy.context import Context
    from rclpy.exceptions import ParameterException
    from rclpy.parameter import Parameter
    from rclpy.signals import SignalHandlerOptions

    from rob1a_bringup.monitor_node import RunMonitorNode
    from rob1a_interfaces.ros.entry import events_executor
    from rob1a_recording.recorder_node import RecorderNode

    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    domain_id = settings.domain_id if settings.domain_id is not None else pick_domain_id()
    settings.out_dir.mkdir(parents=True, exist_ok=True)
    context = Context()
    # Without --verbose only warnings and errors: the run log and the summary say the rest.
    ros_args = [] if settings.verbose else ["--ros-args", "--log-level", "warn"]
    rclpy.init(args=ros_args, context=context, domain_id=domain_id, signal_handler_options=SignalHandlerOptions.NO)
    previous_term = signal.signal(signal.SIGTERM, _raise_interrupt)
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
    try:
        monitor = RunMonitorNode(context=context)
        executor.add_node(monitor)
        from rob1a_interfaces.lockstep import new_run_id

        run_id = new_run_id()
        description = _with_run(settings.description, run_id, "recorder" if settings.record else None)
        if settings.attach is not None:
            detach = settings.attach(context, executor)
        if settings.record:
            # The recorder acknowledges the first tick once every topic is subscribed: the
            # sim does not start before, so the bag holds the whole run in either layout.
            # Across processes it also waits until every node is discovered with all it publishes.
            recorder = RecorderNode(context=context, output=settings.out_dir / "bag",
                                    run_metadata={**settings.run_metadata, "run_id": run_id},
                                    lockstep_participant="recorder", run_id=run_id,
                                    wait_for_nodes=[n.name for n in description.nodes] if settings.processes
                                    else None)
            executor.add_node(recorder)
        if settings.processes:
            children = _start_children(description, settings.out_dir, domain_id, settings.verbose,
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
                executor.add_node(instance)
        last_status = 0.0
        spin_once = executor.spin_once
        # Everything built so far lives as long as the run: keep it out of the garbage
        # collector's scans (as each node process does, rob1a_interfaces.ros.entry).
        gc.freeze()
        while True:
            # One callback per spin_once: the checks below every SPIN_BATCH callbacks (a
            # few ms of a fast run) rather than after each, which would cost as much as a
            # good part of the callbacks themselves; the result ends the batch at once.
            for _ in range(SPIN_BATCH):
                spin_once(timeout_sec=0.01)  # idle: the checks still come every 0.3 s
                if monitor.result is not None:
                    break
            now = time.monotonic()
            if monitor.result is not None:
                outcome_result = str(monitor.result.get("result", "failed"))
                reason = str(monitor.result.get("reason", ""))
                break
            if now - started > settings.max_wall:
                break
            if monitor.sim_finished_at is not None and now - monitor.sim_finished_at > 1.0:
                # The sim stopped at its duration (--max-time) and no result came after it.
                outcome_result = "timeout"
                reason = f"no result within the run's sim time limit ({monitor.sim_time:g} s)"
                break
            dead = [(name, proc, log) for name, proc, log in children if proc.poll() is not None]
            if dead:
                name, proc, log = dead[0]
                outcome_result = "crashed"
                reason = f"node {name} exited with code {proc.returncode}: {_last_line(log)}"
                break
            if settings.status and now - last_status > 0.2:
                last_status = now
                settings.status(_status_line(monitor, now - started))
        # Let the final marks and the last messages in flight arrive.
        deadline = time.monotonic() + 2.0
        while time.monotonic() < deadline and not (monitor.marks.final or not monitor.marks.values):
            executor.spin_once(timeout_sec=0.02)
        _spin_for(executor, 0.1)
        subscribers = {topic: monitor.count_subscribers(topic) for topic, _ in monitor.get_topic_names_and_types()}
    except (KeyboardInterrupt, _Interrupted):
        outcome_result, reason = "interrupted", "stopped by the user (Ctrl-C or SIGTERM)"
    except _NodeRefused as exc:
        outcome_result, reason, problem = "refused", str(exc), str(exc)
    finally:
        gc.unfreeze()  # the run's objects can be collected again once it is over
        signal.signal(signal.SIGTERM, previous_term)
        _stop_children(children)
        if detach is not None:
            detach()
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
        exit_problem=problem,
    )


def _with_run(description: RunDescription, run_id: str, recorder: str | None) -> RunDescription:
    """The description with the run's identity given to every node that takes a ``run_id``
    (so its nodes hear this run only) and, with a recorder, its name added to the start
    participants of the sim node(s): the first tick waits for its ack, the others do not."""
    from rob1a_bringup.run_description import NodeDescription

    nodes = []
    for node in description.nodes:
        params = dict(node.parameters)
        if "run_id" in _parameter_names(node) and not params.get("run_id"):
            params["run_id"] = run_id
        if recorder and params.get("lockstep") and "lockstep_participants" in params:
            start = [n for n in params.get("lockstep_start_participants", []) if n]
            params["lockstep_start_participants"] = [*start, recorder]
        nodes.append(NodeDescription(node.name, node.entry, params))
    return RunDescription(description.name, description.file, tuple(nodes))


def _parameter_names(node) -> set[str]:
    """The names of the parameters a node class declares (its module's PARAMETERS)."""
    import importlib

    specs = getattr(importlib.import_module(node.module), "PARAMETERS", ())
    return {spec.name for spec in specs}


def _raise_interrupt(signum, frame):
    raise _Interrupted()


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


def _raise_priority() -> None:
    """In a realtime node process: ask for a higher priority (allowed for root or with
    CAP_SYS_NICE); without the right the process simply keeps the normal one."""
    try:
        os.nice(-5)
    except OSError:
        pass


def _start_children(description: RunDescription, out_dir: Path, domain_id: int, verbose: bool,
                    realtime: bool = False):
    params_dir = out_dir / "params"
    logs_dir = out_dir / "logs"
    params_dir.mkdir(parents=True, exist_ok=True)
    logs_dir.mkdir(parents=True, exist_ok=True)
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
               PYTHONUNBUFFERED="1")
    children = []
    for node in description.nodes:
        log_args = [] if verbose else ["--log-level", "warn"]
        params_file = params_dir / f"{node.name}.yaml"
        params_file.write_text(yaml.safe_dump({"/**": {"ros__parameters": dict(node.parameters)}}, sort_keys=False))
        log = logs_dir / f"{node.name}.log"
        with open(log, "w") as handle:
            proc = subprocess.Popen(  # noqa: S603 - our own modules
                [sys.executable, "-m", node.module, "--ros-args", "-r", f"__node:={node.name}",
                 "--params-file", str(params_file), *log_args],
                stdout=handle, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL, env=env,
                start_new_session=True,  # Ctrl-C reaches the runner, which stops them in order
                preexec_fn=_raise_priority if realtime else None,
            )
        children.append((node.name, proc, log))
    return children


def _stop_children(children) -> None:
    for _, proc, _ in children:
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
    deadline = time.monotonic() + 5.0
    for _, proc, _ in children:
        try:
            proc.wait(timeout=max(0.1, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


def _last_line(log: Path) -> str:
    try:
        lines = [line for line in log.read_text(errors="replace").splitlines() if line.strip()]
    except OSError:
        return "(no output)"
    return lines[-1] if lines else "(no output)"
