"""Every input that a run of the batch would refuse, refused before any run starts."""

from __future__ import annotations

from typing import TYPE_CHECKING, Sequence

from rob1a_bringup.grade.errors import GradeError
from rob1a_bringup.grade.jobs import TrackJob
from rob1a_bringup.grade.maze import maze_exit
from rob1a_bringup.grade.submissions import NodeSubmission, ProgramSubmission

if TYPE_CHECKING:
    from rob1a_bringup.run.description import RunDescription

__all__ = ["check_grade_inputs"]


def check_grade_inputs(challenge: str, jobs: Sequence[TrackJob], submissions: Sequence[ProgramSubmission], *,
                       entry: str, scenario: str, run: str) -> None:
    """Each track is a maze for the ``maze`` challenge, and goes with the scenario (or a
    program: the first runnable submission's ``entry``); the run description loads, and
    runs a program exactly when programs are graded (a node's: none)."""
    from rob1a_bringup.controllers.program import ProgramController, ProgramError, check_program
    from rob1a_bringup.controllers.scenario import ScenarioController
    from rob1a_bringup.run.checks import RunCheckError, check_participants
    from rob1a_bringup.run.description import load_run_description
    from rob1a_bringup.run.inputs import check_inputs, run_variables
    from rob1a_bringup.run.request import LabRunError
    from rob1a_interfaces.config import ConfigError

    if challenge == "maze":
        for job in jobs:
            maze_exit(job.scene)  # every track must be a maze
    program = None
    nodes = bool(submissions) and isinstance(submissions[0], NodeSubmission)
    if submissions:
        first = next(s for s in submissions if not s.missing())
        try:
            # a node's folder stands in the scenario's place only to check each scene with the robot
            program = first.folder if nodes else check_program(str(first.folder / entry))
        except ProgramError as exc:
            raise GradeError(str(exc)) from None
    try:
        scenes = dict.fromkeys(str(job.scene) for job in jobs)  # each track once, in order
        controller = ProgramController(program) if program else ScenarioController(scenario)
        inputs = [check_inputs(scene, None, controller) for scene in scenes]
        description = load_run_description(run, run_variables(inputs[0], seed=jobs[0].seed))
        if not nodes:  # a node run leaves the control node out (ControllerPlan.replaces)
            check_participants(description)
    except (LabRunError, ConfigError, RunCheckError) as exc:
        raise GradeError(str(exc)) from None
    _check_bridge(description, run, programs=bool(submissions) and not nodes, nodes=nodes)


def _check_bridge(description: RunDescription, run: str, *, programs: bool, nodes: bool) -> None:
    """A program bridge in the run description exactly when programs are graded."""
    bridge = _has_program_bridge(description)
    if nodes and bridge:
        raise GradeError(f"--run {run}: run description {description.name!r} runs a student's program: "
                         "give --programs FOLDER for programs, or --run node for the nodes")
    if nodes:
        return
    if programs and not bridge:
        raise GradeError(f"--run {run}: run description {description.name!r} ({description.file}) has no program "
                         "bridge (rob1a_vrep.node:ProgramBridge) to run the programs: use --run program")
    if not programs and bridge:
        raise GradeError(f"--run {run}: run description {description.name!r} runs a student's program: "
                         "give --programs FOLDER, or another --run for a scenario")


def _has_program_bridge(description: RunDescription) -> bool:
    from rob1a_vrep.node import ProgramBridge

    return any(issubclass(node.load_class(), ProgramBridge) for node in description.nodes)
