"""The picture of a recorded run: walls, waypoints, trajectory coloured by task,
odometry, collisions, start and end, and the points a program drew (``vrep/drawing``).

Uses matplotlib's object API with the Agg canvas (no pyplot, no global backend change),
so it works headless and inside other programs.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING, Any

from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import LineCollection
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Circle, Polygon

from rob1a_interfaces.config import ConfigError
from rob1a_recording.errors import BagError
from rob1a_recording.run_summary import (
    RunData, collision_events, load_run, marks_text, odom_in_map, pose_at, summarize_run,
)

if TYPE_CHECKING:
    from rob1a_sim import Scene

__all__ = ["load_run_scene", "plot_bag", "plot_run", "plot_title"]

# Task colours: distinct, and neither the waypoints' green and red nor the grey of the walls.
_TASK_COLOURS = ("#1f77b4", "#ff7f0e", "#9467bd", "#17becf", "#8c564b", "#e377c2", "#bcbd22",
                 "#393b79", "#e6550d", "#637939", "#7b4173", "#3182bd")
_NO_TASK_COLOUR = "#555555"


def load_run_scene(run: RunData, scene: Any = None):
    """The Scene to draw: ``scene`` (a Scene, name or path) if given, else the run's scene
    (its run metadata ``scene``, else the file the sim's ``sim/scene`` names). Returns
    (scene or None, note)."""
    from rob1a_sim import Scene, load_scene

    if isinstance(scene, Scene):
        return scene, ""
    if scene is not None:
        return load_scene(scene), ""  # a ConfigError names the scene
    name = run.scene_name
    source = run.scene_source
    if source:
        try:
            return load_scene(source), ""
        except (ConfigError, OSError):
            pass
    if name:
        return None, f"scene {name!r} not found: walls not drawn"
    return None, "scene unknown (no 'scene' in the run metadata): walls not drawn"


def plot_run(run: RunData, png: str | os.PathLike[str], *, scene: Any = None, title: str | None = None,
             dpi: int = 120) -> Path:
    """Draw ``run`` into ``png``; returns the path. Raises BagError without ground truth."""
    if not run.truth:
        raise BagError(f"{run.bag}: no ground_truth messages, nothing to plot")
    scene_obj, note = load_run_scene(run, scene)
    summary = summarize_run(run)
    fig = Figure(figsize=(8.0, 8.0), dpi=dpi)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    handles: list[Any] = []
    # The view spans the trajectory, the scene and the odometry; the layers are drawn in
    # legend order (scene, drawn points, odometry, trajectory, collisions, start and end).
    points = [(p.x, p.y) for p in run.truth]
    if scene_obj is not None:
        points += _draw_scene(ax, scene_obj, handles)
    _draw_program_points(ax, run.drawing, handles)
    points += _draw_odometry(ax, odom_in_map(run), handles)
    _draw_trajectory(ax, run, handles)
    _draw_collisions(ax, run, handles)
    _draw_start_and_end(ax, run, handles)
    _frame(ax, points, handles, title or plot_title(run, summary, note))
    out = Path(png)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, bbox_inches="tight")
    return out


def _draw_scene(ax: Axes, scene: Scene, handles: list[Any]) -> list[tuple[float, float]]:
    """Walls and waypoints (full-mark disc, no-mark circle, name); returns the points they span."""
    points: list[tuple[float, float]] = []
    for wall in scene.walls:
        ax.add_patch(Polygon(wall.corners(), closed=True, facecolor="#444444", edgecolor="#222222",
                             linewidth=0.5, zorder=2))
        points += [(c[0], c[1]) for c in wall.corners()]
    handles.append(Polygon([(0, 0)], closed=True, facecolor="#444444", label="walls"))
    for i, wp in enumerate(scene.waypoints):
        ax.add_patch(Circle((wp.x, wp.y), wp.red_radius, fill=False, edgecolor="#d62728", linewidth=1.2,
                            zorder=3))
        ax.add_patch(Circle((wp.x, wp.y), wp.green_radius, facecolor="#2ca02c", alpha=0.35,
                            edgecolor="#2ca02c", zorder=3))
        ax.annotate(wp.name or f"wp{i + 1}", (wp.x, wp.y + wp.red_radius), textcoords="offset points",
                    xytext=(0, 2), ha="center", va="bottom", fontsize=7, color="#d62728", zorder=4)
        points += [(wp.x - wp.red_radius, wp.y - wp.red_radius), (wp.x + wp.red_radius, wp.y + wp.red_radius)]
    if scene.waypoints:
        handles.append(Circle((0, 0), 1, facecolor="#2ca02c", alpha=0.35, label="waypoint: full mark"))
        handles.append(Circle((0, 0), 1, fill=False, edgecolor="#d62728", label="waypoint: no mark outside"))
    return points


def _draw_program_points(ax: Axes, drawing: list[tuple[float, float]], handles: list[Any]) -> None:
    """Points the program drew (sim.addDrawingObjectItem, vrep/drawing): e.g. a sonar-hit map."""
    if not drawing:
        return
    ax.scatter([p[0] for p in drawing], [p[1] for p in drawing], s=2, color="#e6550d", alpha=0.5,
               linewidths=0, zorder=5)
    handles.append(Line2D([], [], linestyle="none", marker="o", markersize=3, color="#e6550d",
                          label=f"drawn points ({len(drawing)})"))


def _draw_odometry(ax: Axes, odom: list[tuple[float, float]], handles: list[Any]) -> list[tuple[float, float]]:
    """The dead-reckoned path, dashed; returns its points."""
    if odom:
        ax.plot([p[0] for p in odom], [p[1] for p in odom], linestyle=(0, (3, 3)), color="black", linewidth=0.8,
                alpha=0.7, zorder=7)
        handles.append(Line2D([], [], linestyle=(0, (3, 3)), color="black", linewidth=0.8, alpha=0.7,
                              label="odometry (dead reckoning)"))
    return [(p[0], p[1]) for p in odom]


def _trajectory_segments(run: RunData, no_task: str) -> dict[str, list]:
    """The true trajectory's segments by label of the task in force at each segment's start
    (``no_task`` before the first task state), in the order the labels first occur."""
    segments: dict[str, list] = {}
    for a, b in zip(run.truth, run.truth[1:]):
        state = run.task_at(a.t)
        label = no_task if state is None else (
            f"task {state.index}: {state.task}" if state.index is not None else state.task)
        segments.setdefault(label, []).append([(a.x, a.y), (b.x, b.y)])
    if len(run.truth) == 1:
        segments.setdefault(no_task, [])
    return segments


def _draw_trajectory(ax: Axes, run: RunData, handles: list[Any]) -> None:
    """The true trajectory, one colour per task (grey before the first task state)."""
    no_task = "trajectory" if not run.states else "trajectory (before the first task state)"
    colour_index = 0
    for label, segs in _trajectory_segments(run, no_task).items():
        if label == no_task:
            colour = _NO_TASK_COLOUR if run.states else _TASK_COLOURS[0]
        else:
            colour = _TASK_COLOURS[colour_index % len(_TASK_COLOURS)]
            colour_index += 1
        ax.add_collection(LineCollection(segs, colors=colour, linewidths=2.2, zorder=6))
        handles.append(Line2D([], [], color=colour, linewidth=2.2, label=label))


def _draw_collisions(ax: Axes, run: RunData, handles: list[Any]) -> None:
    """A cross where the robot was at each collision."""
    hits = collision_events(run)
    if not hits:
        return
    pts = [p for p in (pose_at(run, t) for t, _ in hits) if p is not None]
    ax.plot([p.x for p in pts], [p.y for p in pts], linestyle="none", marker="X", markersize=11,
            color="#d62728", markeredgecolor="black", zorder=10)
    handles.append(Line2D([], [], linestyle="none", marker="X", markersize=10, color="#d62728",
                          markeredgecolor="black", label=f"collision ({len(hits)})"))


def _draw_start_and_end(ax: Axes, run: RunData, handles: list[Any]) -> None:
    start, end = run.truth[0], run.truth[-1]
    ax.plot([start.x], [start.y], marker="o", markersize=10, color="#2ca02c", markeredgecolor="black", zorder=9)
    ax.plot([end.x], [end.y], marker="s", markersize=9, color="black", zorder=9)
    handles.append(Line2D([], [], linestyle="none", marker="o", markersize=10, color="#2ca02c",
                          markeredgecolor="black", label="start"))
    handles.append(Line2D([], [], linestyle="none", marker="s", markersize=9, color="black", label="end"))


def _frame(ax: Axes, points: list[tuple[float, float]], handles: list[Any], title: str) -> None:
    """Limits around ``points``, equal scale, grid, axis labels, legend on the right, title."""
    pad = 0.3
    ax.set_xlim(min(p[0] for p in points) - pad, max(p[0] for p in points) + pad)
    ax.set_ylim(min(p[1] for p in points) - pad, max(p[1] for p in points) + pad)
    ax.set_aspect("equal", adjustable="box")
    ax.grid(True, linewidth=0.3, alpha=0.6)
    ax.set_xlabel("x (m, East)")
    ax.set_ylabel("y (m, North)")
    ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, frameon=False)
    ax.set_title(title, fontsize=10)


LATE_START = 0.2
"""Sim seconds: a bag whose first true pose is later than this started after the run did."""


def plot_title(run: RunData, s: dict[str, Any], note: str = "") -> str:
    """The title :func:`plot_run` draws: the run in numbers, its result and marks (the sim's own
    figures, two decimals), what is missing. ``s`` is :func:`summarize_run` of ``run``."""
    scene = s["scene"] or "unknown scene"
    first = f"{run.bag.name}: {scene}, {s['sim_duration_s']:.1f} s, {s['distance_m']:.2f} m, " \
            f"{s['average_speed_m_s']:.3f} m/s, collisions {s['collisions'] if s['collisions'] is not None else '?'}"
    lines = [first]
    result = s["control_result"]
    if result:
        lines.append(f"control: {result.get('result', '?')}" + (f" ({result['reason']})" if result.get("reason") else ""))
    marks = marks_text(s["marks"])
    if marks:
        lines.append(f"marks: {marks}")
    if not run.complete:
        lines.append("bag incomplete (recorder killed): plotted up to its last chunk")
    if run.truth and run.truth[0].t > LATE_START:
        lines.append(f"recording started late: the first true pose is at t = {run.truth[0].t:.2f} s (start, "
                     "distance and odometry are counted from there)")
    if note:
        lines.append(note)
    return "\n".join(lines)


def plot_bag(bag: str | os.PathLike[str], png: str | os.PathLike[str], *, scene: Any = None,
             namespace: str = "", title: str | None = None) -> Path:
    """Plot the run recorded in ``bag`` into ``png`` (see :func:`plot_run`)."""
    return plot_run(load_run(bag, namespace=namespace), png, scene=scene, title=title)
