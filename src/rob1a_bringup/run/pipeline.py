"""One path for every run: prepare -> execute -> summarize -> write the run folder.

``rob1a run`` in every form (a scenario, ``--program``, ``--lua``, ``--node``,
``--node-cmd``), ``rob1a.run(...)``, the grader's runs and the pytest plugin all go
through :func:`prepare_run` and :func:`execute_prepared` (and :func:`write_run_folder`
when the run keeps its folder); :func:`run` is the three in a row. The controller is
driven only through its protocol (:mod:`rob1a_bringup.run.controller`).

The run folder holds ``bag/`` (rosbag2, MCAP), ``run.log`` (what the robot did),
``trajectory.csv``, ``summary.json`` and ``plot.png`` (:mod:`rob1a_bringup.run.folder`).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from datetime import datetime
from pathlib import Path
from typing import Any, Callable, Mapping

from rob1a_bringup.run.controller import Attach, Summary
from rob1a_bringup.run.checks import RunCheckError, check_overrides, check_participants
from rob1a_bringup.run.description import RunDescription, load_run_description, parse_override
from rob1a_bringup.run.engine import RunOutcome, RunSettings, execute_run
from rob1a_bringup.run.folder import write_run_folder
from rob1a_bringup.run.inputs import CheckedInputs, check_inputs, run_variables
from rob1a_bringup.run.interrupts import StopRequests
from rob1a_bringup.run.output_folder import make_output_folder
from rob1a_bringup.run.request import LabRunError, RunRequest, wall_limit
from rob1a_bringup.run.results import summarize_run

__all__ = ["FinishedRun", "PreparedRun", "execute_prepared", "prepare_run", "run", "write_run_folder"]


@dataclass(frozen=True)
class PreparedRun:
    """A checked request, ready to start: its inputs, its nodes, its (created) run folder."""

    request: RunRequest
    inputs: CheckedInputs
    description: RunDescription
    out: Path
    metadata: dict[str, str]


@dataclass(frozen=True)
class FinishedRun:
    """A run that is over: how it ended, its summary and the files of its run folder."""

    prepared: PreparedRun
    outcome: RunOutcome
    summary: dict[str, Any]
    written: list[str]


def prepare_run(request: RunRequest) -> PreparedRun:
    """Load and check everything a run needs (controller, inputs, overrides, run
    description), then create its run folder; raises LabRunError before anything starts."""
    controller = request.controller
    overrides, own_params = controller.split_params(_parse_overrides(request.params))
    inputs = check_inputs(request.scene, request.robot, controller)
    plan = dataclasses.replace(inputs.plan, params=own_params)
    inputs = dataclasses.replace(inputs, plan=plan)
    variables = run_variables(inputs, seed=request.seed, mode=request.mode, real_time_factor=request.rtf,
                              max_sim_time=request.max_time)
    from rob1a_interfaces.config import ConfigError

    try:
        description = load_run_description(request.run_description or plan.run_description, variables, overrides)
        # The controller takes the place of the nodes it replaces (a learner's node: control).
        description = RunDescription(description.name, description.file,
                                     tuple(n for n in description.nodes if n.name not in plan.replaces))
        check_overrides(description, overrides)
        check_participants(description)
    except (ConfigError, RunCheckError) as exc:
        raise LabRunError(str(exc)) from None
    out = request.out if request.out is not None else Path("runs") / (
        f"{inputs.scene.name}-{plan.folder_stem}-seed{request.seed}-{datetime.now():%Y%m%d-%H%M%S}")
    make_output_folder(out, "run folder")
    metadata = {"scene": str(inputs.scene.file), "robot": inputs.robot.name, "scenario": plan.source or plan.name,
                "seed": str(request.seed), "layout": request.layout, "mode": request.mode, **plan.metadata}
    return PreparedRun(request, inputs, description, out, metadata)


def _parse_overrides(texts: tuple[str, ...]) -> dict[str, dict[str, object]]:
    overrides: dict[str, dict[str, object]] = {}
    for text in texts:
        try:
            node, param, value = parse_override(text)
        except ValueError as exc:
            raise LabRunError(str(exc)) from None
        overrides.setdefault(node, {})[param] = value
    return overrides


def execute_prepared(prepared: PreparedRun, stop: StopRequests | None = None, *,
                     status: Callable[[str], None] | None = None,
                     notice: Callable[[str], None] | None = None,
                     attach: Attach | None = None,
                     recording_taps: tuple[Any, ...] = ()) -> tuple[RunOutcome, Summary]:
    """Start the prepared run, watch it to its end (``stop`` notes Ctrl-C and SIGTERM; None:
    the run notes them itself) and summarize it. A node that refused its parameters is bad
    input: LabRunError. ``status`` gets the live status line, ``notice`` the lines for the
    person at the terminal, ``attach(context, executor)`` starts e.g. the live view,
    ``recording_taps`` see every message the recorder writes (rob1a_recording.recorder_tap)."""
    from rob1a_interfaces.ros.shm_cleanup import clean_stale_shm

    request = prepared.request
    runtime = request.controller.runtime(prepared.inputs.plan, realtime=request.realtime, rtf=request.rtf)
    clean_stale_shm()  # what killed runs left in /dev/shm (only files whose owner is gone)
    settings = RunSettings(description=prepared.description, out_dir=prepared.out, controller=runtime,
                           processes=request.processes, run_metadata=prepared.metadata, max_wall=request.max_wall,
                           realtime_max_wall=wall_limit(request.max_time, request.rtf, realtime=True),
                           status=status, notice=notice, record=request.record, verbose=request.verbose,
                           realtime=request.realtime, stop=stop, attach=attach, recording_taps=recording_taps)
    outcome = execute_run(settings)
    if outcome.exit_problem or (outcome.result == "crashed" and "exited with code 2" in outcome.reason):
        # A node refused its parameters: that is bad input too.
        raise LabRunError(outcome.exit_problem or outcome.reason)
    summary = summarize_run(outcome, prepared.inputs, seed=request.seed, mode=request.mode, layout=request.layout)
    runtime.summarize(summary, outcome.control_result)
    if not prepared.inputs.plan.judges_itself:   # a program, a script, a node: the scene's lab judges
        _judge_by_lab(prepared, outcome, summary)
    _add_map_files(prepared, outcome, summary)
    return outcome, summary


def _judge_by_lab(prepared: PreparedRun, outcome: RunOutcome, summary: dict[str, Any]) -> None:
    """On a scene made for a P3-DX lab, the lab's rules give the result (run.lab_rules)."""
    from rob1a_bringup.run.folder import recorded_run
    from rob1a_bringup.run.lab_rules import judge_lab_run
    from rob1a_recording import BagError

    scene = prepared.inputs.scene
    if scene.lab is None:
        return
    trajectory: list[tuple[float, float, float]] = []
    if outcome.bag is not None and outcome.bag.exists():
        try:
            trajectory = [(p.t, p.x, p.y) for p in recorded_run(outcome.bag).truth]
        except BagError:
            pass
    verdict = judge_lab_run(scene, summary["result"], summary["reason"], collisions=summary["collisions"],
                            trajectory=trajectory)
    if verdict is not None:
        summary["lab"] = {"lab": scene.lab, "ended": summary["result"], "ended_reason": summary["reason"]}
        summary["result"], summary["reason"] = verdict.result, verdict.reason


def _add_map_files(prepared: PreparedRun, outcome: RunOutcome, summary: dict[str, Any]) -> None:
    """A run with a mapper (run description ``mapping``): grid.png, hits.csv, hits.png in the
    run folder, the map's score in the summary (rob1a_bringup.run.map_files)."""
    from rob1a_bringup.run.map_files import write_map_files

    mapped = write_map_files(prepared.out, outcome.bag, prepared.inputs.scene, prepared.inputs.robot)
    if mapped is not None:
        summary["map"] = mapped


def run(request: RunRequest, *, status: Callable[[str], None] | None = None,
        notice: Callable[[str], None] | None = None,
        attach: Attach | None = None, recording_taps: tuple[Any, ...] = ()) -> FinishedRun:
    """Prepare, execute and write one run. From the start on, Ctrl-C and SIGTERM only ask
    the run to stop: the run folder is written in full whatever comes, and a second signal
    changes nothing. Bad input raises LabRunError."""
    prepared = prepare_run(request)
    with StopRequests() as stop:
        outcome, summary = execute_prepared(prepared, stop, status=status, notice=notice, attach=attach,
                                            recording_taps=recording_taps)
        written = write_run_folder(prepared.out, outcome, summary)
    return FinishedRun(prepared, outcome, summary, written)


def controller_files(summary: Mapping[str, Any]) -> str:
    """The controller's own files in a run folder, for the line naming the folder's contents."""
    if "program" in summary:
        return "program.log, "
    node = summary.get("node") or {}
    return f"{node['log']}, " if node.get("log") else ""
