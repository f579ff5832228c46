"""A run's inputs, loaded once and checked against each other before anything starts.

The robot a run uses is chosen here, by one rule for every command (``rob1a run``,
``rob1a.run(...)``, the grader, ``rob1a compare`` and ``rob1a map``):

1. the robot the scene names (``robot: p3dx``): a scene is made for its robot, and a
   ``--robot`` that names another is refused;
2. else ``--robot``;
3. else the robot the controller was written for (a scenario's ``robot:``);
4. else ``rob1a``.

A controller written for another robot than the chosen one is refused, and the robot must
start clear of the scene's walls.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from rob1a_bringup.run.controller import Controller, ControllerPlan
from rob1a_bringup.run.request import LabRunError
from rob1a_interfaces.errors import Rob1aError

if TYPE_CHECKING:
    from rob1a_interfaces.robot import RobotSpec
    from rob1a_sim import Scene

__all__ = ["DEFAULT_ROBOT", "CheckedInputs", "check_inputs", "choose_robot", "run_variables"]

DEFAULT_ROBOT = "rob1a"


@dataclass(frozen=True)
class CheckedInputs:
    """A run's scene, robot and controller plan, loaded once and checked against each other."""

    scene: Scene
    robot: RobotSpec
    plan: ControllerPlan

    @property
    def name(self) -> str:
        """The controller's name in the summary (the scenario's name, the program's file name, ...)."""
        return self.plan.name


def choose_robot(scene: Scene, option: str | None, written_for: str | Path | None = None, *,
                 what: str = "the controller") -> RobotSpec:
    """The run's robot by the rule of this module (``option``: ``--robot``; ``written_for``:
    the robot file ``what`` was written for); LabRunError when they disagree."""
    from rob1a_interfaces.robot import load_robot

    wanted = load_robot(written_for) if written_for is not None else None
    if scene.robot:
        robot = load_robot(scene.robot)
        if option and load_robot(option).name != robot.name:
            raise LabRunError(f"scene {scene.name!r} is made for robot {robot.name!r} and --robot asks for "
                              f"{load_robot(option).name!r}: drop --robot, or choose a scene for that robot")
        source = "the scene"
    elif option:
        robot, source = load_robot(option), "--robot"
    else:
        robot, source = (wanted, what) if wanted is not None else (load_robot(DEFAULT_ROBOT), "the default")
    if wanted is not None and wanted.name != robot.name:
        raise LabRunError(f"{what} is written for robot {wanted.name!r}, and this run's robot is {robot.name!r} "
                          f"(from {source}): choose one for {robot.name!r}")
    return robot


def check_inputs(scene: str, robot: str | None, controller: Controller) -> CheckedInputs:
    """Load the scene, the controller and the robot once, so a bad one is reported before
    anything starts: the robot (:func:`choose_robot`) must start clear of the scene's walls,
    and the controller is checked against it (a scenario's tasks are built: every sonar it
    names must exist)."""
    from rob1a_sim import check_start_clear, load_scene

    try:
        scene_obj = load_scene(scene)
        plan = controller.plan(scene_obj)
        what = f"scenario {plan.name!r} ({plan.source})" if controller.kind == "scenario" else plan.name
        robot_obj = choose_robot(scene_obj, robot, plan.robot, what=what)
        check_start_clear(scene_obj, robot_obj)
        controller.check_robot(plan, robot_obj)
    except Rob1aError as exc:
        raise LabRunError(str(exc)) from None
    return CheckedInputs(scene_obj, robot_obj, plan)


def run_variables(inputs: CheckedInputs, *, seed: int, mode: str = "fast", real_time_factor: float = 1.0,
                  max_sim_time: float = 600.0, markers: bool = True) -> dict[str, Any]:
    """The ``${...}`` values of a run description for checked inputs."""
    return {
        "scene": str(inputs.scene.file), "robot": str(inputs.robot.file), "scenario": inputs.plan.source,
        "seed": int(seed), "mode": mode, "real_time_factor": float(real_time_factor),
        "max_sim_time": float(max_sim_time), "sonars": list(inputs.robot.sonar_names), "markers": bool(markers),
    }
