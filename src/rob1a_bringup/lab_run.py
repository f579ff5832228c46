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
from typing import Any

from rob1a_bringup.interrupts import StopRequests
from rob1a_bringup.output_folder import make_output_folder
from rob1a_bringup.program_run import check_program
from rob1a_bringup.run_checks import RunCheckError, check_overrides, check_participants
from rob1a_bringup.run_description import load_run_description, parse_override
from rob1a_bringup.runner import RunOutcome, RunSettings, execute_run
from rob1a_interfaces.errors import Rob1aError

EXIT_INTERRUPTED = 130
"""Exit code of a run stopped by Ctrl-C or SIGTERM (128 + SIGINT, as shells report it)."""
EXIT_VOID = 3
"""Exit code of a run made void by foreign ROS traffic in its domain."""

__all__ = ["EXIT_INTERRUPTED", "EXIT_VOID", "LabRunError", "check_inputs", "format_summary", "run_lab", "run_variables", "summarize_run"]


class LabRunError(Rob1aError):
    """Bad input to a run: unknown or malformed scene, robot, scenario or override."""


def check_inputs(scene: str, robot: str | None, scenario: str | None, program: Path | None = None) -> dict[str, Any]:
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
            return {"scene": scene_obj, "robot": robot_obj, "scenario": ProgramInPlace(program),
                    "scenario_path": program}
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
    return {"scene": scene_obj, "robot": robot_obj, "scenario": scenario_obj, "scenario_path": scenario_path}


@dataclass(frozen=True)
class ProgramInPlace:
    """A run's program where a scenario would be (its name in the summary, no collision limit)."""

    path: Path
    max_collisions: int | None = None

    @property
    def name(self) -> str:
        return self.path.name


def run_variables(inputs: dict[str, Any], *, seed: int, mode: str = "fast", real_time_factor: float = 1.0,
                  max_sim_time: float = 600.0) -> dict[str, Any]:
    """The ``${...}`` values of a run description for checked inputs (see check_inputs)."""
    return {
        "scene": str(inputs["scene"].file), "robot": str(inputs["robot"].file),
        "scenario": str(inputs["scenario_path"]), "seed": int(seed), "mode": mode,
        "real_time_factor": float(real_time_factor), "max_sim_time": float(max_sim_time),
        "sonars": list(inputs["robot"].sonar_names),
    }


def run_lab(args) -> int:
    """The ``rob1a run`` command; returns the exit code (0 = scenario succeeded)."""
    if not math.isfinite(args.rtf) or args.rtf <= 0 or args.rtf > 1000:
        raise LabRunError(f"--rtf must be a number in (0, 1000], got {args.rtf}")
    if not math.isfinite(args.max_time) or args.max_time <= 0:
        raise LabRunError(f"--max-time must be a positive number of sim seconds, got {args.max_time}")
    if args.seed < 0 or args.seed > 2**31 - 1:
        raise LabRunError(f"--seed must be an integer in [0, 2147483647], got {args.seed}")
    program = check_program(args.program) if getattr(args, "program", None) else None
    if getattr(args, "lua", None):  # a child script runs where a program would (rob1a_bringup.lua_run)
        from rob1a_bringup.lua_run import check_lua
        program = check_lua(args.lua) if program is None else _both_program_and_lua()
    if program is not None and args.processes:
        raise LabRunError(f"--{'lua' if program.suffix == '.lua' else 'program'} runs in one process: drop --processes")
    inputs = check_inputs(args.scene, args.robot, args.scenario, program)
    overrides: dict[str, dict[str, Any]] = {}
    for text in args.param:
        try:
            node, param, value = parse_override(text)
        except ValueError as exc:
            raise LabRunError(str(exc)) from None
        overrides.setdefault(node, {})[param] = value
    variables = run_variables(inputs, seed=args.seed, mode=args.mode, real_time_factor=args.rtf,
                              max_sim_time=args.max_time)
    from rob1a_interfaces.config import ConfigError

    try:
        description = load_run_description(args.run or ("program" if program else "lab"), variables, overrides)
    except ConfigError as exc:
        raise LabRunError(str(exc)) from None
    try:
        check_overrides(description, overrides)
        check_participants(description)
    except RunCheckError as exc:
        raise LabRunError(str(exc)) from None
    out = Path(args.out) if args.out else Path("runs") / (
        f"{inputs['scene'].name}-{inputs['scenario'].name}-seed{args.seed}-{datetime.now():%Y%m%d-%H%M%S}")
    make_output_folder(out, "run folder")
    status = None if args.quiet or not sys.stderr.isatty() else _status_printer()
    metadata = {"scene": str(inputs["scene"].file), "robot": inputs["robot"].name,
                "scenario": str(inputs["scenario_path"]), "seed": str(args.seed),
                "layout": "processes" if args.processes else "one process", "mode": args.mode}
    from rob1a_interfaces.ros.shm_cleanup import clean_stale_shm

    clean_stale_shm()  # what killed runs left in /dev/shm (only files whose owner is gone)
    with StopRequests() as stop:
        # From here on Ctrl-C and SIGTERM only ask the run to stop: the run folder is
        # written in full whatever comes, and a second signal changes nothing.
        settings = RunSettings(description=description, out_dir=out, processes=args.processes,
                               run_metadata=metadata, max_wall=max(60.0, args.max_time / (
                                   args.rtf if args.mode == "realtime" else 1.0) * 2 + 60),
                               status=status, verbose=args.verbose, realtime=args.mode == "realtime", stop=stop,
                               attach=_live_view(args) if getattr(args, "view", False) else None,
                               program=program)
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
        summary = summarize_run(outcome, inputs, args)
        written = write_run_folder(out, outcome, summary)
        if outcome.result == "interrupted":
            print(f"interrupted at t = {outcome.sim_time:.1f} s, bag closed; run folder {out} ({', '.join(written)})",
                  file=sys.stderr)
            return EXIT_INTERRUPTED
        print(format_summary(summary))
        print(f"run folder: {out}  (bag/, run.log, trajectory.csv, summary.json, "
              f"{'program.log, ' if program else ''}plot: {out / 'plot.png'})")
        if outcome.result == "void":
            print(f"rob1a run: error: {outcome.reason}", file=sys.stderr)
            return EXIT_VOID
        return 0 if summary["result"] in ("succeeded", "finished") else 1


def _both_program_and_lua() -> Path:
    raise LabRunError("--program and --lua both name the controller: give one of them")


def _live_view(args):
    """``--view``: the live web view next to the run (rob1a_bringup.view, docs/view.md)."""
    def attach(context, executor):
        from rob1a_bringup.view import start_live_view

        url, stop = start_live_view(context, executor, args.view_host, args.view_port)
        print(f"live view: {url}", flush=True)
        return stop
    return attach


def _status_printer():
    def show(line: str) -> None:
        sys.stderr.write("\r" + line[:110])
        sys.stderr.flush()
    return show


def summarize_run(outcome: RunOutcome, inputs: dict[str, Any], args) -> dict[str, Any]:
    """Everything the summary table and summary.json show."""
    from rob1a_control import TaskResult, judge_collisions
    from rob1a_recording import summarize_bag

    bag: dict[str, Any] = {}
    if outcome.bag is not None and outcome.bag.exists():
        try:
            bag = summarize_bag(outcome.bag)
        except Exception as exc:  # the run's own figures still stand
            bag = {"error": f"bag could not be summarised: {exc}"}
    control = outcome.control_result or {}
    scene = inputs["scene"]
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
        judged = judge_collisions(TaskResult(result), reason, collisions, inputs["scenario"].max_collisions)
        result, reason = judged.result.value, judged.reason
    summary = {
        "result": result,
        "reason": reason,
        "scene": scene.name,
        "robot": inputs["robot"].name,
        "scenario": inputs["scenario"].name,
        "seed": args.seed,
        "layout": "processes" if args.processes else "one process",
        "mode": args.mode,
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


def write_run_folder(out: Path, outcome: RunOutcome, summary: dict[str, Any]) -> list[str]:
    """run.log, summary.json, and from the bag trajectory.csv and plot.png, when it holds a
    trajectory (a run stopped at once may not); returns the names of the files written."""
    from rob1a_recording import BagError, load_run, plot_bag, write_trajectory_csv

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
            run = load_run(outcome.bag)
        except BagError as exc:
            lines.append(f"{outcome.sim_time:9.2f} s  bag unreadable: {exc}")
        if run is not None and not run.truth:
            lines.append(f"{outcome.sim_time:9.2f} s  no trajectory recorded: no trajectory.csv, no plot.png")
            run = None
    (out / "run.log").write_text("\n".join(lines) + "\n")
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    if run is not None and outcome.bag is not None:
        write_trajectory_csv(run, out / "trajectory.csv")
        plot_bag(outcome.bag, out / "plot.png", title=f"{summary['scenario']} on {summary['scene']}, "
                 f"seed {summary['seed']}: {summary['result']}")
        written += ["trajectory.csv", "plot.png"]
    return written
