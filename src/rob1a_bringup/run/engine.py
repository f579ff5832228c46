"""Runs one lab run: the nodes of a run description and its controller, recorded and watched.

Two layouts give the same run for the same seed (the lockstep sees to it):
- in-process (default): every node in this process on one EventsExecutor;
- ``processes``: each node in its own ``python -m <module>`` process over DDS, as a
  learner starts them in three terminals; the recorder and the monitor stay here.

:class:`RunStack` owns everything one run opens, on a :class:`contextlib.ExitStack`: the
domain claim, the rclpy context and executor, the monitor, the live view, the controller,
the recorder, the node processes or the nodes in this process. Each is closed in one place,
in reverse order, and what cannot be closed is said in the run log instead of swallowed.

Each run claims its own ROS domain id (:mod:`rob1a_interfaces.ros.domain`), given to its
context and its child processes explicitly, so parallel runs (a batch grader, parallel
tests) never hear each other; a node that is not the run's own and publishes on its topics
makes the run void (:mod:`rob1a_bringup.run.foreign_traffic`). Node processes die with the
runner whatever kills it (:mod:`rob1a_interfaces.children`). Ctrl-C and SIGTERM stop the
run without raising anywhere (:mod:`rob1a_bringup.run.interrupts`).
"""

from __future__ import annotations

import contextlib
import gc
import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

from rob1a_bringup.run.controller import Attach, ControllerRuntime, RunContext, Turn
from rob1a_bringup.run.description import RunDescription, with_run_identity
from rob1a_bringup.run.interrupts import StopRequests
from rob1a_bringup.run.processes import NodeProcess, start_node_processes, stop_node_processes
from rob1a_bringup.run.watch import RunEnd, RunWatch
from rob1a_interfaces.children import ParentPipe
from rob1a_interfaces.errors import Rob1aError
from rob1a_interfaces.ros.domain import DomainClaim, process_domain

__all__ = ["LOOK_PERIOD", "RunOutcome", "RunSettings", "RunStack", "execute_run", "pick_domain_id"]

LOOK_PERIOD = 0.05
"""Wall seconds of spinning between the run's checks (time, children, status, Ctrl-C). Each
return from the executor costs: 5 ms slices made a fast lab run about a quarter slower than
one slice for the whole run (6 alternating rounds, one process); at 50 ms no difference
shows."""
END_WAIT_S = 2.0
"""Wall seconds the run waits, after its end, for the final marks and the last messages in flight."""
QUIET_S = 0.01
"""Wall seconds with nothing to serve after which a one-process run's messages are all in."""


@dataclass
class RunSettings:
    """What to run and how."""

    description: RunDescription
    out_dir: Path
    controller: ControllerRuntime
    processes: bool = False
    domain_id: int | None = None
    max_wall: float = 600.0          # wall seconds before the run is abandoned
    realtime_max_wall: float = 600.0  # ... should a controller turn the run realtime
    status: Callable[[str], None] | None = None   # live one-line status sink
    notice: Callable[[str], None] | None = None   # a line for the person at the terminal
    record: bool = True
    verbose: bool = False            # show the nodes' INFO log lines (in-process)
    realtime: bool = False           # paced by the wall clock (lowers this process's priority
                                     # below the node processes' with --processes)
    run_metadata: dict[str, str] = field(default_factory=dict)   # stored in the bag
    # Called with (context, executor) once they exist, e.g. to start the live view; what it
    # returns is called when the run ends.
    attach: Attach | None = None
    # See every message the recorder writes, as it writes it (e.g. the Foxglove server of
    # ``rob1a run --foxglove``): no second subscription per topic. Nothing without record.
    recording_taps: tuple[Any, ...] = ()
    stop: StopRequests | None = None  # Ctrl-C / SIGTERM noted by the caller (else by the run itself)
    foreign_check_period: float = 1.0  # wall seconds between looks for foreign traffic


@dataclass
class RunOutcome:
    """How a run ended and what the monitor saw."""

    result: str                       # succeeded | failed | interrupted | crashed | timeout | void | refused ...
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


def pick_domain_id(notice: Callable[[str], None] | None = None) -> int:
    """The domain id of this process's run, claimed for the process's life: the exported
    ROS_DOMAIN_ID when no other rob1a run holds it, else a free one (``notice`` is told why)."""
    return _claim(notice).domain_id


def _claim(notice: Callable[[str], None] | None) -> DomainClaim:
    claim = process_domain()
    if claim.note:
        if notice is not None:
            notice(claim.note)
        claim.note = ""
    return claim


class _NodeRefused(Exception):
    pass


def execute_run(settings: RunSettings) -> RunOutcome:
    """Run to the controller's result (or a timeout, crash or Ctrl-C); record the bag."""
    with contextlib.ExitStack() as signals:
        stop = settings.stop if settings.stop is not None else signals.enter_context(StopRequests())
        run = RunStack(settings, stop)
        end = RunEnd("timeout", f"no result within {settings.max_wall:g} wall seconds")
        with run:
            try:
                run.start()
                end = run.loop()
                run.settle()
            except KeyboardInterrupt:  # a Ctrl-C from before the StopRequests were installed
                end = RunEnd("interrupted", "stopped by the user (SIGINT)")
            except _NodeRefused as exc:
                end = RunEnd("refused", str(exc))
        return run.outcome(end)


class RunStack:
    """Everything one run opens, and the loop that runs it (see the module doc).

    ``with RunStack(settings, stop) as run:`` claims the domain and starts rclpy; ``start()``
    starts the monitor, the live view, the controller, the recorder and the nodes; ``loop()``
    turns until the run's end; ``settle()`` waits for the last messages; leaving the block
    closes everything; ``outcome(end)`` is what the run came to."""

    def __init__(self, settings: RunSettings, stop: StopRequests) -> None:
        self.settings = settings
        self.stop = stop
        self.started = time.monotonic()
        self.wall = 0.0
        self.claim: DomainClaim | None = None
        self.context: Any = None
        self.executor: Any = None
        self.monitor: Any = None
        self.recorder: Any = None
        self.nodes: list[Any] = []
        self.children: list[NodeProcess] = []
        self.own_names = ["run_monitor"]
        self.run_id = ""
        self.description = settings.description
        self.max_wall = settings.max_wall
        self.subscribers: dict[str, int] = {}
        self.teardown_problems: list[str] = []
        self._stack = contextlib.ExitStack()

    # -- opening and closing ----------------------------------------------------------------

    def __enter__(self) -> RunStack:
        import rclpy
        import rclpy.logging
        from rclpy.context import Context
        from rclpy.signals import SignalHandlerOptions

        from rob1a_interfaces.ros import local_delivery
        from rob1a_interfaces.ros.entry import events_executor

        settings = self.settings
        self.claim = _claim(settings.notice) if settings.domain_id is None else DomainClaim(settings.domain_id)
        settings.out_dir.mkdir(parents=True, exist_ok=True)
        self.context = Context()
        # Without --verbose only warnings and errors: the run log and the summary say the rest.
        # --log-level sets the process's default logger level, which outlives the context:
        # put back what it was, or a program that runs rob1a.run() (a test session) loses its
        # own INFO lines after the run.
        default_level = rclpy.logging.get_logger_level("")
        self._stack.callback(rclpy.logging.set_logger_level, "", default_level)
        ros_args = [] if settings.verbose else ["--ros-args", "--log-level", "warn"]
        rclpy.init(args=ros_args, context=self.context, domain_id=self.claim.domain_id,
                   signal_handler_options=SignalHandlerOptions.NO)
        self._closing("rclpy", lambda: rclpy.try_shutdown(context=self.context))
        if not settings.processes:  # one process, one executor: our nodes hand messages over in-process
            local_delivery.install(self.context, closed=self._closed())
            self._closing("local delivery", lambda: local_delivery.uninstall(self.context))
        self.executor = events_executor(context=self.context)
        self._closing("the executor", self.executor.shutdown)
        self._closing("the nodes", self._destroy_nodes)
        return self

    def __exit__(self, *exc_info: object) -> None:
        self._stack.close()
        self.wall = time.monotonic() - self.started

    def _closed(self) -> bool:
        """Whether nothing but rob1a's own nodes of this process publishes to the run: the
        controller brings no learner's code and every node of the run description is one of
        rob1a's (a description may name any class)."""
        settings = self.settings
        return settings.controller.closed and all(node.module.split(".")[0].startswith("rob1a_")
                                                  for node in settings.description.nodes)

    def _closing(self, what: str, close: Callable[[], object]) -> None:
        """Close ``what`` with ``close()`` when the run ends; a failure is noted, not raised."""
        def guarded() -> None:
            try:
                close()
            except Exception as exc:  # teardown goes on: the run's results must be written
                self.teardown_problems.append(f"could not close {what}: {type(exc).__name__}: {exc}")
        self._stack.callback(guarded)

    def _destroy_nodes(self) -> None:
        # Each node on its own: one that fails to go must not keep the others (and their DDS
        # participant) in the domain.
        for node in [*reversed(self.nodes), self.recorder, self.monitor]:
            if node is None:
                continue
            with contextlib.suppress(Exception):   # a node a failed start never added
                self.executor.remove_node(node)
            try:
                node.destroy_node()
            except Exception as exc:
                self.teardown_problems.append(f"could not destroy a {type(node).__name__}: {type(exc).__name__}: {exc}")

    # -- starting ---------------------------------------------------------------------------

    def start(self) -> None:
        """The monitor, the live view, the controller, the recorder, then the run's nodes."""
        from rob1a_bringup.run.monitor import RunMonitorNode
        from rob1a_interfaces.lockstep import new_run_id

        settings = self.settings
        self.monitor = RunMonitorNode(context=self.context)
        self.executor.add_node(self.monitor)
        self.run_id = new_run_id()
        self.description = with_run_identity(settings.description, self.run_id,
                                             "recorder" if settings.record else None)
        if settings.attach is not None:
            self._closing("the live view", settings.attach(self.context, self.executor))
        self._start_controller()
        if settings.record:
            self._start_recorder()
        if settings.processes:
            self._start_processes()
        else:
            self._start_nodes()

    def _start_controller(self) -> None:
        """Before the sim: a learner's node decides whether the run goes in lockstep with it."""
        controller = self.settings.controller
        self._closing("the controller", controller.close)
        assert self.claim is not None
        env = self.claim.pass_to(dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", PYTHONUNBUFFERED="1"))
        notice = self.settings.notice or (lambda text: None)
        context = RunContext(
            out_dir=self.settings.out_dir, description=self.description, monitor=self.monitor,
            spin=lambda timeout: self.executor.spin_once(timeout_sec=timeout), domain_id=self.claim.domain_id,
            child_env=dict(env), pass_fds=() if self.claim.fd is None else (self.claim.fd,), run_id=self.run_id,
            stop=self.stop, started=self.started, max_wall=self.max_wall,
            realtime_max_wall=self.settings.realtime_max_wall, notice=notice)
        try:
            started = controller.start(context)
        except Rob1aError as exc:   # cannot be built or started: bad input, said in one line
            raise _NodeRefused(str(exc)) from None
        self.description = started.description
        if started.max_wall is not None:
            self.max_wall = context.max_wall = started.max_wall
        self.own_names += controller.names

    def _start_recorder(self) -> None:
        """The recorder acknowledges the first tick once every topic is subscribed: the sim
        does not start before, so the bag holds the whole run in either layout. Across
        processes it also waits until every node is discovered with all it publishes."""
        from rob1a_recording.recorder_node import LockstepOptions, RecorderNode, RecorderOptions

        settings = self.settings
        wait_for = ([n.name for n in self.description.nodes] if settings.processes else [])
        wait_for += settings.controller.names
        self.recorder = RecorderNode(RecorderOptions(
            output=settings.out_dir / "bag", run_metadata={**settings.run_metadata, "run_id": self.run_id},
            lockstep=LockstepOptions("recorder", run_id=self.run_id, wait_for_nodes=wait_for)),
            taps=settings.recording_taps, context=self.context)
        self.executor.add_node(self.recorder)
        self._closing("the recorder", self._close_recorder)
        self.own_names.append(self.recorder.get_name())

    def _close_recorder(self) -> None:
        with contextlib.suppress(Exception):   # the last messages in flight, if the executor still turns
            self._drain(0.05)
        self.recorder.close()

    def _start_processes(self) -> None:
        assert self.claim is not None
        pipe = ParentPipe()
        self._closing("the parent pipe", pipe.close)
        self._closing("the node processes", lambda: stop_node_processes(self.children))
        self.own_names += [n.name for n in self.description.nodes]
        start_node_processes(self.children, self.description, self.settings.out_dir, self.claim, pipe,
                             self.settings.verbose, self.settings.realtime)
        if self.settings.realtime:
            # The monitor and the recorder are not in the control chain: let the node
            # processes have the cores first, so the wall-clock period stays regular.
            os.nice(10)

    def _start_nodes(self) -> None:
        from rclpy.exceptions import ParameterException
        from rclpy.parameter import Parameter

        for node in self.description.nodes:
            cls = node.load_class()
            try:
                instance = cls(context=self.context,
                               parameter_overrides=[Parameter(k, value=v) for k, v in node.parameters.items()])
            except (Rob1aError, ParameterException) as exc:
                # A node refused its parameters or files: bad input, said in one line.
                raise _NodeRefused(f"node {node.name}: {exc}") from None
            self.nodes.append(instance)
            self.own_names.append(instance.get_name())
            self.executor.add_node(instance)

    # -- running ----------------------------------------------------------------------------

    def loop(self) -> RunEnd:
        """Turn until the run's end: the executor in slices (a result, or a tick held for a
        program, ends a slice at once: rob1a_interfaces.ros.spinning), or the controller's
        own turn; the checks (time, children, status, Ctrl-C) between batches of turns."""
        from rob1a_bringup.run.foreign_traffic import find_foreign_traffic
        from rob1a_interfaces.ros.spinning import SpinSlices

        slices = SpinSlices(self.executor, self.monitor, LOOK_PERIOD)
        self.monitor.on_result = slices.wake
        try:
            turn = self.settings.controller.attach(self.nodes, slices) or Turn(slices.spin)
        except Rob1aError as exc:
            raise _NodeRefused(str(exc)) from None
        controller = self.settings.controller
        assert self.claim is not None
        domain_id = self.claim.domain_id
        watch = RunWatch(monitor=self.monitor, stop=self.stop, started=self.started, max_wall=self.max_wall,
                         find_foreign=lambda: find_foreign_traffic(self.monitor, self.own_names, domain_id),
                         foreign_check_period=self.settings.foreign_check_period,
                         controllers=[(controller, controller.finish)], children=self.children)
        # Everything built so far lives as long as the run: keep it out of the garbage
        # collector's scans (as each node process does, rob1a_interfaces.ros.entry).
        gc.freeze()
        self._stack.callback(gc.unfreeze)   # the run's objects can be collected again once it is over
        last_status = 0.0
        while True:
            for _ in range(turn.batch):
                turn.step()
                if self.monitor.result is not None:
                    break
            now = time.monotonic()
            end = watch.end(now)
            if end is not None:
                return end
            if self.settings.status and now - last_status > 0.2:
                last_status = now
                self.settings.status(_status_line(self.monitor, now - self.started))

    def settle(self) -> None:
        """Let the final marks and the last messages in flight arrive (not after a Ctrl-C: a
        result that came stays, but nothing more is waited for); count each topic's subscribers."""
        monitor = self.monitor
        deadline = time.monotonic() + END_WAIT_S
        while time.monotonic() < deadline and not (monitor.marks.final or not monitor.marks.values) \
                and not self.stop.requested:
            self.executor.spin_once(timeout_sec=0.02)
        self._drain(0.1)
        from rob1a_interfaces.ros.local_delivery import local_subscriber_counts

        local = local_subscriber_counts(self.context)  # subscribers with no DDS reader (speed_layers)
        self.subscribers = {topic: monitor.count_subscribers(topic) + local.get(topic, 0)
                            for topic, _ in monitor.get_topic_names_and_types()}

    def _drain(self, seconds: float) -> None:
        """Serve the messages still in flight, for at most ``seconds``. With the run's nodes in
        this executor, in flight means already queued here, so the wait ends as soon as the
        executor has had nothing to do for :data:`QUIET_S` (a spin that timed out): a graded
        lite run waited 0.15 s at its end for nothing. (A learner's ``--node-cmd`` process is
        not waited for: what it sends after the run's result counts for nothing.) With the
        nodes in processes of their own, a message may still be on its way from one: the
        whole ``seconds``."""
        if self.settings.processes:
            _spin_for(self.executor, seconds)
        else:
            _spin_until_quiet(self.executor, seconds)

    def outcome(self, end: RunEnd) -> RunOutcome:
        """What the run came to, once closed."""
        from rob1a_bringup.run.monitor import LogLine

        monitor = self.monitor
        sim_time = monitor.sim_time if monitor else 0.0
        log = list(monitor.log) if monitor else []
        log += [LogLine(sim_time, problem) for problem in self.teardown_problems]
        return RunOutcome(
            result=end.result, reason=end.reason, sim_time=sim_time, wall_time=self.wall,
            control_result=monitor.result if monitor else None,
            marks=dict(monitor.marks.values) if monitor else {}, marks_final=bool(monitor and monitor.marks.final),
            status=dict(monitor.status) if monitor else {}, log=log,
            bag=(self.settings.out_dir / "bag") if self.settings.record else None, subscribers=self.subscribers,
            running_real_time_factor=monitor.running_real_time_factor if monitor else None,
            exit_problem=end.reason if end.result == "refused" else "",
            domain_id=self.claim.domain_id if self.claim else None)


def _spin_until_quiet(executor: Any, seconds: float) -> None:
    """Spin until one ``spin_once`` finds nothing within :data:`QUIET_S` (it returns as soon
    as it has served one event), or ``seconds`` have passed."""
    deadline = time.monotonic() + seconds
    while True:
        before = time.monotonic()
        if before >= deadline:
            return
        executor.spin_once(timeout_sec=QUIET_S)
        if time.monotonic() - before >= QUIET_S:
            return


def _spin_for(executor: Any, seconds: float) -> None:
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.01)


def _status_line(monitor: Any, wall: float) -> str:
    rtf = monitor.sim_time / wall if wall > 0 else 0.0
    marks = ""
    if monitor.marks.values:
        marks = f" | marks {float(monitor.marks.values.get('score', 0)):.2f}/{monitor.marks.values.get('points', '0')}"
    state = monitor.state_text or "starting"
    return f"t={monitor.sim_time:7.2f} s | {state[:48]:48s} | {rtf:6.1f}x{marks}"
