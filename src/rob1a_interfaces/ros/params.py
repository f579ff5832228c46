"""Declared, described and validated ROS parameters, with one clear line on bad input.

Each node lists its parameters as :class:`ParamSpec` values. :func:`declare_parameters`
checks the values given with ``-p`` or ``--params-file`` *before* declaring them for good,
so a bad one stops the node with ``parameter 'seed': must be an integer in [0, 2147483647],
got -1`` instead of rclpy's generic exception; it registers an on-set callback (before
declaring, so the initial values go through it too) that applies the same checks to
runtime changes. Only rclpy's public API: see :func:`declare_given`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable, Iterable, Sequence

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, SetParametersResult
from rclpy.node import Node
from rclpy.parameter import Parameter
from rob1a_interfaces.errors import Rob1aError

__all__ = ["ParamSpec", "ParameterError", "check_value", "declare_given", "declare_parameters", "one_word"]


class ParameterError(Rob1aError):
    """A parameter value a node cannot start or run with."""


def one_word(value: Any) -> str | None:
    """A validator: the value must be one word (a name that goes into a message text)."""
    if not value or any(c.isspace() for c in str(value)):
        return f"must be one word (no spaces), got {value!r}"
    return None


@dataclass(frozen=True)
class ParamSpec:
    """One parameter: default (its type), description and the values it accepts.

    ``validator(value)`` may add a node-specific check; it returns a reason or None.
    """

    name: str
    default: Any
    description: str
    read_only: bool = False
    minimum: float | None = None
    maximum: float | None = None
    exclusive_minimum: bool = False
    choices: Sequence[str] | None = None
    validator: Callable[[Any], str | None] | None = None

    def allowed(self) -> str:
        """Human text of the accepted values."""
        if self.choices:
            return "one of " + ", ".join(self.choices)
        if self.minimum is not None or self.maximum is not None:
            lo = "-inf" if self.minimum is None else _num(self.minimum)
            hi = "inf" if self.maximum is None else _num(self.maximum)
            left = "(" if self.exclusive_minimum else "["
            return f"{_kind(self.default)} in {left}{lo}, {hi}]"
        return _kind(self.default)

    def descriptor(self) -> ParameterDescriptor:
        d = ParameterDescriptor(description=self.description, read_only=self.read_only)
        d.additional_constraints = self.allowed()
        if isinstance(self.default, bool):
            return d
        if isinstance(self.default, int) and (self.minimum is not None or self.maximum is not None):
            lo = int(self.minimum) + (1 if self.exclusive_minimum else 0) if self.minimum is not None else -(2**63)
            hi = int(self.maximum) if self.maximum is not None else 2**63 - 1
            d.integer_range = [IntegerRange(from_value=lo, to_value=hi, step=1)]
        elif isinstance(self.default, float) and (self.minimum is not None or self.maximum is not None):
            # step=0.0: a continuous range. An exclusive minimum is checked by check_value.
            lo = float(self.minimum) if self.minimum is not None else -math.inf
            hi = float(self.maximum) if self.maximum is not None else math.inf
            d.floating_point_range = [FloatingPointRange(from_value=lo, to_value=hi, step=0.0)]
        return d


def check_value(spec: ParamSpec, value: Any) -> tuple[Any, str | None]:
    """(value converted to the spec's type, reason it is refused or None)."""
    default = spec.default
    allowed = spec.allowed()
    if isinstance(default, bool):
        if not isinstance(value, bool):
            return value, f"must be true or false, got {value!r}"
    elif isinstance(default, int):
        if isinstance(value, bool) or not isinstance(value, int):
            return value, f"must be {allowed}, got {value!r}"
    elif isinstance(default, float):
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            return value, f"must be {allowed}, got {value!r}"
        value = float(value)
        if not math.isfinite(value):
            return value, f"must be {allowed}, got {value!r}"
    elif isinstance(default, str):
        if not isinstance(value, str):
            return value, f"must be {allowed}, got {value!r}"
        if spec.choices and value not in spec.choices:
            return value, f"must be {allowed}, got {value!r}"
    elif isinstance(default, (list, tuple)):
        if not isinstance(value, (list, tuple)):
            return value, f"must be a list, got {value!r}"
        value = list(value)
        if default and isinstance(default[0], str) and not all(isinstance(v, str) for v in value):
            return value, f"must be a list of strings, got {value!r}"
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        too_low = spec.minimum is not None and (value < spec.minimum or (spec.exclusive_minimum and value == spec.minimum))
        too_high = spec.maximum is not None and value > spec.maximum
        if too_low or too_high:
            return value, f"must be {allowed}, got {value!r}"
    if spec.validator is not None:
        reason = spec.validator(value)
        if reason:
            return value, reason
    return value, None


def declare_parameters(node: Node, specs: Iterable[ParamSpec]) -> dict[str, Any]:
    """Declare ``specs`` on ``node``; return their values. Raises ParameterError."""
    specs = list(specs)
    by_name = {s.name: s for s in specs}
    refused: dict[str, str] = {}

    def on_set(params: list[Parameter]) -> SetParametersResult:
        for param in params:
            spec = by_name.get(param.name)
            if spec is None:
                continue
            _, reason = check_value(spec, param.value)
            if reason:
                refused[param.name] = reason
                return SetParametersResult(successful=False, reason=f"parameter '{param.name}': {reason}")
        return SetParametersResult(successful=True)

    node.add_on_set_parameters_callback(on_set)
    values = {}
    for spec in specs:
        given = declare_given(node, spec.name, spec.default, lambda: refused.pop(spec.name, "refused"))
        value, _ = check_value(spec, given)  # it passed on_set: only converted (-p tick_period:=1 is 1.0)
        node.declare_parameter(spec.name, value, spec.descriptor(), ignore_override=True)
        values[spec.name] = node.get_parameter(spec.name).value
    return values


def declare_given(node: Node, name: str, default: Any, why_refused: Callable[[], str]) -> Any:
    """The value given for ``name`` (``-p``, ``--params-file`` or the node's
    ``parameter_overrides``; else ``default``), through rclpy's public API only.

    The parameter is declared dynamically typed, so a value of another type reaches the
    node's own on-set checks and their one clear line (rclpy would refuse it with a generic
    type error first), and then undeclared again: the caller declares it for good, typed and
    described, with the checked value and ``ignore_override=True``. An on-set refusal is
    raised as ParameterError with ``why_refused()``."""
    from rclpy.exceptions import InvalidParameterValueException

    try:
        given = node.declare_parameter(name, default, ParameterDescriptor(dynamic_typing=True)).value
    except InvalidParameterValueException:
        raise ParameterError(f"parameter '{name}': {why_refused()}") from None
    node.undeclare_parameter(name)
    return given


def _kind(default: Any) -> str:
    if isinstance(default, bool):
        return "a boolean"
    if isinstance(default, int):
        return "an integer"
    if isinstance(default, float):
        return "a number"
    if isinstance(default, str):
        return "a string"
    return "a list"


def _num(x: float) -> str:
    return str(int(x)) if float(x).is_integer() else str(x)
