"""The docs' task tables, rendered from the task registry (so docs/control.md cannot drift).

docs/control.md holds generated blocks between marker lines::

    <!-- generated: task-overview -->          every task, its class and its fields
    <!-- generated: task-fields wall_follow --> one task's fields: type, range, default, meaning
    <!-- end generated -->

:func:`refresh_task_tables` rewrites every block from the registry; a test asserts the
page equals its refreshed self.
"""

from __future__ import annotations

import inspect
import math
import re

from rob1a_control.errors import ControlError
from rob1a_control.tasks.base import Task
from rob1a_control.tasks.registry import COMMON, TASKS, param_default, walk_params

__all__ = ["refresh_task_tables", "render_task_overview", "render_task_table"]

_BLOCK = re.compile(r"(<!-- generated: (task-overview|task-fields (\w+)) -->\n)(.*?)(<!-- end generated -->)", re.S)


def _cell(text: str) -> str:
    return text.replace("|", "\\|")


def _show(value: object) -> str:
    """A code default as the docs show it."""
    if value is inspect.Parameter.empty:
        return "(required)"
    if value is None or (isinstance(value, float) and math.isinf(value)):
        return "none"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float)):
        return f"{value:g}"
    if isinstance(value, str):
        return f"`{value}`"
    if isinstance(value, (tuple, list)) and not value:
        return "[]"
    raise TypeError(f"no docs form for the default {value!r}: give the Param a 'shown'")


def _timeout_default(cls: type[Task]) -> str:
    return cls.timeout_shown or _show(cls.default_timeout)


def render_task_table(kind: str) -> str:
    """The markdown table of the fields of task ``kind`` (nested fields as ``until.distance``)."""
    cls = TASKS[kind]
    lines = ["| field | type | range | default | meaning |", "|---|---|---|---|---|"]
    for name, target, param in walk_params(cls.params):
        if param.shown is not None:
            default = param.shown
        elif param.required:
            default = "(required)"
        elif target is None or param.check.type_name == "mapping":
            default = ""
        else:
            code = param_default(cls, param, target)
            # a group field without a default is off until the field is given
            default = "none" if code is inspect.Parameter.empty else _show(code)
        lines.append(f"| `{name}` | {param.check.type_name} | {_cell(param.check.range_text())} | "
                     f"{_cell(default)} | {_cell(param.doc)} |")
    timeout = next(p for p in COMMON if p.name == "timeout")
    lines.append(f"| `timeout` | {timeout.check.type_name} | {timeout.check.range_text()} | "
                 f"{_timeout_default(cls)} | {timeout.doc} |")
    return "\n".join(lines) + "\n"


def render_task_overview() -> str:
    """The markdown table of every registered task: its class, what it does, its fields."""
    lines = ["| task | class | what it does | fields |", "|---|---|---|---|"]
    for kind, cls in TASKS.items():
        summary = (inspect.getdoc(cls) or "").split("\n\n")[0].replace("\n", " ").replace("``", "`")
        fields = ", ".join(f"`{p.name}`" for p in cls.params)
        lines.append(f"| `{kind}` | `{cls.__name__}` | {_cell(summary)} | {fields} |")
    return "\n".join(lines) + "\n"


def refresh_task_tables(markdown: str) -> str:
    """``markdown`` with every generated block rendered again from the registry."""
    def render(match: re.Match[str]) -> str:
        kind = match.group(3)
        if kind is not None and kind not in TASKS:
            raise ControlError(f"generated block names an unknown task {kind!r} (known tasks: {', '.join(TASKS)})")
        body = render_task_overview() if kind is None else render_task_table(kind)
        return match.group(1) + body + match.group(5)

    return _BLOCK.sub(render, markdown)
