"""What a task parameter is: a checker for its value, its place in the file, its spec.

A :class:`Param` is one field of a task in a scenario file: its name, a :class:`Check`
(the type and the range, which also turns the value into what the task's constructor
takes), the doc line the docs' table shows, and ``to``, the constructor keyword it feeds
(dotted for a field of a typed group, ``"until.front_below"``). Task classes list their
params in ``Task.params``; :mod:`rob1a_control.tasks.registry` validates scenario files,
builds tasks and renders the docs' tables from them.

Every checker raises :class:`~rob1a_control.errors.ScenarioError` through a
:class:`Where`, so each mistake names the file, the place
(``tasks[3].wall_follow.controller.kp``) and the bad value.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Mapping, Sequence

from rob1a_control.controllers import CONTROLLER_FIELDS, ControllerSpec
from rob1a_control.errors import ScenarioError
from rob1a_interfaces.robot import DIRECTIONS, RobotSpec

__all__ = [
    "Boolean",
    "Check",
    "Choice",
    "ControllerCheck",
    "Directions",
    "Fields",
    "Integer",
    "Number",
    "Param",
    "SPEED",
    "SonarList",
    "SonarWeights",
    "USING",
    "Using",
    "Where",
    "Word",
    "check_fields",
    "sonar_names",
]


class Where:
    """Where a value sits in the file, for error messages."""

    def __init__(self, source: str, where: str) -> None:
        self.source = source
        self.where = where

    def child(self, key: str | int) -> "Where":
        if isinstance(key, int):
            return Where(self.source, f"{self.where}[{key}]")
        return Where(self.source, f"{self.where}.{key}" if self.where else key)

    def error(self, message: str) -> ScenarioError:
        return ScenarioError(self.source, self.where, message)


class Check:
    """A field's type and range: ``check(value, at)`` validates, ``bind`` fits it to a robot."""

    type_name = "any"

    def __call__(self, value: Any, at: Where) -> Any:
        return value

    def range_text(self) -> str:
        """The accepted values, for the docs' table ("" = any of the type)."""
        return ""

    def bind(self, value: Any, robot: RobotSpec, at: Where) -> Any:
        """The validated value for ``robot`` (sonar names resolved); raises at ``at``."""
        return value


@dataclass(frozen=True)
class Number(Check):
    """A finite number within bounds (``above`` = strictly greater)."""

    minimum: float | None = None
    maximum: float | None = None
    above: float | None = None
    nonzero: bool = False
    type_name = "number"

    def __call__(self, value: Any, at: Where) -> float:
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise at.error(f"must be a finite number, got {value!r}")
        if self.minimum is not None and value < self.minimum:
            raise at.error(f"must be >= {self.minimum:g}, got {value!r}")
        if self.above is not None and value <= self.above:
            raise at.error(f"must be > {self.above:g}, got {value!r}")
        if self.maximum is not None and value > self.maximum:
            raise at.error(f"must be <= {self.maximum:g}, got {value!r}")
        if self.nonzero and value == 0:
            raise at.error(f"must not be 0, got {value!r}")
        return float(value)

    def range_text(self) -> str:
        low = (f"[{self.minimum:g}" if self.minimum is not None
               else f"({self.above:g}" if self.above is not None else None)
        if low is not None and self.maximum is not None:
            return f"{low}, {self.maximum:g}]"
        if self.maximum is not None:
            return f"<= {self.maximum:g}"
        if low is not None:
            return (">= " if low.startswith("[") else "> ") + low[1:]
        return "≠ 0" if self.nonzero else ""


@dataclass(frozen=True)
class Integer(Check):
    """A whole number, at least ``minimum``."""

    minimum: int | None = None
    type_name = "integer"

    def __call__(self, value: Any, at: Where) -> int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise at.error(f"must be an integer, got {value!r}")
        if self.minimum is not None and value < self.minimum:
            raise at.error(f"must be >= {self.minimum}, got {value!r}")
        return int(value)

    def range_text(self) -> str:
        return "" if self.minimum is None else f">= {self.minimum}"


class Boolean(Check):
    """``true`` or ``false``."""

    type_name = "bool"

    def __call__(self, value: Any, at: Where) -> bool:
        if not isinstance(value, bool):
            raise at.error(f"must be true or false, got {value!r}")
        return value


class Choice(Check):
    """One of a few words."""

    type_name = "word"

    def __init__(self, *options: str) -> None:
        self.options = options

    def __call__(self, value: Any, at: Where) -> str:
        if value not in self.options:
            raise at.error(f"must be one of {', '.join(self.options)}; got {value!r}")
        return str(value)

    def range_text(self) -> str:
        return ", ".join(f"`{option}`" for option in self.options)


class Using(Choice):
    """How a turn is measured: ``odometry`` or ``compass`` (which the robot must have)."""

    def __init__(self) -> None:
        super().__init__("odometry", "compass")

    def bind(self, value: Any, robot: RobotSpec, at: Where) -> Any:
        if value == "compass" and not robot.has_compass:
            raise at.error(f"robot {robot.name!r} has no compass")
        return value


class Word(Check):
    """One word (no spaces)."""

    type_name = "word"

    def __call__(self, value: Any, at: Where) -> str:
        if not isinstance(value, str) or not value or any(c.isspace() for c in value):
            raise at.error(f"must be one word (no spaces), got {value!r}")
        return value


def sonar_names(value: Any, robot: RobotSpec, at: Where) -> tuple[str, ...]:
    """A direction word or sonar names, as the robot's sonar names (unknown ones are errors)."""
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


class SonarList(Check):
    """A direction word (front/back/left/right) or a list of sonar names."""

    type_name = "sonars"

    def __call__(self, value: Any, at: Where) -> tuple[str, ...] | str:
        if isinstance(value, str):
            return Word()(value, at)
        if not isinstance(value, list) or not value:
            raise at.error(f"must be a direction word or a non-empty list of sonar names, got {value!r}")
        return tuple(Word()(item, at.child(i)) for i, item in enumerate(value))

    def range_text(self) -> str:
        return "a direction word or a list of sonar names"

    def bind(self, value: Any, robot: RobotSpec, at: Where) -> Any:
        return sonar_names(value, robot, at)


class SonarWeights(SonarList):
    """Like :class:`SonarList`, or a mapping sonar name -> weight (> 0)."""

    def __call__(self, value: Any, at: Where) -> tuple[str, ...] | str | dict[str, float]:
        if isinstance(value, Mapping):
            if not value:
                raise at.error("must not be empty")
            return {Word()(k, at.child(str(k))): Number(above=0.0)(v, at.child(str(k))) for k, v in value.items()}
        return super().__call__(value, at)

    def range_text(self) -> str:
        return "a direction word, a list of sonar names or `{name: weight}`"

    def bind(self, value: Any, robot: RobotSpec, at: Where) -> Any:
        if isinstance(value, dict):
            sonar_names(tuple(value), robot, at)
            return value
        return sonar_names(value, robot, at)


class Directions(Check):
    """A list of direction words."""

    type_name = "list"

    def __call__(self, value: Any, at: Where) -> tuple[str, ...]:
        if not isinstance(value, list):
            raise at.error(f"must be a list of directions, got {value!r}")
        return tuple(Choice(*DIRECTIONS)(item, at.child(i)) for i, item in enumerate(value))

    def range_text(self) -> str:
        return "of " + ", ".join(f"`{d}`" for d in DIRECTIONS)


def check_fields(value: Any, fields: Mapping[str, Check], at: Where,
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


class Fields(Check):
    """A mapping of named fields, each a :class:`Param` of its own (``until: {distance: 2}``).

    Its params' ``to`` are relative to the group the mapping's own param feeds; with
    ``flat`` the mapping feeds no group and its fields go where the mapping sits.
    """

    type_name = "mapping"

    def __init__(self, *params: "Param", flat: bool = False) -> None:
        self.params = params
        self.flat = flat

    def __call__(self, value: Any, at: Where) -> dict[str, Any]:
        return check_fields(value, {p.name: p.check for p in self.params}, at,
                            required=[p.name for p in self.params if p.required])


class ControllerCheck(Check):
    """A controller: ``{type: bang_bang | p | pd | pid, <its gains>}`` (see docs/control.md)."""

    type_name = "controller"

    def __call__(self, value: Any, at: Where) -> ControllerSpec:
        if not isinstance(value, Mapping):
            raise at.error(f"must be a mapping with a 'type', got {value!r}")
        kind = value.get("type")
        if not isinstance(kind, str) or kind not in CONTROLLER_FIELDS:
            raise at.child("type").error(f"must be one of {', '.join(CONTROLLER_FIELDS)}; got {kind!r}")
        checkers: dict[str, Check] = {"type": Choice(*CONTROLLER_FIELDS)}
        for name in CONTROLLER_FIELDS[kind]:
            checkers[name] = Number(minimum=0.0) if name != "delta_max" else Number(above=0.0)
        required = {"bang_bang": ("delta",), "p": ("kp",), "sqrt": ("kp",), "pd": ("kp", "kd"),
                    "pid": ("kp", "ki", "kd")}[kind]
        return ControllerSpec(**check_fields(value, checkers, at, required=required))

    def range_text(self) -> str:
        return "see *Controllers*"


@dataclass(frozen=True)
class Param:
    """One field of a task in a scenario file.

    ``to`` is the constructor keyword the value goes to ("" = ``name``); a dotted ``to``
    (``"corner.below"``) is a field of the typed group the task class declares for its
    first part (``Task.groups``). ``shown`` is the default as the docs show it when the
    code's default says too little (``"corner_turn + 0.05"``); otherwise the docs show
    the constructor's (or the group's) default. ``needs``: directions the robot must have
    a sonar looking at when the field is given.
    """

    name: str
    check: Check
    doc: str
    to: str = ""
    required: bool = False
    shown: str | None = None
    needs: tuple[str, ...] = ()

    @property
    def target(self) -> str:
        return self.to or self.name


SPEED = Number(above=0.0, maximum=100.0)
"""A wheel speed in %."""
USING = Using()
