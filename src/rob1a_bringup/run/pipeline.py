"""``rob1a run``: check the inputs, run the lab, leave a run folder, print the summary.

The run folder holds ``bag/`` (rosbag2, MCAP), ``run.log`` (what the robot did, in the
spirit of the lab's log file), ``trajectory.csv``, ``summary.json`` and ``plot.png``; the
CSV, the plot and the distance figures are rebuilt from the bag, the same way
``rob1a plot`` and ``rob1a bag info`` do on any recorded bag.
"""

from __future__ import annotations

import json
import math
import sys
from dataclasses import dataclass
from datetime import datetime
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable, Protocol

from rob1a_bringup.run.interrupts import StopRequests
from rob1a_bringup.run.output_folder import make_output_folder
from rob1a_bringup.run.checks import RunCheckError, check_overrides, check_participants
from rob1a_bringup.run.description import RunDescription, load_run_description, parse_override
from rob1a_bringup.run.request import LabRunError, RunRequest
from rob1a_bringup.run.engine import RunOutcome, RunSettings, execute_run
from rob1a_interfaces.errors import Rob1aError

if TYPE_CHECKING:
    from rob1a_control import Scenario
    from rob1a_interfaces.robot import RobotSpec
    from rob1a_sim import Scene

EXIT_INTERRUPTED = 130
"""Exit code of a run stopped by Ctrl-C or SIGTERM (128 + SIGINT, as shells report it)."""
EXIT_VOID = 3
"""Exit code of a run made void by foreign ROS traffic in its domain."""

__all__ = ["EXIT_INTERRUPTED", "EXIT_VOID", "CheckedInputs", "LabRunError", "PreparedRun", "ProgramInPlace",
           "check_inputs", "exit_code", "execute_lab_run", "format_summary", "prepare_run", "print_run_end",
           "run_lab", "run_variables", "summarize_run", "write_run_folder"]


class ControllerStandIn(Protocol):
    """What stands where a scenario would be (a program, a learner's node): the summary's
    name for it and its collision limit (None: no limit)."""

    @property
    def name(self) -> str: ...

    @property
    def max_collisions(self) -> int | None: ...


@dataclass(frozen=True)
class ProgramInPlace:
    """A run's program where a scenario would be (its name in the summary, no collision limit)."""

    path: Path
    max_collisions: int | None = None

    @property
    def name(self) -> str:
        return self.path.name


@dataclass(frozen=True)
class CheckedInputs:
    """A run's scene, robot and controller, loaded once and checked against each other.

    ``scenario`` is the loaded scenario, or the program in its place; ``scenario_path``
    the file it came from."""

    scene: Scene
    robot: RobotSpec
    scenario: Scenario | ControllerStandIn
    scenario_path: Path


def check_inputs(scene: str, robot: str | None, scenario: str | None, program: Path | None = None) -> CheckedInputs:
    """Load scene, robot and scenario once, so a bad one is reported before anything starts:
    the robot (``robot``, else the scene's, else the scenario's, else rob1a) must start clear
    of the scene's walls, a scenario written for another robot is refused, and the
    scenario's tasks are built against the robot (so every sonar it names must exist).
    With a ``program`` (the controller) there is no scenario: the program stands in its place."""
    from rob1a_control import build_tasks, load_scenario
    from rob1a_interfaces.config import resolve_config
    from rob1a_interfaces.robot import load_robot
    from rob1a_sim import check_start_clear, load_scene

    try:
        scene_obj = load_scene(scene)
        if program is not None:
            robot_obj = load_robot(robot or scene_obj.robot or "rob1a")
            check_start_clear(scene_obj, robot_obj)
            return CheckedInputs(scene_obj, robot_obj, ProgramInPlace(program), program)
        assert scenario is not None
        scenario_path = resolve_config("scenarios", scenario)
        scenario_obj = load_scenario(scenario_path)
        scenario_robot_path = scenario_obj.robot_path()
        scenario_robot = load_robot(scenario_robot_path) if scenario_robot_path is not None else None
        robot_obj = load_robot(robot or scene_obj.robot or (scenario_robot.file if scenario_robot else "rob1a"))
        if scenario_robot is not None and scenario_robot.name != robot_obj.name:
            raise LabRunError(f"scenario {scenario_obj.name!r} ({scenario_path}) is written for robot "
                              f"{scenario_robot.name!r}, and this run's robot is {robot_obj.name!r} (from "
                              f"{'--robot' if robot else 'the scene'}): choose a scenario for {robot_obj.name!r}")
        check_start_clear(scene_obj, robot_obj)
        build_tasks(scenario_obj, robot_obj)
    except Rob1aError as exc:
        raise LabRunError(str(exc)) from None
    return CheckedInputs(scene_obj, robot_obj, scenario_obj, scenario_path)


def run_variables(inputs: CheckedInputs, *, seed: int, mode: str = "fast", real_time_factor: float = 1.0,
                  max_sim_time: float = 600.0) -> dict[str, Any]:
    """The ``${...}`` values of a run description for checked inputs (see check_inputs)."""
    return {
        "scene": str(inputs.scene.file), "robot": str(inputs.robot.file),
        "scenario": str(inputs.scenario_path), "seed": int(seed), "mode": mode,
        "real_time_factor": float(real_time_factor), "max_sim_time": float(max_sim_time),
        "sonars": list(inputs.robot.sonar_names),
    }


@dataclass(frozen=True)
class PreparedRun:
    """A checked request, ready to start: its inputs, its nodes, its (created) run folder."""

    request: RunRequest
    inputs: CheckedInputs
    description: RunDescription
    out: Path
    metadata: dict[str, str]


def prepare_run(request: RunRequest) -> PreparedRun:
    """Load and check everything a run needs (inputs, overrides, run description), then
    create its run folder; raises LabRunError before anything starts."""
    inputs = check_inputs(request.scene, request.robot, request.scenario, request.program)
    overrides: dict[str, dict[str, Any]] = {}
    for text in request.params:
        try:
            node, param, value = parse_override(text)
        except ValueError as exc:
            raise LabRunError(str(exc)) from None
        overrides.setdefault(node, {})[param] = value
    variables = run_variables(inputs, seed=request.seed, mode=request.mode, real_time_factor=request.rtf,
                              max_sim_time=request.max_time)
    from rob1a_interfaces.config import ConfigError

    try:
        description = load_run_description(request.run_description or ("program" if request.program else getattr(
            inputs.scenario, "run", None) or "lab"), variables, overrides)   # a scenario may name its run
    except ConfigError as exc:
        raise LabRunError(str(exc)) from None
    try:
        check_overrides(description, overrides)
        check_participants(description)
    except RunCheckError as exc:
        raise LabRunError(str(exc)) from None
    out = request.out if request.out is not None else Path("runs") / (
        f"{inputs.scene.name}-{inputs.scenario.name}-seed{request.seed}-{datetime.now():%Y%m%d-%H%M%S}")
    make_output_folder(out, "run folder")
    metadata = {"scene": str(inputs.scene.file), "robot": inputs.robot.name,
                "scenario": str(inputs.scenario_path), "seed": str(request.seed),
                "layout": request.layout, "mode": request.mode}
    return PreparedRun(request, inputs, description, out, metadata)


def execute_lab_run(prepared: PreparedRun, stop: StopRequests, *, status: Callable[[str], None] | None = None,
                    attach: Callable[[Any, Any], Callable[[], None]] | None = None) -> RunOutcome:
    """Start the prepared run and watch it to its end (``stop`` notes Ctrl-C and SIGTERM).
    A node that refused its parameters, or a live view that could not start, is bad input:
    LabRunError."""
    from rob1a_interfaces.ros.shm_cleanup import clean_stale_shm

    request = prepared.request
    clean_stale_shm()  # what killed runs left in /dev/shm (only files whose owner is gone)
    settings = RunSettings(description=prepared.description, out_dir=prepared.out, processes=request.processes,
                           run_metadata=prepared.metadata, max_wall=request.max_wall, status=status,
                           record=request.record, verbose=request.verbose, realtime=request.realtime, stop=stop,
                           attach=attach, program=request.program)
    from rob1a_bringup.view import ViewError

    try:
        outcome = execute_run(settings)
    except ViewError as exc:  # the live view could not start (port in use)
        raise LabRunError(str(exc)) from None
    if status:
        sys.stderr.write("\r" + " " * 100 + "\r")
    if outcome.exit_problem or (outcome.result == "crashed" and "exited with code 2" in outcome.reason):
        # A node refused its parameters: that is bad input too.
        raise LabRunError(outcome.reason)
    return outcome


def exit_code(outcome: RunOutcome, summary: dict[str, Any]) -> int:
    """``rob1a run``'s exit code: 0 succeeded (or a program finished), 1 failed, 3 void, 130 interrupted."""
    if outcome.result == "interrupted":
        return EXIT_INTERRUPTED
    if outcome.result == "void":
        return EXIT_VOID
    return 0 if summary["result"] in ("succeeded", "finished") else 1


def print_run_end(prepared: PreparedRun, outcome: RunOutcome, summary: dict[str, Any], written: list[str]) -> int:
    """What ``rob1a run`` prints at the end (the summary table and the run folder, or the
    interruption); returns the exit code."""
    out = prepared.out
    if outcome.result == "interrupted":
        print(f"interrupted at t = {outcome.sim_time:.1f} s, bag closed; run folder {out} ({', '.join(written)})",
              file=sys.stderr)
        return exit_code(outcome, summary)
    from rob1a_bringup.run.map_files import map_line

    print(format_summary(summary) + (f"\n{map_line(summary['map'])}" if summary.get("map") else ""))
    print(f"run folder: {out}  (bag/, run.log, trajectory.csv, summary.json, "
          f"{'program.log, ' if prepared.request.program else ''}plot: {out / 'plot.png'})")
    if outcome.result == "void":
        print(f"rob1a run: error: {outcome.reason}", file=sys.stderr)
    return exit_code(outcome, summary)


def run_lab(request: RunRequest) -> int:
    """The ``rob1a run`` command; returns the exit code (0 = scenario succeeded)."""
    prepared = prepare_run(request)
    status = None if request.quiet or not sys.stderr.isatty() else _status_printer()
    with StopRequests() as stop:
        # From here on Ctrl-C and SIGTERM only ask the run to stop: the run folder is
        # written in full whatever comes, and a second signal changes nothing.
        outcome = execute_lab_run(prepared, stop, status=status,
                                  attach=_live_view(request) if request.view else None)
        summary = summarize_run(outcome, prepared.inputs, seed=request.seed, mode=request.mode,
                                layout=request.layout)
        add_map_files(prepared, outcome, summary)
        written = write_run_folder(prepared.out, outcome, summary)
        return print_run_end(prepared, outcome, summary, written)


def add_map_files(prepared: PreparedRun, outcome: RunOutcome, summary: dict[str, Any]) -> None:
    """A run with a mapper (run description ``mapping``): grid.png, hits.csv, hits.png in the
    run folder, the map's score in the summary (rob1a_bringup.run.map_files)."""
    from rob1a_bringup.run.map_files import write_map_files

    mapped = write_map_files(prepared.out, outcome.bag, prepared.inputs.scene, prepared.inputs.robot)
    if mapped is not None:
        summary["map"] = mapped


def _live_view(request: RunRequest):
    """``--view``: the live web view next to the run (rob1a_bringup.view, docs/view.md)."""
    def attach(context, executor):
        from rob1a_bringup.view import start_live_view

        url, stop = start_live_view(context, executor, request.view_host, request.view_port)
        print(f"live view: {url}", flush=True)
        return stop
    return attach


def _status_printer():
    def show(line: str) -> None:
        sys.stderr.write("\r" + line[:110])
        sys.stderr.flush()
    return show


def summarize_run(outcome: RunOutcome, inputs: CheckedInputs, *, seed: int, mode: str,
                  layout: str) -> dict[str, Any]:
    """Everything the summary table and summary.json show (``layout``: where the nodes ran,
    e.g. ``one process``)."""
    from rob1a_control import TaskResult, judge_collisions
    from rob1a_recording import summarize_run as summarize_recorded

    bag: dict[str, Any] = {}
    if outcome.bag is not None and outcome.bag.exists():
        try:
            bag = summarize_recorded(recorded_run(outcome.bag))
        except Exception as exc:  # the run's own figures still stand
            bag = {"error": f"bag could not be summarised: {exc}"}
    control = outcome.control_result or {}
    scene = inputs.scene
    sim_time = float(control.get("sim_time_s", outcome.sim_time)) if control else outcome.sim_time
    distance = bag.get("distance_m")
    end = bag.get("end")
    nav_error = None
    nav_error_kind = ""
    if scene.waypoints and end:
        finish = scene.waypoints[-1]
        nav_error = math.hypot(end["x"] - finish.x, end["y"] - finish.y)
        nav_error_kind = "distance from the end position to the finish waypoint"
    else:
        errors = [t.get("metrics", {}).get("mean_abs_error_m") for t in control.get("tasks", [])]
        errors = [e for e in errors if e is not None]
        if errors:
            nav_error = sum(errors) / len(errors)
            nav_error_kind = "mean |set point - wall distance| while wall following"
    loop = control.get("loop", {})
    marks = outcome.marks
    result, reason = outcome.result, outcome.reason
    if result == "succeeded" and not control:
        result = "failed"
    if result == "void":
        marks = {}  # what it saw may be another run's: no marks at all
    collisions = int(outcome.status.get("collisions", bag.get("collisions", 0)) or 0)
    if result in ("succeeded", "failed"):
        # Collisions are part of the result: over the scenario's limit a run fails.
        judged = judge_collisions(TaskResult(result), reason, collisions, inputs.scenario.max_collisions)
        result, reason = judged.result.value, judged.reason
    summary = {
        "result": result,
        "reason": reason,
        "scene": scene.name,
        "robot": inputs.robot.name,
        "scenario": inputs.scenario.name,
        "seed": seed,
        "layout": layout,
        "mode": mode,
        "sim_time_s": round(sim_time, 3),
        "run_sim_time_s": round(outcome.sim_time, 3),
        "wall_time_s": round(outcome.wall_time, 3),
        "real_time_factor": (round(outcome.running_real_time_factor, 2)
                             if outcome.running_real_time_factor else None),
        "real_time_factor_with_startup": (round(outcome.sim_time / outcome.wall_time, 2)
                                          if outcome.wall_time > 0 else None),
        "distance_m": None if distance is None else round(distance, 3),
        "average_speed_m_s": (round(distance / sim_time, 4) if distance is not None and sim_time > 0 else None),
        "navigation_error_m": None if nav_error is None else round(nav_error, 4),
        "navigation_error_is": nav_error_kind,
        "collisions": collisions,
        "control_overruns": loop.get("overruns"),
        "control_loop": loop,
        "battery": _float(outcome.status.get("battery")),
        "compass_bias_deg": _float(outcome.status.get("compass_bias_deg")),
        "marks": {k: float(v) for k, v in marks.items() if k.startswith("wp")} if marks else {},
        "marks_total": _float(marks.get("total")) if marks else None,
        "score": _float(marks.get("score")) if marks else None,
        "points": _float(marks.get("points")) if marks else None,
        "marks_final": outcome.marks_final,
        "tasks": control.get("tasks", []),
        "bag": bag,
    }
    if outcome.program is not None:
        summary["program"] = outcome.program
    return summary


def _float(text: Any) -> float | None:
    try:
        return float(text)
    except (TypeError, ValueError):
        return None


def format_summary(s: dict[str, Any]) -> str:
    """The summary table printed at the end of a run."""
    def fmt(value, unit="", digits=2):
        if value is None:
            return "n/a"
        return f"{value:.{digits}f}{unit}" if isinstance(value, float) else f"{value}{unit}"

    rows = [
        ("result", s["result"] + (f" ({s['reason']})" if s["reason"] else "")),
        ("run", f"{s['scenario']} on {s['scene']}, {s['robot']}, seed {s['seed']}, {s['layout']}, {s['mode']}"),
        ("sim time", fmt(s["sim_time_s"], " s")),
        ("wall time", fmt(s["wall_time_s"], " s")),
        ("real-time factor", f"{fmt(s['real_time_factor'], 'x', 1)} running "
         f"({fmt(s['real_time_factor_with_startup'], 'x', 1)} with start-up and shutdown)"),
        ("distance", fmt(s["distance_m"], " m", 3)),
        ("average speed", fmt(s["average_speed_m_s"], " m/s", 3)),
        ("navigation error", fmt(s["navigation_error_m"], " m", 3)
         + (f"  ({s['navigation_error_is']})" if s["navigation_error_is"] else "")),
        ("collisions", fmt(s["collisions"])),
        ("control overruns", fmt(s["control_overruns"])),
    ]
    loop = s.get("control_loop") or {}
    if s.get("mode") == "realtime" and loop.get("period_error_p99_s") is not None:
        # The timed loop's regularity on the wall clock: what realtime mode is about.
        rows.append(("control period error", f"p50 {loop['period_error_p50_s'] * 1000:.2f} ms, "
                     f"p99 {loop['period_error_p99_s'] * 1000:.2f} ms, "
                     f"max {loop['period_error_max_s'] * 1000:.2f} ms"))
    rows += [
        ("battery / compass bias", f"{fmt(s['battery'], '', 3)} / {fmt(s['compass_bias_deg'], ' deg', 2)}"),
    ]
    if s["marks"]:
        per = "  ".join(f"{k} {v:.2f}" for k, v in s["marks"].items())
        rows.append(("marks", f"{s['score']:.2f} / {s['points']:g}   ({per})"))
    width = max(len(k) for k, _ in rows)
    lines = ["", "Run summary", "-" * 60]
    lines += [f"{k:<{width}}  {v}" for k, v in rows]
    if s["tasks"]:
        lines.append("-" * 60)
        for i, t in enumerate(s["tasks"]):
            lines.append(f"task {i:<2} {t.get('name', t.get('kind', '?')):<20} {t.get('result', '?'):<10} "
                         f"{t.get('duration_s', 0) or 0:7.2f} s  {t.get('reason', '')}")
    return "\n".join(lines)


_recorded: dict[tuple, Any] = {}


def recorded_run(bag: Path):
    """The run in ``bag``, decoded (:func:`rob1a_recording.load_run`) once for the summary,
    the trajectory and the plot, which all read it (about a second for each 20 sim seconds
    of a P3-DX run). Kept while the bag's files stay as they are; raises BagError."""
    from rob1a_recording import load_run

    stats = sorted((f.name, f.stat()) for f in bag.iterdir() if f.is_file()) if bag.is_dir() else []
    key = (str(bag.resolve()), tuple((name, st.st_size, st.st_mtime_ns) for name, st in stats))
    run = _recorded.get(key)
    if run is None:
        run = load_run(bag)
        _recorded.clear()   # one run's at a time
        _recorded[key] = run
    return run


def write_run_folder(out: Path, outcome: RunOutcome, summary: dict[str, Any]) -> list[str]:
    """run.log, summary.json, and from the bag trajectory.csv and plot.png, when it holds a
    trajectory (a run stopped at once may not); returns the names of the files written."""
    from rob1a_recording import BagError, plot_run, write_trajectory_csv

    out.mkdir(parents=True, exist_ok=True)
    lines = [f"# rob1a run log, written {datetime.now().isoformat(timespec='seconds')}",
             f"# {summary['scenario']} on {summary['scene']} with {summary['robot']}, seed {summary['seed']}, "
             f"{summary['layout']}, {summary['mode']}",
             f"# battery {summary['battery']}, compass bias {summary['compass_bias_deg']} deg"]
    lines += [f"{line.sim_time:9.2f} s  {line.text}" for line in outcome.log]
    lines.append(f"{outcome.sim_time:9.2f} s  end of run: {summary['result']}"
                 + (f" ({summary['reason']})" if summary["reason"] else ""))
    if summary["marks"]:
        lines.append(f"{outcome.sim_time:9.2f} s  marks: {summary['score']:.2f} / {summary['points']:g}")
    written = ["run.log", "summary.json"]
    run = None
    if outcome.bag is not None and outcome.bag.exists():
        try:
            run = recorded_run(outcome.bag)
        except BagError as exc:
            lines.append(f"{outcome.sim_time:9.2f} s  bag unreadable: {exc}")
        if run is not None and not run.truth:
            lines.append(f"{outcome.sim_time:9.2f} s  no trajectory recorded: no trajectory.csv, no plot.png")
            run = None
    (out / "run.log").write_text("\n".join(lines) + "\n")
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    if run is not None and outcome.bag is not None:
        write_trajectory_csv(run, out / "trajectory.csv")
        plot_run(run, out / "plot.png", title=f"{summary['scenario']} on {summary['scene']}, "
                 f"seed {summary['seed']}: {summary['result']}")
        written += ["trajectory.csv", "plot.png"]
    return written
