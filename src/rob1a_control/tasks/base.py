"""The task interface: a task is one state of the scenario's state machine.

Each control tick the runner hands the current task an :class:`Observation`; the task
returns a :class:`TaskStep`: the wheel command (%), its result (RUNNING, SUCCEEDED or
FAILED, as nav2_simple_commander's ``TaskResult``), its internal state name and, once
finished, the reason. Every task has a timeout in sim seconds; a task still running at
its timeout fails with a reason saying where it was stuck.

A task class also declares its scenario fields (``params``) and registers itself with
:func:`rob1a_control.tasks.registry.register_task`: the scenario loader, the builder and
the docs' tables come from that declaration.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from enum import Enum
from typing import TYPE_CHECKING, Any, ClassVar, Mapping, NamedTuple

from rob1a_control.kinematics import DiffDrive
from rob1a_control.observation import STOP, Observation, WheelCommand, nearest_range
from rob1a_control.odometry import OdometryTracker
from rob1a_interfaces.robot import RobotSpec

if TYPE_CHECKING:
    from rob1a_control.tasks.schema import Param, Where

__all__ = ["DEAD_END_DIRECTIONS", "StillnessDetector", "Task", "TaskResult", "TaskStep", "dead_end_ranges",
           "describe_ranges", "is_obstacle", "ramp_speed"]


class TaskResult(Enum):
    """Outcome of a task (or of a whole scenario)."""

    RUNNING = "running"
    SUCCEEDED = "succeeded"
    FAILED = "failed"

    @property
    def finished(self) -> bool:
        return self is not TaskResult.RUNNING


class TaskStep(NamedTuple):
    """A task's answer to one observation."""

    command: WheelCommand
    result: TaskResult = TaskResult.RUNNING
    state: str = ""
    reason: str = ""


class StillnessDetector:
    """True once the wheel ticks have not changed for ``hold`` seconds (the robot stopped)."""

    def __init__(self, hold: float = 0.15) -> None:
        self.hold = hold
        self._ticks: tuple[int, int] | None = None
        self._since: float = 0.0

    def reset(self) -> None:
        self._ticks = None

    def update(self, obs: Observation) -> bool:
        if self.hold <= 0:
            return True
        ticks = (obs.ticks_left, obs.ticks_right)
        if ticks != self._ticks:
            self._ticks = ticks
            self._since = obs.time
            return False
        return obs.time - self._since >= self.hold - 1e-9


class Task(ABC):
    """Base class of all tasks.

    Subclasses implement :meth:`on_start` (first observation) and :meth:`update`
    (every observation, including the first, while running). The base class keeps the
    odometry since the task started, the timeout and the final step.
    """

    kind: ClassVar[str] = "task"
    default_timeout: ClassVar[float] = 60.0
    needs_ground_truth: bool = False
    """True when the task reads ``Observation.pose`` (the runner then asks for ground truth)."""
    params: ClassVar[tuple["Param", ...]] = ()
    """The task's fields in a scenario file (``name`` and ``timeout`` come with every task)."""
    groups: ClassVar[Mapping[str, type]] = {}
    """Typed groups of the constructor: dotted keyword -> the frozen dataclass params build."""
    needs_sonars: ClassVar[tuple[str, ...]] = ()
    """Directions the robot must have sonars looking at."""
    timeout_shown: ClassVar[str] = ""
    """The default timeout as the docs show it ("" = ``default_timeout``)."""

    def __init__(self, robot: RobotSpec, *, timeout: float | None = None, name: str | None = None) -> None:
        self.robot = robot
        self.drive = DiffDrive.from_robot(robot)
        self.timeout = self.default_timeout if timeout is None else float(timeout)
        self.name = name or self.kind
        self.odometry = OdometryTracker(self.drive)
        self.state = "pending"
        self.start_time: float | None = None
        self.end_time: float | None = None
        self.last_time: float | None = None
        self.final: TaskStep | None = None

    # --- scenario side (see rob1a_control.tasks.registry) -------------------------------
    @classmethod
    def check_params(cls, fields: dict[str, Any], at: "Where") -> None:
        """Rules between the validated fields of one scenario entry; raise ``at.error``."""

    @classmethod
    def bind_robot(cls, fields: Mapping[str, Any], robot: RobotSpec, at: "Where") -> None:
        """Robot-dependent checks the fields' own checkers cannot make; raise ``at.error``."""

    # --- runner side -----------------------------------------------------------------
    def step(self, obs: Observation) -> TaskStep:
        """Advance the task with one observation."""
        if self.final is not None:
            return self.final
        if self.start_time is None:
            self.start_time = obs.time
            self.odometry.reset(obs.ticks_left, obs.ticks_right)
            self.on_start(obs)
        else:
            self.odometry.update(obs.ticks_left, obs.ticks_right)
        step = self.update(obs)
        self.last_time = obs.time
        if step.result is TaskResult.RUNNING and self.elapsed(obs) >= self.timeout - 1e-9:
            step = TaskStep(STOP, TaskResult.FAILED, self.state,
                            f"timeout after {self.timeout:g} s in state '{self.state}'")
        if step.result.finished:
            self.end_time = obs.time
            self.final = TaskStep(STOP, step.result, step.state or self.state, step.reason)
            return TaskStep(STOP, step.result, step.state or self.state, step.reason)
        return step

    @property
    def result(self) -> TaskResult:
        return TaskResult.RUNNING if self.final is None else self.final.result

    def period_estimate(self, obs: Observation) -> float | None:
        """Seconds since the previous observation (None on the first)."""
        if self.last_time is None or obs.time <= self.last_time:
            return None
        return obs.time - self.last_time

    def elapsed(self, obs: Observation) -> float:
        return 0.0 if self.start_time is None else obs.time - self.start_time

    def metrics(self) -> dict[str, Any]:
        """Figures worth reporting about the run of this task (distance, errors...)."""
        return {"distance_m": round(self.odometry.path_length, 4)}

    # --- helpers for subclasses --------------------------------------------------------
    def running(self, command: WheelCommand, state: str | None = None) -> TaskStep:
        if state is not None:
            self.state = state
        return TaskStep(command, TaskResult.RUNNING, self.state)

    def succeed(self, reason: str) -> TaskStep:
        return TaskStep(STOP, TaskResult.SUCCEEDED, self.state, reason)

    def fail(self, reason: str) -> TaskStep:
        return TaskStep(STOP, TaskResult.FAILED, self.state, reason)

    # --- subclass interface ----------------------------------------------------------
    def on_start(self, obs: Observation) -> None:
        """Called once with the first observation, before :meth:`update`."""

    @abstractmethod
    def update(self, obs: Observation) -> TaskStep:
        """One control iteration: exit tests, then the command."""

    def describe(self) -> str:
        return self.name


def ramp_speed(remaining: float, cruise: float, minimum: float, slow_zone: float,
               one_step: float | None = None) -> float:
    """Speed magnitude for a remaining error: ``cruise`` far away, down to ``minimum``
    linearly over the last ``slow_zone`` (a P law with a floor, so the robot keeps moving).

    ``one_step`` is the speed that would cover ``remaining`` in exactly one control period
    at full battery; the result never exceeds it, so the last steps cannot jump over the
    goal (a floor larger than the tolerance would otherwise hunt back and forth).
    """
    remaining = abs(remaining)
    if slow_zone <= 0 or remaining >= slow_zone:
        speed = cruise
    else:
        speed = max(minimum, min(cruise, cruise * remaining / slow_zone))
    if one_step is not None and one_step > 0:
        speed = min(speed, one_step)
    return speed


def is_obstacle(range_m: float | None, limit: float) -> bool:
    """True for a reading closer than ``limit`` (``-inf`` = closer than the sonar's minimum)."""
    return range_m is not None and not math.isnan(range_m) and range_m < limit


DEAD_END_DIRECTIONS = ("front", "left", "right")
"""The direction groups that must all see a wall for a dead end."""


def dead_end_ranges(robot: RobotSpec, obs: Observation, limit: float) -> tuple[bool, dict[str, float | None]]:
    """(dead end?, nearest range per direction): a dead end is a wall closer than ``limit``
    metres in front, on the left and on the right (``-inf`` counts as a wall)."""
    ranges = {d: nearest_range(obs.sonars, robot.direction_group(d)) for d in DEAD_END_DIRECTIONS}
    return all(is_obstacle(v, limit) for v in ranges.values()), ranges


def describe_ranges(ranges: dict[str, float | None]) -> str:
    """``"front 0.31 m, left none, right 0.34 m"`` (none = no detection)."""
    def one(v: float | None) -> str:
        if v is None:
            return "no reading"
        if v == math.inf:
            return "none"
        return "too close" if v == -math.inf else f"{v:.2f} m"

    return ", ".join(f"{k} {one(v)}" for k, v in ranges.items())
