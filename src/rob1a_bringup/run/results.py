"""What a run's summary says: the figures of summary.json, the table ``rob1a run`` prints,
and the exit code of a run by its result."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from rob1a_bringup.run.engine import RunOutcome
    from rob1a_bringup.run.inputs import CheckedInputs

__all__ = ["EXIT_INTERRUPTED", "EXIT_VOID", "exit_code", "format_summary", "summarize_run"]

EXIT_INTERRUPTED = 130
"""Exit code of a run stopped by Ctrl-C or SIGTERM (128 + SIGINT, as shells report it)."""
EXIT_VOID = 3
"""Exit code of a run made void by foreign ROS traffic in its domain."""


def exit_code(outcome: RunOutcome, summary: dict[str, Any]) -> int:
    """``rob1a run``'s exit code: 0 succeeded (or a program finished), 1 failed, 3 void, 130 interrupted."""
    if outcome.result == "interrupted":
        return EXIT_INTERRUPTED
    if outcome.result == "void":
        return EXIT_VOID
    return 0 if summary["result"] in ("succeeded", "finished") else 1


def summarize_run(outcome: RunOutcome, inputs: CheckedInputs, *, seed: int, mode: str,
                  layout: str) -> dict[str, Any]:
    """Everything the summary table and summary.json show (``layout``: where the nodes ran,
    e.g. ``one process``)."""
    from rob1a_control import TaskResult, judge_collisions
    from rob1a_bringup.run.folder import recorded_run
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
        judged = judge_collisions(TaskResult(result), reason, collisions, inputs.plan.max_collisions)
        result, reason = judged.result.value, judged.reason
    summary = {
        "result": result,
        "reason": reason,
        "scene": scene.name,
        "robot": inputs.robot.name,
        "scenario": inputs.name,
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
