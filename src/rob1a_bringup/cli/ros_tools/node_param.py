"""``rob1a node list`` and ``rob1a param list|get|describe``: ``ros2 node`` / ``ros2 param``
for pip users, through the parameter services every rclpy node offers
(rcl_interfaces/srv/ListParameters, GetParameters, DescribeParameters), printed as ros2param
prints them.
"""

from __future__ import annotations

import sys
from typing import TYPE_CHECKING, Any

from rob1a_bringup.tools.errors import ToolError
from rob1a_bringup.tools.session import RosSession

if TYPE_CHECKING:
    from rclpy.parameter_client import AsyncParameterClient

__all__ = ["node_list", "param_describe", "param_get", "param_list"]

SERVICE_TIMEOUT = 10.0
"""Seconds to wait for a node's parameter services and for each answer."""
NODE_WAIT = 10.0
"""Wall seconds to find a node asked for by name before it counts as not found."""

# rcl_interfaces/msg/ParameterType: type number -> (ros2param's type name, its `get` label, value field)
_TYPES = {
    1: ("boolean", "Boolean value is:", "bool_value"),
    2: ("integer", "Integer value is:", "integer_value"),
    3: ("double", "Double value is:", "double_value"),
    4: ("string", "String value is:", "string_value"),
    5: ("byte array", "Byte values are:", "byte_array_value"),
    6: ("boolean array", "Boolean values are:", "bool_array_value"),
    7: ("integer array", "Integer values are:", "integer_array_value"),
    8: ("double array", "Double values are:", "double_array_value"),
    9: ("string array", "String values are:", "string_array_value"),
}


def _out(text: str) -> None:
    sys.stdout.write(text)
    sys.stdout.flush()


def node_list(*, include_hidden: bool = False, count: bool = False) -> int:
    """``rob1a node list``: the full name of each node, one a line (``-c``: how many)."""
    with RosSession("node") as s:
        s.discover()
        names = s.node_names(include_hidden)
        _out(f"{len(names)}\n" if count else "".join(f"{n}\n" for n in names))
    return 0


def _full_node_name(name: str) -> str:
    return name if name.startswith("/") else "/" + name


def _find_node(s: RosSession, name: str) -> str:
    full = _full_node_name(name)
    # A node asked for by name: Fast DDS may discover a process only at its next
    # announcement, seconds later on a busy machine, so wait longer than a plain listing.
    if not s.discover(lambda: full in s.node_names(True), at_most=NODE_WAIT):
        others = ", ".join(s.node_names()) or "none"
        raise ToolError(f"node {full} not found (nodes: {others})")
    return full


def _client(s: RosSession, full: str) -> AsyncParameterClient:
    from rclpy.parameter_client import AsyncParameterClient

    client = AsyncParameterClient(s.node, full)
    if not s.spin_until(client.services_are_ready, SERVICE_TIMEOUT):
        raise ToolError(f"node {full} offers no parameter services (started with start_parameter_services=False?)")
    return client


def _answer(s: RosSession, future: Any, full: str, what: str) -> Any:
    if not s.spin_until(future.done, SERVICE_TIMEOUT) or future.result() is None:
        raise ToolError(f"node {full} did not answer {what} within {SERVICE_TIMEOUT:g} s")
    return future.result()


def param_list(node: str | None = None, *, prefixes: tuple[str, ...] = (), show_types: bool = False) -> int:
    """``rob1a param list [NODE]``: the node's parameter names, sorted, indented by two spaces."""
    with RosSession("param") as s:
        if node is not None:
            nodes = [_find_node(s, node)]
        else:
            s.discover()
            nodes = s.node_names()
        for full in nodes:
            try:
                client = _client(s, full)
            except ToolError as exc:
                if node is not None:
                    raise
                print(f"rob1a param list: {exc}", file=sys.stderr)
                continue
            names = sorted(_answer(s, client.list_parameters(list(prefixes)), full, "list_parameters").result.names)
            types: dict[str, str] = {}
            if show_types and names:
                described = _answer(s, client.describe_parameters(names), full, "describe_parameters")
                types = {d.name: _type_name(d.type) for d in described.descriptors}
            lines = [f"{full}:\n"] if node is None else []
            lines += [f"  {n} (type: {types[n]})\n" if show_types else f"  {n}\n" for n in names]
            _out("".join(lines))
    return 0


def _type_name(number: int) -> str:
    return _TYPES[number][0] if number in _TYPES else "not set"


def _value(pvalue: Any) -> Any:
    value = getattr(pvalue, _TYPES[pvalue.type][2])
    if _TYPES[pvalue.type][0].endswith("array"):
        return [v.item() if hasattr(v, "item") else v for v in value]
    return value


def param_get(node: str, name: str, *, hide_type: bool = False) -> int:
    """``rob1a param get NODE NAME``: e.g. ``Integer value is: 3``."""
    with RosSession("param") as s:
        full = _find_node(s, node)
        client = _client(s, full)
        response = _answer(s, client.get_parameters([name]), full, "get_parameters")
        if not response.values or response.values[0].type not in _TYPES:
            raise ToolError(f"node {full} has no parameter {name!r} (`rob1a param list {full}` shows them)")
        pvalue = response.values[0]
        value = _value(pvalue)
        _out(f"{value}\n" if hide_type else f"{_TYPES[pvalue.type][1]} {value}\n")
    return 0


def param_describe(node: str, names: list[str]) -> int:
    """``rob1a param describe NODE NAME...``: type, description and constraints of each."""
    with RosSession("param") as s:
        full = _find_node(s, node)
        client = _client(s, full)
        listed = set(_answer(s, client.list_parameters(), full, "list_parameters").result.names)
        missing = [n for n in names if n not in listed]
        if missing:
            raise ToolError(f"node {full} has no parameter {missing[0]!r} (`rob1a param list {full}` shows them)")
        response = _answer(s, client.describe_parameters(names), full, "describe_parameters")
        lines: list[str] = []
        for d in response.descriptors:
            lines.append(f"Parameter name: {d.name}")
            lines.append(f"  Type: {_type_name(d.type)}")
            if d.description:
                lines.append(f"  Description: {d.description}")
            lines.append("  Constraints:")
            if d.read_only:
                lines.append("    Read only: true")
            ranges = list(d.floating_point_range) + list(d.integer_range)
            if ranges:
                lines.append(f"    Min value: {ranges[0].from_value}")
                lines.append(f"    Max value: {ranges[0].to_value}")
                if ranges[0].step:
                    lines.append(f"    Step: {ranges[0].step}")
            if d.additional_constraints:
                lines.append(f"    Additional constraints: {d.additional_constraints}")
        _out("".join(line + "\n" for line in lines))
    return 0
