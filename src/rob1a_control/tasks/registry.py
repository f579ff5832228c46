"""The task registry: each task class registers itself with its parameter spec.

A task class declares its scenario name (``kind``), its fields (``params``, a tuple of
:class:`~rob1a_control.tasks.schema.Param`: name, checker = type and range, doc, the
constructor keyword it feeds) and, when its constructor takes typed groups, ``groups``
(keyword -> frozen dataclass built from the params whose ``to`` starts with it), and is
decorated with :func:`register_task`. From that one declaration:

* :func:`parse_task` validates a scenario entry (unknown and missing fields, types,
  ranges, then the class's ``check_params`` for rules between fields);
* :func:`build_task` fits the fields to a robot (sonar names, compass, the directions a
  field ``needs``, then the class's ``bind_robot``) and calls the constructor;
* :mod:`rob1a_control.tasks.docs_table` renders the docs' tables (tested equal to
  docs/control.md).

Adding a task parameter: add its ``Param`` to the class's ``params`` and the keyword
(or group field) it feeds to the constructor; the loader, the builder and the docs'
table follow (regenerate the docs' table, the test says how). :func:`register_task`
refuses, at import, a param whose ``to`` names no constructor keyword or group field.
"""

from __future__ import annotations

import dataclasses
import inspect
from dataclasses import dataclass, field
from functools import partial
from typing import Any, Callable, Iterator, Mapping, TypeVar

from rob1a_control.tasks.base import Task
from rob1a_control.tasks.schema import Check, Fields, Number, Param, Where, Word, check_fields
from rob1a_interfaces.robot import RobotSpec

__all__ = ["COMMON", "TASKS", "TaskList", "TaskSpec", "build_task", "param_default", "parse_task",
           "register_task", "walk_params"]

COMMON: tuple[Param, ...] = (
    Param("name", Word(), "shown in `control/state` and the result; default the task type"),
    Param("timeout", Number(above=0.0), "sim seconds; a task still running then fails"),
)
"""Fields every task accepts."""

TASKS: dict[str, type[Task]] = {}
"""Registered task classes by their scenario name, in registration order."""

T = TypeVar("T", bound=type[Task])
_MISSING = inspect.Parameter.empty


def register_task(cls: T) -> T:
    """Class decorator: register ``cls`` under ``cls.kind`` after checking its params."""
    if cls.kind in TASKS:
        raise TypeError(f"task {cls.kind!r} registered twice ({TASKS[cls.kind].__name__}, {cls.__name__})")
    for _, target, param in walk_params(cls.params + COMMON):
        if target is not None:
            param_default(cls, param, target)   # raises for a param that feeds nothing
    TASKS[cls.kind] = cls
    return cls


def walk_params(params: tuple[Param, ...], name: str = "", target: str = "",
                ) -> Iterator[tuple[str, str | None, Param]]:
    """(dotted field name, constructor path or None for a flat mapping, param), nested ones too."""
    for param in params:
        flat = isinstance(param.check, Fields) and param.check.flat
        path = None if flat else target + param.target
        yield name + param.name, path, param
        if isinstance(param.check, Fields):
            yield from walk_params(param.check.params, f"{name}{param.name}.", target if path is None else path + ".")


def param_default(cls: type[Task], param: Param, target: str | None = None) -> Any:
    """The code's default of a param fed to ``target`` (a constructor keyword or a group
    field); ``inspect.Parameter.empty`` if it has none. Raises TypeError if ``target`` is neither."""
    head, _, rest = (target or param.target).rpartition(".")
    if not head:
        signature = inspect.signature(cls.__init__)
        if rest not in signature.parameters:
            raise TypeError(f"{cls.__name__}: param {param.name!r} feeds {rest!r}, not a keyword of __init__")
        return signature.parameters[rest].default
    group = cls.groups.get(head)
    if group is None:
        raise TypeError(f"{cls.__name__}: param {param.name!r} feeds group {head!r}, not in {cls.__name__}.groups")
    for item in dataclasses.fields(group):
        if item.name == rest:
            if item.default is not dataclasses.MISSING:
                return item.default
            if item.default_factory is not dataclasses.MISSING:
                return item.default_factory()
            return _MISSING
    raise TypeError(f"{cls.__name__}: param {param.name!r} feeds {rest!r}, not a field of {group.__name__}")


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


# --- parsing -----------------------------------------------------------------------------
def parse_task(entry: Any, index: int, at: Where) -> TaskSpec:
    """Validate one entry of a task list: ``{kind: {fields}}`` or a bare ``kind``."""
    path = at.where
    if isinstance(entry, str):
        kind, raw = entry, None
    elif isinstance(entry, Mapping) and len(entry) == 1:
        kind, raw = next(iter(entry.items()))
    else:
        raise at.error(f"a task is a mapping with exactly one task name as key, got {entry!r}")
    if kind not in TASKS:
        raise at.error(f"unknown task {kind!r} (known tasks: {', '.join(TASKS)})")
    cls = TASKS[kind]
    at = at.child(str(kind))
    params = cls.params + COMMON
    fields = check_fields(raw, {p.name: p.check for p in params}, at, required=[p.name for p in params if p.required])
    cls.check_params(fields, at)
    return TaskSpec(index=index, kind=kind, fields=fields, path=path)


class TaskList(Check):
    """A non-empty list of tasks (the body of a ``repeat``), validated like the scenario's;
    bound to a robot it is a list of factories of fresh tasks."""

    type_name = "task list"

    def __call__(self, value: Any, at: Where) -> tuple[TaskSpec, ...]:
        if not isinstance(value, list) or not value:
            raise at.error(f"must be a non-empty list of tasks, got {value!r}")
        return tuple(parse_task(entry, i, at.child(i)) for i, entry in enumerate(value))

    def range_text(self) -> str:
        return "non-empty, in the scenario's format"

    def bind(self, value: Any, robot: RobotSpec, at: Where) -> list[Callable[[], Task]]:
        for inner in value:
            build_task(inner, robot, source=at.source)    # robot-dependent checks, named by their path
        return [partial(build_task, inner, robot, source=at.source) for inner in value]


# --- building ----------------------------------------------------------------------------
class _Group(dict):
    """Constructor arguments being gathered for one typed group."""


def _gather(params: tuple[Param, ...], fields: Mapping[str, Any], robot: RobotSpec, at: Where,
            into: dict[str, Any]) -> None:
    for param in params:
        if param.name not in fields:
            continue
        place = at.child(param.name)
        for direction in param.needs:
            if not robot.direction_group(direction):
                raise place.error(f"robot {robot.name!r} has no {direction} sonar")
        node = into
        *heads, last = param.target.split(".")
        for head in heads:
            node = node.setdefault(head, _Group())
        if isinstance(param.check, Fields):
            group = node if param.check.flat else node.setdefault(last, _Group())
            _gather(param.check.params, fields[param.name], robot, place, group)
        else:
            node[last] = param.check.bind(fields[param.name], robot, place)


def _materialize(cls: type[Task], values: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in values.items():
        if isinstance(value, _Group):
            path = prefix + key
            value = cls.groups[path](**_materialize(cls, value, path + "."))
        out[key] = value
    return out


def build_task(spec: TaskSpec, robot: RobotSpec, *, source: str = "<memory>") -> Task:
    """Instantiate the task of ``spec`` for ``robot`` (robot-dependent checks happen here)."""
    at = Where(source, spec.where)
    cls = TASKS[spec.kind]
    for direction in cls.needs_sonars:
        if not robot.direction_group(direction):
            raise at.error(f"robot {robot.name!r} has no {direction} sonar")
    gathered: dict[str, Any] = {}
    _gather(cls.params + COMMON, spec.fields, robot, at, gathered)
    cls.bind_robot(spec.fields, robot, at)
    try:
        return cls(robot, **_materialize(cls, gathered))
    except (TypeError, ValueError) as exc:  # a rule the schema did not catch
        raise at.error(str(exc)) from None
