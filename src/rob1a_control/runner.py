"""Runs a scenario's task list, one observation per control tick, and reports the result.

The runner is the scenario's state machine: the current task is the state, and a task's
SUCCEEDED result is the transition to the next one (taken within the same tick, so no
tick is lost between tasks). The first FAILED task ends the scenario as FAILED; after
the last task it is SUCCEEDED. Once finished, the runner keeps commanding zero speed.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from typing import Any, NamedTuple, Sequence

from rob1a_control.observation import STOP, Observation, WheelCommand
from rob1a_control.odometry import OdometryTracker
from rob1a_control.kinematics import DiffDrive
from rob1a_interfaces.robot import RobotSpec
from rob1a_control.scenario import Scenario, build_tasks
from rob1a_control.tasks import Task, TaskResult

__all__ = ["ProgressLog", "RunnerStep", "ScenarioResult", "ScenarioRunner", "TaskReport", "result_document"]


class RunnerStep(NamedTuple):
    """The runner's answer to one observation."""

    command: WheelCommand
    index: int              # current task index (the last one once finished)
    task: str               # its name
    state: str              # its internal state, or the scenario result once finished
    result: TaskResult      # the scenario's result: RUNNING until the end

    @property
    def state_text(self) -> str:
        """``"<index> <task> <state>"`` as published on ``control/state``."""
        return f"{self.index} {self.task} {self.state}"


@dataclass(frozen=True)
class TaskReport:
    """How one task ended."""

    index: int
    task: str
    kind: str
    result: TaskResult
    reason: str
    start_time: float | None
    end_time: float | None
    metrics: dict[str, Any] = field(default_factory=dict)

    def as_dict(self) -> dict[str, Any]:
        duration = None
        if self.start_time is not None and self.end_time is not None:
            duration = round(self.end_time - self.start_time, 4)
        return {
            "index": self.index,
            "task": self.task,
            "kind": self.kind,
            "result": self.result.value,
            "reason": self.reason,
            "start_time": self.start_time,
            "duration_s": duration,
            "metrics": self.metrics,
        }


@dataclass(frozen=True)
class ScenarioResult:
    """The end of a scenario run."""

    scenario: str
    result: TaskResult
    reason: str
    start_time: float
    end_time: float
    distance_m: float
    tasks: tuple[TaskReport, ...]

    @property
    def time_taken(self) -> float:
        return self.end_time - self.start_time

    def as_dict(self) -> dict[str, Any]:
        taken = self.time_taken
        return {
            "scenario": self.scenario,
            "result": self.result.value,
            "reason": self.reason,
            "sim_time_s": round(taken, 4),
            "distance_m": round(self.distance_m, 4),
            "average_speed_m_s": round(self.distance_m / taken, 4) if taken > 0 else 0.0,
            "tasks": [t.as_dict() for t in self.tasks],
        }


def _needs_ground_truth(task: Task) -> bool:
    body = getattr(task, "body", ())   # a repeat's body: factories of fresh tasks
    return bool(task.needs_ground_truth) or any(_needs_ground_truth(make()) for make in body)


class ScenarioRunner:
    """Steps through the tasks of a scenario."""

    def __init__(self, scenario: Scenario, robot: RobotSpec, *, tasks: Sequence[Task] | None = None) -> None:
        self.scenario = scenario
        self.robot = robot
        self.tasks: list[Task] = list(tasks) if tasks is not None else build_tasks(scenario, robot)
        if not self.tasks:
            raise ValueError("a scenario needs at least one task")
        self.index = 0
        self.odometry = OdometryTracker(DiffDrive.from_robot(robot))
        self.start_time: float | None = None
        self.result: ScenarioResult | None = None
        self.last_step: RunnerStep | None = None

    @property
    def needs_ground_truth(self) -> bool:
        """True when a task reads the ground-truth pose: observations must then carry ``pose``."""
        return any(_needs_ground_truth(task) for task in self.tasks)

    @property
    def done(self) -> bool:
        return self.result is not None

    @property
    def current(self) -> Task:
        return self.tasks[min(self.index, len(self.tasks) - 1)]

    def step(self, obs: Observation) -> RunnerStep:
        """Feed one observation; returns the command to apply until the next tick."""
        if self.start_time is None:
            self.start_time = obs.time
        self.odometry.update(obs.ticks_left, obs.ticks_right)
        if self.result is not None:
            return self._finished_step()
        while True:
            task = self.current
            step = task.step(obs)
            if step.result is TaskResult.RUNNING:
                self.last_step = RunnerStep(step.command, self.index, task.name, step.state or task.state,
                                            TaskResult.RUNNING)
                return self.last_step
            if step.result is TaskResult.FAILED:
                return self._finish(obs, TaskResult.FAILED,
                                    f"task {self.index} ({task.name}) failed: {step.reason}")
            if self.index + 1 >= len(self.tasks):
                return self._finish(obs, TaskResult.SUCCEEDED, f"all {len(self.tasks)} tasks succeeded")
            self.index += 1

    def reports(self) -> tuple[TaskReport, ...]:
        """A report per task (tasks not reached have result RUNNING and reason 'not started')."""
        out = []
        for i, task in enumerate(self.tasks):
            final = task.final
            out.append(TaskReport(
                index=i, task=task.name, kind=task.kind,
                result=final.result if final else TaskResult.RUNNING,
                reason=final.reason if final else ("not started" if task.start_time is None else "interrupted"),
                start_time=task.start_time, end_time=task.end_time,
                metrics=task.metrics() if task.start_time is not None else {},
            ))
        return tuple(out)

    def _finish(self, obs: Observation, result: TaskResult, reason: str) -> RunnerStep:
        self.result = ScenarioResult(
            scenario=self.scenario.name, result=result, reason=reason,
            start_time=self.start_time if self.start_time is not None else obs.time,
            end_time=obs.time, distance_m=self.odometry.path_length, tasks=self.reports(),
        )
        return self._finished_step()

    def _finished_step(self) -> RunnerStep:
        assert self.result is not None
        self.last_step = RunnerStep(STOP, self.index, self.current.name, self.result.result.value, self.result.result)
        return self.last_step


def result_document(result: ScenarioResult, *, robot: str, loop: Any, period: float, schedule: Any = None) -> str:
    """The JSON text of ``control/result``: the scenario's result, the robot, the loop's
    statistics (and, in realtime, how the schedule kept up)."""
    data = result.as_dict()
    data["robot"] = robot
    data["loop"] = loop.stats.as_dict()
    data["loop"]["period_s"] = period
    if schedule is not None:
        data["loop"]["realtime_late"] = schedule.late
        data["loop"]["realtime_relocks"] = schedule.relocks
    return json.dumps(data)


class ProgressLog:
    """The run-log lines of a scenario's progress: a task started, a task ended (each once,
    in order), the scenario's result. Fed with each :class:`RunnerStep`; returns
    ``(level, text)`` pairs, level ``info`` or ``error``."""

    def __init__(self, runner: ScenarioRunner) -> None:
        self._runner = runner
        self._last_index = -1
        self._logged: set[int] = set()
        self._result_logged = False

    def update(self, step: RunnerStep) -> list[tuple[str, str]]:
        """The new lines after ``step``."""
        lines: list[tuple[str, str]] = []
        if step.index != self._last_index and step.result is TaskResult.RUNNING:
            lines += self._finished_before(step.index)
            self._last_index = step.index
            lines.append(("info", f"task {step.index} ({step.task}) started"))
        result = self._runner.result
        if result is not None and not self._result_logged:
            self._result_logged = True
            lines += self._finished_before(len(self._runner.tasks))
            lines.append(("info" if result.result is TaskResult.SUCCEEDED else "error",
                          f"scenario {result.result.value}: {result.reason} ({result.time_taken:.2f} s sim time, "
                          f"{result.distance_m:.2f} m)"))
        return lines

    def _finished_before(self, index: int) -> list[tuple[str, str]]:
        lines = []
        for i, task in enumerate(self._runner.tasks[:index]):
            if task.final is not None and i not in self._logged:
                self._logged.add(i)
                lines.append(("info", f"task {i} ({task.name}) {task.final.result.value}: {task.final.reason}"))
        return lines
