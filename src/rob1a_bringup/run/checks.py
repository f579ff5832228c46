"""Checks of a run description before any node starts: every ``-p`` override names a
parameter its node has, no value that ROS cannot carry, and every lockstep participant a
node acknowledges as is one the sim waits for (or the run would hang at t = 0).

A node class lists its parameters in its module, as a ``PARAMETERS`` tuple of
:class:`~rob1a_interfaces.ros.params.ParamSpec` or a ``DEFAULTS`` mapping; a node whose
module has neither is not checked.
"""

from __future__ import annotations

import importlib
from typing import Any, Mapping

from rob1a_bringup.run.description import NodeDescription, RunDescription
from rob1a_interfaces.errors import Rob1aError

__all__ = ["RunCheckError", "check_overrides", "check_participants", "node_parameters"]

ALWAYS_DECLARED = ("use_sim_time",)
"""Parameters rclpy declares on every node."""


class RunCheckError(Rob1aError):
    """A run whose nodes, as described and overridden, cannot run together."""


def node_parameters(node: NodeDescription) -> dict[str, Any] | None:
    """A node's parameters and their defaults, from its module; None when it lists none."""
    module = importlib.import_module(node.module)
    specs = getattr(module, "PARAMETERS", None)
    if specs is not None:
        return {spec.name: spec.default for spec in specs}
    defaults = getattr(module, "DEFAULTS", None)
    if isinstance(defaults, Mapping):
        return dict(defaults)
    return None


def check_overrides(description: RunDescription, overrides: Mapping[str, Mapping[str, Any]]) -> None:
    """Every override names a parameter of its node and has a value a ROS parameter can hold."""
    for node_name, values in overrides.items():
        node = description.node(node_name)
        known = node_parameters(node)
        for param, value in values.items():
            if known is not None and param not in known and param not in ALWAYS_DECLARED:
                names = ", ".join(sorted([*known, *ALWAYS_DECLARED]))
                raise RunCheckError(f"-p {node_name}.{param}: node {node_name!r} has no parameter {param!r} "
                                    f"(its parameters: {names})")
            if isinstance(value, list) and not value:
                default = None if known is None else known.get(param)
                what = _list_kind(default)
                raise RunCheckError(f"-p {node_name}.{param}=[]: expects a non-empty list of {what}, "
                                    f"e.g. {_example(default)} (a ROS parameter cannot be an empty list)")


def check_participants(description: RunDescription) -> None:
    """Every node that acknowledges lockstep ticks under a ``participant`` name is one the
    sim waits for, and a lockstep sim waits for at least one participant."""
    sims = [n for n in description.nodes if n.parameters.get("lockstep") and "lockstep_participants" in n.parameters]
    if not sims:
        return
    expected: set[str] = set()
    for sim in sims:
        names = sim.parameters.get("lockstep_participants")
        if not isinstance(names, list) or not names or not all(isinstance(n, str) and n for n in names):
            raise RunCheckError(f"{sim.name}.lockstep_participants: expects a non-empty list of participant "
                                f"names, e.g. [control], got {names!r}")
        expected.update(names)
    for node in description.nodes:
        if node in sims:
            continue
        known = node_parameters(node)
        if known is None or "participant" not in known:
            continue
        name = node.parameters.get("participant", known["participant"])
        if name not in expected:
            sim_names = ", ".join(sorted(expected))
            raise RunCheckError(f"{node.name}.participant {name!r} is not a lockstep participant the sim waits for "
                                f"({sims[0].name}.lockstep_participants: [{sim_names}]): the run would never "
                                f"start")


def _list_kind(default: Any) -> str:
    if isinstance(default, (list, tuple)) and default and isinstance(default[0], str):
        return "names"
    if isinstance(default, (list, tuple)) and default and isinstance(default[0], (int, float)):
        return "numbers"
    return "values"


def _example(default: Any) -> str:
    if isinstance(default, (list, tuple)) and default and all(str(v) for v in default):
        return "[" + ", ".join(str(v) for v in default) + "]"
    return "[a, b]"
