"""Repeat: run a list of tasks again and again, until an exit test holds or a number of times.

The lab's tracks have an unknown number of corners: on lite "drive to the corner, turn
to the free side" is repeated until the robot stands in the dead end at the finish.

State machine (one round = the body's tasks in order, each a fresh task object)::

    before each task of the body: exit test holds --> SUCCEEDED
    body task RUNNING   --> RUNNING (its command; state "round <n> <task> <state>")
    body task SUCCEEDED --> the next body task, in the same tick (after the last one: round n + 1)
    body task FAILED    --> FAILED (the loop fails with it, naming the round and the task)
    round ``times`` done                          --> SUCCEEDED   (``times`` given)
    round ``max_rounds`` done, exit test not met  --> FAILED      (``until`` given)

Exit tests (``until``):

* ``dead_end``: the front, left and right direction groups all detect a wall closer than
  this many metres (``-inf``, closer than the sonar's minimum, counts as a wall). It is
  read from the observation of the tick on which the next body task would start, i.e.
  while the robot stands still after a move.

The body is given as factories (callables returning a fresh :class:`Task`), so each round
starts from clean task state; :func:`rob1a_control.tasks.registry.build_task` makes them
from the scenario file (the ``tasks`` field's :class:`~rob1a_control.tasks.registry.TaskList`).
"""

from __future__ import annotations

import math
from typing import Any, Callable, Sequence

from rob1a_control.observation import Observation
from rob1a_interfaces.robot import RobotSpec
from rob1a_control.tasks.base import DEAD_END_DIRECTIONS, Task, TaskResult, TaskStep, dead_end_ranges, describe_ranges
from rob1a_control.tasks.registry import TaskList, register_task
from rob1a_control.tasks.schema import Fields, Integer, Number, Param, Where

__all__ = ["Repeat"]


@register_task
class Repeat(Task):
    """Run ``body`` round after round until ``dead_end`` holds (at most ``max_rounds``) or ``times`` rounds."""

    kind = "repeat"
    default_timeout = math.inf   # each body task has its own timeout
    params = (
        Param("tasks", TaskList(), "the body; its errors name their path, `tasks[0].repeat.tasks[1].turn_side.speed`",
              to="body", required=True),
        Param("until", Fields(
            Param("dead_end", Number(above=0.0),
                  "m: the front, left and right direction groups all detect a wall closer than this (`-inf` "
                  "counts; a group that has not reported does not)", needs=DEAD_END_DIRECTIONS),
            flat=True), "the exit test", shown="—"),
        Param("times", Integer(minimum=1), "run the body exactly this many rounds instead (no exit test)",
              shown="—"),
        Param("max", Integer(minimum=1), "with `until`: rounds at most; after `max` rounds without the exit test "
              "the loop **fails**", to="max_rounds", shown="20"),
    )

    @classmethod
    def check_params(cls, fields: dict[str, Any], at: Where) -> None:
        if ("until" in fields) == ("times" in fields):
            given = "both" if "until" in fields else "neither"
            raise at.error(f"give exactly one of 'until' (an exit test) and 'times' ({given} given)")
        if "until" in fields and not fields["until"]:
            raise at.child("until").error("needs an exit test (dead_end)")
        if "max" in fields and "times" in fields:
            raise at.child("max").error(f"goes with 'until', not with 'times' (times: {fields['times']!r})")

    def __init__(
        self,
        robot: RobotSpec,
        *,
        body: Sequence[Callable[[], Task]],
        dead_end: float | None = None,
        times: int | None = None,
        max_rounds: int | None = None,
        timeout: float | None = None,
        name: str | None = None,
    ) -> None:
        super().__init__(robot, timeout=timeout, name=name)
        if not body:
            raise ValueError("a repeat needs at least one task")
        if (dead_end is None) == (times is None):
            raise ValueError("give exactly one of an exit test (until) and times")
        if times is not None and max_rounds is not None:
            raise ValueError("max goes with until, not with times")
        if dead_end is not None:
            if not dead_end > 0:
                raise ValueError(f"dead_end must be > 0 m, got {dead_end!r}")
            missing = [d for d in DEAD_END_DIRECTIONS if not robot.direction_group(d)]
            if missing:
                raise ValueError(f"dead_end needs {', '.join(missing)} sonars; robot {robot.name!r} has none")
        self.body = list(body)
        self.dead_end = dead_end
        self.times = times
        self.max_rounds = max_rounds if max_rounds is not None else (times if times is not None else 20)
        if self.max_rounds < 1:
            raise ValueError(f"max must be >= 1, got {self.max_rounds}")
        self.round = 0                 # current round, 1-based (0 before the start)
        self.position = 0              # index of the current body task
        self.current: Task | None = None
        self.finished: list[dict[str, Any]] = []   # reports of the body tasks that ended
        self.exit_ranges: dict[str, float | None] = {}

    # ---------------------------------------------------------------------------------
    def on_start(self, obs: Observation) -> None:
        self.round = 1
        self.position = 0
        self.state = "starting"

    def _exit_test(self, obs: Observation) -> TaskStep | None:
        """Success when the exit test holds (checked before every body task)."""
        if self.dead_end is None:
            return None
        holds, ranges = dead_end_ranges(self.robot, obs, self.dead_end)
        if not holds:
            return None
        self.exit_ranges = ranges
        where = (f"after {self.rounds_done} round(s)" if self.position == 0
                 else f"in round {self.round} before task {self.position}")
        return self.succeed(f"dead end {where} ({describe_ranges(ranges)}; all < {self.dead_end:g} m)")

    def update(self, obs: Observation) -> TaskStep:
        while True:
            if self.current is None:
                finished = self._exit_test(obs)
                if finished is not None:
                    return finished
                if self.position == 0 and self.round > self.max_rounds:
                    if self.times is not None:
                        return self.succeed(f"{self.times} round(s) done")
                    assert self.dead_end is not None
                    _, ranges = dead_end_ranges(self.robot, obs, self.dead_end)
                    return self.fail(f"no dead end after {self.max_rounds} round(s) ({describe_ranges(ranges)})")
                self.current = self.body[self.position]()
            task = self.current
            step = task.step(obs)
            if step.result is TaskResult.RUNNING:
                self.state = f"round {self.round} {task.name} {step.state or task.state}"
                return TaskStep(step.command, TaskResult.RUNNING, self.state)
            self.finished.append(self._report(task))
            if step.result is TaskResult.FAILED:
                return self.fail(f"round {self.round}, task {self.position} ({task.name}) failed: {step.reason}")
            self.current = None
            self.position += 1
            if self.position >= len(self.body):
                self.position = 0
                self.round += 1

    def _report(self, task: Task) -> dict[str, Any]:
        final = task.final
        duration = None
        if task.start_time is not None and task.end_time is not None:
            duration = round(task.end_time - task.start_time, 4)
        return {"round": self.round, "index": self.position, "task": task.name, "kind": task.kind,
                "result": final.result.value if final else "running",
                "reason": final.reason if final else "interrupted",
                "start_time": task.start_time, "duration_s": duration}

    @property
    def rounds_done(self) -> int:
        """Complete rounds so far."""
        return max(0, self.round - 1)

    def metrics(self) -> dict[str, object]:
        data = super().metrics()
        data["rounds"] = self.rounds_done
        if self.exit_ranges:
            data["exit_ranges_m"] = {k: (None if v is None or not math.isfinite(v) else round(v, 3))
                                     for k, v in self.exit_ranges.items()}
        steps = list(self.finished)
        if self.current is not None and self.current.final is None:
            steps.append(self._report(self.current))
        data["steps"] = steps
        return data

    def describe(self) -> str:
        test = f"until dead end < {self.dead_end:g} m" if self.dead_end is not None else f"{self.times} times"
        return f"{self.name} ({len(self.body)} task(s), {test})"
