"""The one protocol between a run and its controller.

A run's controller is one of a closed set of variants (rob1a_bringup.controllers: a
scenario, a program, a Lua script, a node in this process, a node command). Each variant is
a frozen value in the :class:`~rob1a_bringup.run.request.RunRequest` and implements
:class:`Controller`, in two halves:

- before anything starts (no ROS): :meth:`Controller.plan` loads and checks what the
  controller is (a scenario file, a program) and says what the run needs from it
  (:class:`ControllerPlan`: its name in the summary, the robot it was written for, the run
  description it runs under, the node it replaces, its collision limit);
  :meth:`Controller.check_robot` checks it against the run's robot.
- while the run goes: :meth:`Controller.runtime` makes a :class:`ControllerRuntime`, which
  the run engine drives: ``start`` (before the nodes: may adapt the nodes to the
  controller), ``attach`` (once the nodes exist: may take over the loop's turn), ``check``
  (each turn of the loop: its end, or None), ``finish`` (its end as the run's result),
  ``close`` (always, at teardown), ``summarize`` (what it adds to the summary).

:class:`PassiveRuntime` is the runtime of a controller that lives in the run's own nodes
(a scenario): every step does nothing.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable, Mapping, Protocol, Sequence, TypeAlias

if TYPE_CHECKING:
    from rclpy.context import Context
    from rclpy.executors import Executor
    from rclpy.node import Node

    from rob1a_bringup.run.description import RunDescription
    from rob1a_bringup.run.interrupts import StopRequests
    from rob1a_bringup.run.monitor import RunMonitorNode
    from rob1a_interfaces.robot import RobotSpec
    from rob1a_interfaces.ros.spinning import SpinSlices
    from rob1a_sim import Scene

__all__ = ["Attach", "Controller", "ControllerEnd", "ControllerPlan", "ControllerRuntime", "ControllerStart", "PassiveRuntime",
           "Overrides", "RunContext", "Summary", "Turn"]

Overrides = Mapping[str, Mapping[str, object]]
"""``-p node.param=value`` overrides, per node: {node: {param: value}}."""
Summary = dict[str, Any]
"""What summary.json holds (JSON values)."""
Attach: TypeAlias = "Callable[[Context, Executor], Callable[[], None]]"
"""Started once a run's context and executor exist (the live view); returns its stop."""


@dataclass(frozen=True)
class ControllerEnd:
    """How a controller that ends by itself ended: ``result`` (finished, crashed, time limit,
    stalled, ...), its reason in one line, and lines for the run log."""

    result: str
    reason: str
    log_lines: Sequence[str] = ()


@dataclass(frozen=True)
class ControllerPlan:
    """What a run needs to know of its controller before anything starts.

    ``name``: the summary's ``scenario`` (the scenario's name, the program's file name, the
    node's label); ``source``: the file behind it (the run description's ``${scenario}``,
    empty for a node); ``robot``: the robot file it was written for (None: any);
    ``run_description``: the run description it runs under when the request names none;
    ``replaces``: nodes of the run description it takes the place of; ``folder_stem``: the
    middle of its default run folder's name; ``max_collisions``: over this many wall
    contacts the run fails (None: no limit); ``metadata``: extra bag metadata."""

    name: str
    source: str
    run_description: str
    folder_stem: str
    robot: Path | None = None
    replaces: tuple[str, ...] = ()
    max_collisions: int | None = None
    metadata: Mapping[str, str] = field(default_factory=dict)
    loaded: object = None             # what plan() loaded (a Scenario, a node class), for check_robot()/runtime()
    params: Mapping[str, object] = field(default_factory=dict)   # the controller's own -p values (node.NAME)
    judges_itself: bool = False       # it says when the run succeeded (a scenario); else the scene's lab may


@dataclass
class RunContext:
    """What a controller gets from the run engine when the run starts (before the sim)."""

    out_dir: Path
    description: RunDescription       # with the run's identity
    monitor: RunMonitorNode           # graph queries, the end result, the run log
    spin: Callable[[float], None]     # spin(timeout_s): one turn of the run's executor
    domain_id: int
    child_env: dict[str, str]         # environment of a controller's process (the run's domain)
    pass_fds: tuple[int, ...]         # descriptors such a process keeps (the domain's lock)
    run_id: str
    stop: StopRequests
    started: float                    # time.monotonic() at the run's start
    max_wall: float                   # wall seconds before the run is abandoned
    realtime_max_wall: float          # ... should the run turn realtime (a node outside the lockstep)
    notice: Callable[[str], None]     # a line for the person at the terminal (also in the run log)


@dataclass(frozen=True)
class ControllerStart:
    """What starting a controller changed: the run description to run (its nodes adapted to
    the controller), and the run's wall limit when the controller changed its pace."""

    description: RunDescription
    max_wall: float | None = None


@dataclass(frozen=True)
class Turn:
    """One turn of the run loop, taken over by a controller (a program is served between
    executor slices): ``step()`` once per turn, the run's checks every ``batch`` turns."""

    step: Callable[[], None]
    batch: int = 1


class ControllerRuntime(Protocol):
    """A controller while its run goes, as the run engine drives it."""

    names: list[str]
    """The ROS nodes it adds to the run's graph (the run waits for them and calls them its own)."""

    closed: bool
    """No learner's code publishes to the run (a scenario's nodes, a program's bridge, a Lua
    script's are all rob1a's): with rob1a's own nodes in one process the run is closed, and
    its nodes may hand over in-process even what they subscribe before anything publishes
    it (rob1a_interfaces.ros.local_delivery)."""

    def start(self, context: RunContext, /) -> ControllerStart:
        """Before the run's nodes are built."""
        ...

    def attach(self, nodes: Sequence[Node], slices: SpinSlices, /) -> Turn | None:
        """Once the run's nodes are built (in this process); a Turn to take over the loop."""
        ...

    def check(self) -> ControllerEnd | None:
        """Its end, once it ended by itself; None while it goes on."""
        ...

    def finish(self, end: ControllerEnd, /) -> None:
        """Its end becomes the run's result (the sim freezes the marks there)."""
        ...

    def close(self) -> None:
        """Stop whatever it started; called once, whatever happened."""
        ...

    def summarize(self, summary: Summary, control_result: Mapping[str, object] | None, /) -> None:
        """Add what summary.json says about it."""
        ...


class Controller(Protocol):
    """One controller variant of a :class:`~rob1a_bringup.run.request.RunRequest`."""

    @property
    def kind(self) -> str:
        """``scenario``, ``program``, ``lua``, ``node`` or ``node command``."""
        ...

    @property
    def in_processes(self) -> bool:
        """Whether the run may put its nodes in processes of their own (``--processes``)."""
        ...

    @property
    def layout(self) -> str | None:
        """Where it runs, as the summary says, when not where the request's nodes run."""
        ...

    def split_params(self, overrides: Overrides) -> tuple[dict[str, dict[str, object]], dict[str, object]]:
        """The ``-p node.param=value`` overrides split into the run's nodes' and the
        controller's own (the plan's ``params``); raises for overrides it refuses."""
        ...

    def plan(self, scene: Scene) -> ControllerPlan:
        """Load and check it (no ROS); bad input raises a Rob1aError."""
        ...

    def check_robot(self, plan: ControllerPlan, robot: RobotSpec) -> None:
        """Check it against the run's robot (e.g. every sonar a scenario names exists)."""
        ...

    def runtime(self, plan: ControllerPlan, *, realtime: bool, rtf: float) -> ControllerRuntime:
        """A fresh runtime for one run (asked to be ``realtime`` or not, at ``rtf``)."""
        ...


class PassiveRuntime:
    """The runtime of a controller that is one of the run's own nodes: nothing to do."""

    def __init__(self) -> None:
        self.names: list[str] = []
        self.closed = True

    def start(self, context: RunContext) -> ControllerStart:
        return ControllerStart(context.description)

    def attach(self, nodes: Sequence[Node], slices: SpinSlices) -> Turn | None:
        return None

    def check(self) -> ControllerEnd | None:
        return None

    def finish(self, end: ControllerEnd) -> None:
        return None

    def close(self) -> None:
        return None

    def summarize(self, summary: Summary, control_result: Mapping[str, object] | None) -> None:
        return None
