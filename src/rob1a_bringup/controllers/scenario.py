"""A scenario as the run's controller: a task list run by rob1a's own control node.

The scenario file is loaded and its tasks built against the run's robot before anything
starts (so a bad field or a sonar the robot lacks is refused in one line); the control node
of the run description runs it, so while the run goes there is nothing more to drive
(:class:`~rob1a_bringup.run.controller.PassiveRuntime`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, cast

from rob1a_bringup.run.controller import ControllerPlan, Overrides, PassiveRuntime

if TYPE_CHECKING:
    from rob1a_control import Scenario
    from rob1a_interfaces.robot import RobotSpec
    from rob1a_sim import Scene

__all__ = ["DEFAULT_SCENARIO", "ScenarioController"]

DEFAULT_SCENARIO = "square"
"""The scenario of a run that names no controller."""


@dataclass(frozen=True)
class ScenarioController:
    """``--scenario NAME|FILE``: a scenario under config/scenarios, or a file."""

    scenario: str = DEFAULT_SCENARIO

    kind = "scenario"
    in_processes = True
    layout = None

    def split_params(self, overrides: Overrides) -> tuple[dict[str, dict[str, object]], dict[str, object]]:
        return {name: dict(values) for name, values in overrides.items()}, {}

    def plan(self, scene: Scene) -> ControllerPlan:
        from rob1a_control import load_scenario
        from rob1a_interfaces.config import resolve_config

        path = resolve_config("scenarios", self.scenario)
        scenario = load_scenario(path)
        return ControllerPlan(name=scenario.name, source=str(path), run_description=scenario.run or "lab",
                              folder_stem=scenario.name, robot=scenario.robot_path(),
                              max_collisions=scenario.max_collisions, loaded=scenario,
                              judges_itself=True)

    def check_robot(self, plan: ControllerPlan, robot: RobotSpec) -> None:
        """Every task is built against the robot: each sonar it names must exist."""
        from rob1a_control import build_tasks

        build_tasks(cast("Scenario", plan.loaded), robot)

    def runtime(self, plan: ControllerPlan, *, realtime: bool, rtf: float) -> PassiveRuntime:
        return PassiveRuntime()
