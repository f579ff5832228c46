"""Run descriptions (config/runs/*.yaml): which nodes a run starts, with which parameters.

The role of a launch file. Pure Python: the runner turns a :class:`RunDescription` into
nodes, in one process or one process each.
"""

from __future__ import annotations

import importlib
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

import yaml

from rob1a_interfaces.config import ConfigError, Fields, load_yaml_mapping, parse_yaml, resolve_config

__all__ = ["NodeDescription", "RunDescription", "load_run_description", "parse_override", "with_run_identity"]

_VARIABLE = re.compile(r"\$\{([A-Za-z_][A-Za-z0-9_]*)\}")


@dataclass(frozen=True)
class NodeDescription:
    """One node of a run: its name, where its class lives and its parameters."""

    name: str
    entry: str
    parameters: Mapping[str, Any] = field(default_factory=dict)

    @property
    def module(self) -> str:
        return self.entry.split(":", 1)[0]

    @property
    def class_name(self) -> str:
        return self.entry.split(":", 1)[1]

    def load_class(self) -> type:
        """Import the node class named by ``entry``."""
        module = importlib.import_module(self.module)
        return getattr(module, self.class_name)


@dataclass(frozen=True)
class RunDescription:
    """A run's nodes, in start order."""

    name: str
    file: str
    nodes: tuple[NodeDescription, ...]

    def node(self, name: str) -> NodeDescription:
        for node in self.nodes:
            if node.name == name:
                return node
        raise KeyError(name)


def load_run_description(name_or_path: str | Path, variables: Mapping[str, Any],
                         overrides: Mapping[str, Mapping[str, Any]] | None = None) -> RunDescription:
    """Load a run description, substitute ``${variables}`` and apply ``node.param`` overrides."""
    path = resolve_config("runs", name_or_path)
    top = Fields(load_yaml_mapping(path, "run description"), path)
    name = top.text("name")
    nodes = []
    seen = set()
    for i, item in enumerate(top.items("nodes")):
        n = Fields(item, path, f"nodes[{i}]")
        node_name = n.text("name")
        if node_name in seen:
            raise n.error("name", f"duplicate node name {node_name!r}")
        seen.add(node_name)
        entry = n.text("entry")
        if not re.fullmatch(r"[A-Za-z_][\w.]*:[A-Za-z_]\w*", entry):
            raise n.error("entry", f"must be 'package.module:ClassName', got {entry!r}")
        raw_params = n.raw("parameters", {})
        if not isinstance(raw_params, dict):
            raise n.error("parameters", f"must be a mapping, got {raw_params!r}")
        params = {}
        for key, value in raw_params.items():
            params[str(key)] = _substitute(value, variables, path, f"nodes[{i}].parameters.{key}")
        n.finish()
        nodes.append(NodeDescription(name=node_name, entry=entry, parameters=params))
    top.finish()
    for node_name, values in (overrides or {}).items():
        if node_name not in seen:
            raise ConfigError("", "", f"override for unknown node {node_name!r} (nodes of run {name!r}: "
                              f"{', '.join(n.name for n in nodes)})")
        nodes = [NodeDescription(n.name, n.entry, {**n.parameters, **values}) if n.name == node_name else n
                 for n in nodes]
    return RunDescription(name=name, file=str(path), nodes=tuple(nodes))


def parse_override(text: str) -> tuple[str, str, Any]:
    """``node.param=value`` (value in YAML syntax) -> (node, param, value)."""
    match = re.fullmatch(r"([A-Za-z_]\w*)\.([A-Za-z_][\w.]*)=(.*)", text, re.DOTALL)
    if not match:
        raise ValueError(f"override must look like node.parameter=value, got {text!r}")
    node, param, raw = match.groups()
    try:
        value = parse_yaml(raw) if raw.strip() else ""
    except yaml.YAMLError:
        raise ValueError(f"override {text!r}: value is not valid YAML") from None
    if isinstance(value, dict) or value is None:
        raise ValueError(f"override {text!r}: value must be a number, string, boolean or list")
    return node, param, value


def _substitute(value: Any, variables: Mapping[str, Any], file: Path, key: str) -> Any:
    if isinstance(value, list):
        return [_substitute(v, variables, file, f"{key}[{j}]") for j, v in enumerate(value)]
    if not isinstance(value, str):
        return value
    whole = _VARIABLE.fullmatch(value)
    if whole:
        return _lookup(whole.group(1), variables, file, key)
    return _VARIABLE.sub(lambda m: str(_lookup(m.group(1), variables, file, key)), value)


def _lookup(name: str, variables: Mapping[str, Any], file: Path, key: str) -> Any:
    if name not in variables:
        raise ConfigError(file, key, f"unknown variable ${{{name}}} (known: {', '.join(sorted(variables))})")
    return variables[name]


def with_run_identity(description: RunDescription, run_id: str, recorder: str | None) -> RunDescription:
    """The description with the run's identity given to every node that takes a ``run_id``
    (so its nodes hear this run only) and, with a recorder, its name added to the start
    participants of the sim node(s): the first tick waits for its ack, the others do not."""
    nodes = []
    for node in description.nodes:
        params = dict(node.parameters)
        if "run_id" in _parameter_names(node) and not params.get("run_id"):
            params["run_id"] = run_id
        if recorder and params.get("lockstep") and "lockstep_participants" in params:
            start = [n for n in params.get("lockstep_start_participants", []) if n]
            params["lockstep_start_participants"] = [*start, recorder]
        nodes.append(NodeDescription(node.name, node.entry, params))
    return RunDescription(description.name, description.file, tuple(nodes))


def _parameter_names(node) -> set[str]:
    """The names of the parameters a node class declares (its module's PARAMETERS)."""
    specs = getattr(importlib.import_module(node.module), "PARAMETERS", ())
    return {spec.name for spec in specs}
