"""The controller a run's options name: one function for ``rob1a run`` and ``rob1a.run()``.

Each edge first refuses two controllers in its own words (an option list, keyword
arguments); this builds the one that is left, checked: a program must be a ``.py`` file,
a script a ``.lua`` file, a node spec well formed. None given: the scenario ``square``.
"""

from __future__ import annotations

from pathlib import Path

from rob1a_bringup.controllers.lua import LuaController
from rob1a_bringup.controllers.node import NodeController
from rob1a_bringup.controllers.node_spec import parse_node_cmd, parse_node_spec
from rob1a_bringup.controllers.program import ProgramController
from rob1a_bringup.controllers.scenario import ScenarioController
from rob1a_bringup.run.controller import Controller

__all__ = ["choose_controller"]


def choose_controller(*, scenario: str | None = None, program: str | Path | None = None,
                      lua: str | Path | None = None, node: str | None = None, node_cmd: str | None = None,
                      verbose: bool = False) -> Controller:
    """The controller of the one value given (a program before a script before a node)."""
    if program is not None:
        return ProgramController.from_text(program)
    if lua is not None:
        return LuaController.from_text(lua)
    if node is not None or node_cmd is not None:
        return NodeController(node=parse_node_spec(node) if node is not None else None,
                              command=parse_node_cmd(node_cmd) if node_cmd is not None else None, verbose=verbose)
    return ScenarioController(str(scenario)) if scenario is not None else ScenarioController()
