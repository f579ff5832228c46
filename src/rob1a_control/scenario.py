"""Scenario files: a robot, a control period and a list of tasks, validated field by field.

Format (YAML, see docs/control.md for every task and field)::

    name: square                 # optional, one word
    robot: rob1a                 # optional: a name under config/robots, or a path (relative to this file)
    period: 0.05                 # optional, control period in seconds, (0, 1] (default 0.05)
    max_collisions: 0            # optional: a run with more wall contacts than this fails
    run: mapping                 # optional: the run description rob1a run uses without --run (default lab)
    tasks:                       # required, at least one
      - move: {distance: 1.0, speed: 50}
      - turn: {by_deg: 90, using: odometry}
      - stop                     # a task without fields may be a bare word
      - wall_follow:
          side: right
          set_point: 0.3
          controller: {type: pd, kp: 150, kd: 10, delta_max: 25}
          until: {front_below: 0.3}
      - repeat:                  # a loop: the body again and again
          until: {dead_end: 0.6} # ... until front, left and right all read < 0.6 m
          max: 12                # (fails after 12 rounds without a dead end)
          tasks:
            - move: {until_front: 0.31}
            - turn_side: {angle_deg: 90}

Every mistake raises :class:`~rob1a_control.errors.ScenarioError` naming the file, the
place (``tasks[3].wall_follow.controller.kp``, ``tasks[1].repeat.tasks[0].move.speed``) and
the bad value; unknown tasks and
unknown fields are errors, never ignored. Checks that need the robot (sonar names, a
compass) run in :func:`build_tasks`.

The tasks' fields are not listed here: each task class declares its own (``params``) and
registers itself (:mod:`rob1a_control.tasks.registry`); this module reads the scenario's
top level and hands every task entry to the registry, which validates and builds it.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping

from rob1a_control.errors import ScenarioError
from rob1a_control.tasks import TASK_TYPES, Task
from rob1a_control.tasks import registry
from rob1a_control.tasks.registry import COMMON, TaskSpec, build_task
from rob1a_control.tasks.schema import Check, Integer, Number, Where, Word
from rob1a_interfaces.config import ConfigError, read_yaml, resolve_config
from rob1a_interfaces.robot import RobotSpec

__all__ = [
    "DEFAULT_PERIOD",
    "Scenario",
    "TASK_FIELDS",
    "TaskSpec",
    "build_task",
    "build_tasks",
    "load_scenario",
    "parse_scenario",
    "parse_task",
]

DEFAULT_PERIOD = 0.05
_TOP_LEVEL = ("name", "description", "robot", "period", "max_collisions", "run", "tasks")

TASK_FIELDS: dict[str, dict[str, Check]] = {
    kind: {p.name: p.check for p in cls.params + COMMON} for kind, cls in TASK_TYPES.items()
}
"""Accepted fields of every task type (from the task registry; ``name`` and ``timeout`` are accepted by all)."""


@dataclass(frozen=True)
class Scenario:
    """A validated scenario file."""

    source: str
    name: str
    robot: str | None
    period: float
    tasks: tuple[TaskSpec, ...]
    description: str = ""
    max_collisions: int | None = None   # None = collisions are reported but never fail the run
    run: str | None = None              # the run description it is made for (config/runs); None = lab

    def robot_path(self) -> Path | None:
        """The scenario's robot file: a bare name is looked up in config/robots, a
        relative path is taken relative to the scenario file (then to the working folder)."""
        if self.robot is None:
            return None
        text = self.robot
        if text.endswith((".yaml", ".yml")) or "/" in text:
            candidate = Path(self.source).parent / text
            if not Path(text).is_absolute() and candidate.is_file():
                return candidate
        try:
            return resolve_config("robots", text)
        except ConfigError as exc:
            raise ScenarioError(self.source, "robot", str(exc)) from None


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario file."""
    return parse_scenario(read_yaml(path, "scenario file", ScenarioError), source=str(path))


def parse_scenario(data: Any, *, source: str = "<memory>") -> Scenario:
    """Validate the parsed YAML of a scenario."""
    root = Where(source, "")
    if not isinstance(data, Mapping):
        raise root.error(f"a scenario must be a mapping with a 'tasks' list, got {type(data).__name__}")
    for key in data:
        if key not in _TOP_LEVEL:
            raise root.child(str(key)).error(f"unknown field (known fields: {', '.join(_TOP_LEVEL)})")
    name = Word()(data["name"], root.child("name")) if "name" in data else Path(source).stem
    description = data.get("description", "")
    if not isinstance(description, str):
        raise root.child("description").error(f"must be a string, got {description!r}")
    robot = None
    if "robot" in data:
        robot_value = data["robot"]
        if not isinstance(robot_value, str) or not robot_value.strip():
            raise root.child("robot").error(f"must be a robot name or a path, got {robot_value!r}")
        robot = robot_value.strip()
    period = Number(above=0.0, maximum=1.0)(data["period"], root.child("period")) if "period" in data else DEFAULT_PERIOD
    max_collisions = (Integer(minimum=0)(data["max_collisions"], root.child("max_collisions"))
                      if "max_collisions" in data else None)
    run = None
    if "run" in data:  # the run description it is made for (rob1a run without --run uses it)
        run = data["run"]
        if not isinstance(run, str) or not run.strip():
            raise root.child("run").error(f"must be a run description name or path, got {run!r}")
        run = run.strip()
    raw_tasks = data.get("tasks")
    if not isinstance(raw_tasks, list) or not raw_tasks:
        raise root.child("tasks").error(f"must be a non-empty list of tasks, got {raw_tasks!r}")
    tasks = tuple(parse_task(entry, index, source) for index, entry in enumerate(raw_tasks))
    return Scenario(source=source, name=name, robot=robot, period=period, tasks=tasks, description=description,
                    max_collisions=max_collisions, run=run)


def parse_task(entry: Any, index: int, source: str) -> TaskSpec:
    """Validate one entry of the task list: ``{kind: {fields}}`` or a bare ``kind``."""
    return registry.parse_task(entry, index, Where(source, f"tasks[{index}]"))


def build_tasks(scenario: Scenario, robot: RobotSpec) -> list[Task]:
    """Fresh task objects for every entry of the scenario."""
    return [build_task(spec, robot, source=scenario.source) for spec in scenario.tasks]
