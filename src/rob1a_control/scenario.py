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
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence


from rob1a_control.controllers import CONTROLLER_FIELDS, ControllerSpec
from rob1a_control.errors import ScenarioError
from rob1a_interfaces.config import ConfigError, read_yaml, resolve_config
from rob1a_interfaces.robot import DIRECTIONS, RobotSpec
from rob1a_control.tasks import TASK_TYPES, Task

__all__ = [
    "DEFAULT_PERIOD",
    "Scenario",
    "TASK_FIELDS",
    "TaskSpec",
    "build_task",
    "build_tasks",
    "load_scenario",
    "parse_scenario",
]

DEFAULT_PERIOD = 0.05
_TOP_LEVEL = ("name", "description", "robot", "period", "max_collisions", "run", "tasks")


# --- field checkers ----------------------------------------------------------------------
Checker = Callable[[Any, "_Where"], Any]


class _Where:
    """Where a value sits in the file, for error messages."""

    def __init__(self, source: str, where: str) -> None:
        self.source = source
        self.where = where

    def child(self, key: str | int) -> "_Where":
        if isinstance(key, int):
            return _Where(self.source, f"{self.where}[{key}]")
        return _Where(self.source, f"{self.where}.{key}" if self.where else key)

    def error(self, message: str) -> ScenarioError:
        return ScenarioError(self.source, self.where, message)


def number(*, minimum: float | None = None, maximum: float | None = None,
           above: float | None = None, nonzero: bool = False) -> Checker:
    """A finite number within bounds (``above`` = strictly greater)."""

    def check(value: Any, at: _Where) -> float:
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise at.error(f"must be a finite number, got {value!r}")
        if minimum is not None and value < minimum:
            raise at.error(f"must be >= {minimum:g}, got {value!r}")
        if above is not None and value <= above:
            raise at.error(f"must be > {above:g}, got {value!r}")
        if maximum is not None and value > maximum:
            raise at.error(f"must be <= {maximum:g}, got {value!r}")
        if nonzero and value == 0:
            raise at.error(f"must not be 0, got {value!r}")
        return float(value)

    return check


def integer(*, minimum: int | None = None) -> Checker:
    def check(value: Any, at: _Where) -> int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise at.error(f"must be an integer, got {value!r}")
        if minimum is not None and value < minimum:
            raise at.error(f"must be >= {minimum}, got {value!r}")
        return int(value)

    return check


def boolean(value: Any, at: _Where) -> bool:
    if not isinstance(value, bool):
        raise at.error(f"must be true or false, got {value!r}")
    return value


def choice(*options: str) -> Checker:
    def check(value: Any, at: _Where) -> str:
        if value not in options:
            raise at.error(f"must be one of {', '.join(options)}; got {value!r}")
        return str(value)

    return check


def word(value: Any, at: _Where) -> str:
    if not isinstance(value, str) or not value or any(c.isspace() for c in value):
        raise at.error(f"must be one word (no spaces), got {value!r}")
    return value


def sonar_list(value: Any, at: _Where) -> tuple[str, ...] | str:
    """A direction word (front/back/left/right) or a list of sonar names."""
    if isinstance(value, str):
        return word(value, at)
    if not isinstance(value, list) or not value:
        raise at.error(f"must be a direction word or a non-empty list of sonar names, got {value!r}")
    return tuple(word(item, at.child(i)) for i, item in enumerate(value))


def sonar_weights(value: Any, at: _Where) -> tuple[str, ...] | str | dict[str, float]:
    """Like :func:`sonar_list`, or a mapping sonar name -> weight (> 0)."""
    if isinstance(value, Mapping):
        if not value:
            raise at.error("must not be empty")
        return {word(k, at.child(str(k))): number(above=0.0)(v, at.child(str(k))) for k, v in value.items()}
    return sonar_list(value, at)


def directions(value: Any, at: _Where) -> tuple[str, ...]:
    if not isinstance(value, list):
        raise at.error(f"must be a list of directions, got {value!r}")
    return tuple(choice(*DIRECTIONS)(item, at.child(i)) for i, item in enumerate(value))


def mapping_of(fields: Mapping[str, Checker], *, required: Sequence[str] = ()) -> Checker:
    def check(value: Any, at: _Where) -> dict[str, Any]:
        return check_fields(value, fields, at, required=required)

    return check


def check_fields(value: Any, fields: Mapping[str, Checker], at: _Where,
                 *, required: Sequence[str] = ()) -> dict[str, Any]:
    """Validate a mapping against ``fields``: unknown keys and missing required keys are errors."""
    if value is None:
        value = {}
    if not isinstance(value, Mapping):
        raise at.error(f"must be a mapping of fields, got {value!r}")
    out: dict[str, Any] = {}
    for key, item in value.items():
        if key not in fields:
            known = ", ".join(sorted(fields)) or "none"
            raise at.child(str(key)).error(f"unknown field (known fields: {known})")
        out[str(key)] = fields[key](item, at.child(str(key)))
    for key in required:
        if key not in out:
            raise at.child(key).error("missing required field")
    return out


def controller(value: Any, at: _Where) -> ControllerSpec:
    if not isinstance(value, Mapping):
        raise at.error(f"must be a mapping with a 'type', got {value!r}")
    kind = value.get("type")
    if not isinstance(kind, str) or kind not in CONTROLLER_FIELDS:
        raise at.child("type").error(f"must be one of {', '.join(CONTROLLER_FIELDS)}; got {kind!r}")
    checkers: dict[str, Checker] = {"type": choice(*CONTROLLER_FIELDS)}
    for name in CONTROLLER_FIELDS[kind]:
        checkers[name] = number(minimum=0.0) if name != "delta_max" else number(above=0.0)
    required = {"bang_bang": ("delta",), "p": ("kp",), "sqrt": ("kp",), "pd": ("kp", "kd"), "pid": ("kp", "ki", "kd")}[kind]
    fields = check_fields(value, checkers, at, required=required)
    return ControllerSpec(**fields)


SPEED = number(above=0.0, maximum=100.0)
USING = choice("odometry", "compass")
COMMON: dict[str, Checker] = {"name": word, "timeout": number(above=0.0)}

TASK_FIELDS: dict[str, dict[str, Checker]] = {
    "turn": {
        "by_deg": number(),
        "to_heading": number(minimum=0.0, maximum=360.0),
        "using": USING,
        "speed": SPEED,
        "min_speed": SPEED,
        "slow_down_deg": number(minimum=0.0),
        "tolerance_deg": number(above=0.0),
        "samples": integer(minimum=1),
        "settle_time": number(minimum=0.0),
        "grid_deg": number(above=0.0, maximum=360.0),
    },
    "move": {
        "distance": number(nonzero=True),
        "until_front": number(above=0.0),
        "speed": SPEED,
        "min_speed": SPEED,
        "slow_down": number(minimum=0.0),
        "tolerance": number(above=0.0),
        "safety_stop": number(minimum=0.0),
        "max_distance": number(above=0.0),
        "sensors": sonar_list,
        "samples": integer(minimum=1),
        "straight_gain": number(minimum=0.0),
        "settle_time": number(minimum=0.0),
    },
    "stop": {
        "duration": number(minimum=0.0),
        "wait_still": boolean,
        "settle_time": number(minimum=0.0),
    },
    "wall_follow": {
        "side": choice("left", "right", "auto"),
        "set_point": number(above=0.0),
        "speed": SPEED,
        "controller": controller,
        "sensing": mapping_of({"mode": choice("min", "weighted"), "sonars": sonar_weights}),
        "corner_turn": number(above=0.0),
        "corner_clear": number(above=0.0),
        "turn_speed": SPEED,
        "corner_pivot": boolean,
        "far_limit": number(above=0.0),
        "lost_hold": number(minimum=0.0),
        "front_hold": number(minimum=0.0),
        "speed_gain": number(above=0.0),
        "speed_sonars": sonar_weights,
        "speed_figure": choice("min", "weighted"),
        "clip_wheels": boolean,
        "until": mapping_of({
            "front_below": number(above=0.0),
            "dead_end_spin": number(above=0.0, maximum=360.0),
            "distance": number(above=0.0),
            "duration": number(above=0.0),
            "back_at_start": mapping_of({"radius": number(above=0.0), "after": number(minimum=0.0),
                                         "using": choice("odometry", "ground_truth")}),
        }),
    },
    "free_direction": {
        "using": USING,
        "speed": SPEED,
        "exclude": directions,
        "settle_time": number(minimum=0.0),
        "tolerance_deg": number(above=0.0),
        "grid_deg": number(above=0.0, maximum=360.0),
    },
    "turn_side": {
        "angle_deg": number(above=0.0, maximum=180.0),
        "prefer": choice("left", "right"),
        "using": USING,
        "speed": SPEED,
        "settle_time": number(minimum=0.0),
        "tolerance_deg": number(above=0.0),
        "grid_deg": number(above=0.0, maximum=360.0),
    },
    "maze_explore": {
        "cell": number(above=0.0),
        "speed": SPEED,
        "turn_speed": SPEED,
        "open_beyond": number(above=0.0),
        "settle_time": number(minimum=0.0),
        "buffer": integer(minimum=1),
        "kp": number(minimum=0.0),
        "ki": number(minimum=0.0),
        "heading_gain": number(minimum=0.0),
        "hand": choice("right", "left"),
    },
    "subsumption": {
        "duration": number(above=0.0),
        "speed": SPEED,
        "avoid_below": number(above=0.0),
        "follow_within": number(above=0.0),
        "set_point": number(above=0.0),
        "kp": number(minimum=0.0),
        "ki": number(minimum=0.0),
        "kd": number(minimum=0.0),
        "gain": number(above=0.0),
        "seed": integer(),
    },
    "wander": {
        "seed": integer(),
        "max_turn_deg": number(minimum=0.0, maximum=180.0),
        "speed": SPEED,
        "stop_at": number(above=0.0),
        "max_distance": number(above=0.0),
        "using": USING,
    },
}
"""Accepted fields of every task type (``name`` and ``timeout`` are accepted by all)."""


def task_list(value: Any, at: _Where) -> tuple["TaskSpec", ...]:
    """A non-empty list of tasks (the body of a ``repeat``), validated like the scenario's."""
    if not isinstance(value, list) or not value:
        raise at.error(f"must be a non-empty list of tasks, got {value!r}")
    return tuple(_parse_task(entry, i, at.child(i)) for i, entry in enumerate(value))


TASK_FIELDS["repeat"] = {
    "tasks": task_list,
    "until": mapping_of({"dead_end": number(above=0.0)}),
    "times": integer(minimum=1),
    "max": integer(minimum=1),
}

REQUIRED: dict[str, tuple[str, ...]] = {"wall_follow": ("side", "set_point", "until"), "repeat": ("tasks",)}


def _cross_checks(kind: str, fields: dict[str, Any], at: _Where) -> None:
    """Rules that involve several fields of one task."""
    def one_of(a: str, b: str) -> None:
        if (a in fields) == (b in fields):
            given = "both" if a in fields else "neither"
            raise at.error(f"give exactly one of '{a}' and '{b}' ({given} given)")

    if kind == "turn":
        one_of("by_deg", "to_heading")
        if "to_heading" in fields and fields.get("using", "odometry") != "compass":
            raise at.child("using").error(
                f"to_heading needs 'using: compass', got {fields.get('using', 'odometry')!r}")
    if "grid_deg" in fields and fields.get("using", "odometry") != "odometry":
        raise at.child("grid_deg").error(
            f"needs 'using: odometry' (the run's odometry heading), got using {fields['using']!r}")
    if kind in ("turn", "move") and "min_speed" in fields and fields["min_speed"] > fields.get("speed", 100.0):
        raise at.child("min_speed").error(f"must not exceed speed ({fields.get('speed')!r}), got {fields['min_speed']!r}")
    if kind == "move":
        one_of("distance", "until_front")
        if "until_front" in fields:
            safety = fields.get("safety_stop", 0.1)
            if safety >= fields["until_front"]:
                raise at.child("safety_stop").error(
                    f"must be below until_front ({fields['until_front']!r}) or 0 to disable, got {safety!r}")
    if kind == "wall_follow":
        if "far_limit" in fields and fields["far_limit"] <= fields["set_point"]:
            raise at.child("far_limit").error(
                f"must be above set_point ({fields['set_point']!r}), got {fields['far_limit']!r}")
        if "speed_sonars" in fields and "speed_gain" not in fields:
            raise at.child("speed_sonars").error("go with speed_gain (the report-003 speed law): give speed_gain too")
        if "speed_figure" in fields and "speed_gain" not in fields:
            raise at.child("speed_figure").error("goes with speed_gain (the report-003 speed law): give speed_gain too")
        until = fields["until"]
        if "dead_end_spin" in until and "corner_turn" not in fields:
            raise at.child("until").child("dead_end_spin").error(
                "watches the corner spin: give corner_turn too")
        if "corner_clear" in fields:
            if "corner_turn" not in fields:
                raise at.child("corner_clear").error("goes with corner_turn: give corner_turn too")
            if fields["corner_clear"] <= fields["corner_turn"]:
                raise at.child("corner_clear").error(
                    f"must be above corner_turn ({fields['corner_turn']!r}), got {fields['corner_clear']!r}")
        if not until:
            raise at.child("until").error(
                "needs at least one end condition (front_below, dead_end_spin, distance, duration, back_at_start)")
    if kind == "repeat":
        if ("until" in fields) == ("times" in fields):
            given = "both" if "until" in fields else "neither"
            raise at.error(f"give exactly one of 'until' (an exit test) and 'times' ({given} given)")
        if "until" in fields and not fields["until"]:
            raise at.child("until").error("needs an exit test (dead_end)")
        if "max" in fields and "times" in fields:
            raise at.child("max").error(f"goes with 'until', not with 'times' (times: {fields['times']!r})")
    if kind == "wander":
        if fields.get("stop_at", 0.4) <= 0:
            raise at.child("stop_at").error("must be > 0")


@dataclass(frozen=True)
class TaskSpec:
    """One validated entry of the task list."""

    index: int
    kind: str
    fields: Mapping[str, Any] = field(default_factory=dict)
    path: str = ""          # where the entry sits, e.g. "tasks[1].repeat.tasks[0]"; "" = tasks[index]

    @property
    def name(self) -> str:
        return str(self.fields.get("name", self.kind))

    @property
    def where(self) -> str:
        return f"{self.path or f'tasks[{self.index}]'}.{self.kind}"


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
    root = _Where(source, "")
    if not isinstance(data, Mapping):
        raise root.error(f"a scenario must be a mapping with a 'tasks' list, got {type(data).__name__}")
    for key in data:
        if key not in _TOP_LEVEL:
            raise root.child(str(key)).error(f"unknown field (known fields: {', '.join(_TOP_LEVEL)})")
    name = word(data["name"], root.child("name")) if "name" in data else Path(source).stem
    description = data.get("description", "")
    if not isinstance(description, str):
        raise root.child("description").error(f"must be a string, got {description!r}")
    robot = None
    if "robot" in data:
        robot_value = data["robot"]
        if not isinstance(robot_value, str) or not robot_value.strip():
            raise root.child("robot").error(f"must be a robot name or a path, got {robot_value!r}")
        robot = robot_value.strip()
    period = number(above=0.0, maximum=1.0)(data["period"], root.child("period")) if "period" in data else DEFAULT_PERIOD
    max_collisions = (integer(minimum=0)(data["max_collisions"], root.child("max_collisions"))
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
    return _parse_task(entry, index, _Where(source, f"tasks[{index}]"))


def _parse_task(entry: Any, index: int, at: _Where) -> TaskSpec:
    path = at.where
    if isinstance(entry, str):
        kind, raw = entry, None
    elif isinstance(entry, Mapping) and len(entry) == 1:
        kind, raw = next(iter(entry.items()))
    else:
        raise at.error(f"a task is a mapping with exactly one task name as key, got {entry!r}")
    if kind not in TASK_FIELDS:
        raise at.error(f"unknown task {kind!r} (known tasks: {', '.join(TASK_FIELDS)})")
    at = at.child(str(kind))
    fields = check_fields(raw, {**TASK_FIELDS[kind], **COMMON}, at, required=REQUIRED.get(kind, ()))
    _cross_checks(kind, fields, at)
    return TaskSpec(index=index, kind=kind, fields=fields, path=path)


# --- binding to a robot ------------------------------------------------------------------
def _sonar_names(value: Any, robot: RobotSpec, at: _Where) -> tuple[str, ...]:
    if isinstance(value, str):
        if value in DIRECTIONS:
            names = robot.direction_group(value)
            if not names:
                raise at.error(f"robot {robot.name!r} has no sonar looking {value}")
            return names
        value = (value,)
    for i, name in enumerate(value):
        if name not in robot.sonar_names:
            raise at.child(i).error(
                f"robot {robot.name!r} has no sonar {name!r} (sonars: {', '.join(robot.sonar_names)})")
    return tuple(value)


def build_task(spec: TaskSpec, robot: RobotSpec, *, source: str = "<memory>") -> Task:
    """Instantiate the task of ``spec`` for ``robot`` (robot-dependent checks happen here)."""
    at = _Where(source, spec.where)
    kwargs = dict(spec.fields)
    if kwargs.get("using") == "compass" and not robot.has_compass:
        raise at.child("using").error(f"robot {robot.name!r} has no compass")
    if spec.kind == "move":
        if "sensors" in kwargs:
            kwargs["sensors"] = _sonar_names(kwargs["sensors"], robot, at.child("sensors"))
        elif "until_front" in kwargs and not robot.direction_group("front"):
            raise at.child("until_front").error(f"robot {robot.name!r} has no front sonar")
    if spec.kind in ("free_direction", "turn_side", "wander", "maze_explore", "subsumption"):
        needed = {"turn_side": ("left", "right"), "maze_explore": ("front", "left", "right"),
                  "subsumption": ("front", "left", "right")}.get(spec.kind, ("front",))
        for direction in needed:
            if not robot.direction_group(direction):
                raise at.error(f"robot {robot.name!r} has no {direction} sonar")
    if spec.kind == "wall_follow":
        sensing = kwargs.pop("sensing", {})
        until = kwargs.pop("until", {})
        kwargs["mode"] = sensing.get("mode", "min")
        sonars = sensing.get("sonars")
        if sonars is None:
            for side in (("left", "right") if kwargs["side"] == "auto" else (kwargs["side"],)):
                if not robot.side_sonars(side):
                    raise at.child("side").error(f"robot {robot.name!r} has no sonar on the {side} side")
        elif isinstance(sonars, dict):
            _sonar_names(tuple(sonars), robot, at.child("sensing").child("sonars"))
        else:
            sonars = _sonar_names(sonars, robot, at.child("sensing").child("sonars"))
        kwargs["sonars"] = sonars
        for key in ("front_below", "dead_end_spin", "distance", "duration"):
            if key in until:
                kwargs[key] = until[key]
        if "back_at_start" in until:
            kwargs["back_at_start_radius"] = until["back_at_start"].get("radius", 0.15)
            kwargs["back_at_start_after"] = until["back_at_start"].get("after", 10.0)
            kwargs["back_at_start_using"] = until["back_at_start"].get("using", "odometry")
        if "speed_sonars" in kwargs:
            speed_sonars = kwargs["speed_sonars"]
            if isinstance(speed_sonars, dict):
                _sonar_names(tuple(speed_sonars), robot, at.child("speed_sonars"))
            else:
                kwargs["speed_sonars"] = _sonar_names(speed_sonars, robot, at.child("speed_sonars"))
        if (kwargs.get("front_below") is not None or kwargs.get("corner_turn") is not None) and not robot.direction_group("front"):
            raise at.child("until").error(f"robot {robot.name!r} has no front sonar")

    if spec.kind == "repeat":
        body: tuple[TaskSpec, ...] = kwargs.pop("tasks")
        for inner in body:
            build_task(inner, robot, source=source)     # robot-dependent checks, named by their path
        kwargs["body"] = [partial(build_task, inner, robot, source=source) for inner in body]
        until = kwargs.pop("until", {})
        if "dead_end" in until:
            kwargs["dead_end"] = until["dead_end"]
            for direction in ("front", "left", "right"):
                if not robot.direction_group(direction):
                    raise at.child("until").child("dead_end").error(f"robot {robot.name!r} has no {direction} sonar")
        if "max" in kwargs:
            kwargs["max_rounds"] = kwargs.pop("max")
    cls = TASK_TYPES[spec.kind]
    try:
        return cls(robot, **kwargs)
    except (TypeError, ValueError) as exc:  # a rule the schema did not catch
        raise at.error(str(exc)) from None


def build_tasks(scenario: Scenario, robot: RobotSpec) -> list[Task]:
    """Fresh task objects for every entry of the scenario."""
    return [build_task(spec, robot, source=scenario.source) for spec in scenario.tasks]
