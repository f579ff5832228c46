"""The figures of maze runs (report 002) for ``rob1a grade --challenge maze``.

A maze has no marks to win: a run is scored by whether the robot got out (its ground-truth
position inside the green disk of the scene's ``exit`` waypoint at some time), when it got
there (the first such time, in sim seconds, from the run folder's ``trajectory.csv``) and
how often it touched a wall (``collisions`` of the run's ``summary.json``). The tables
``marks.csv`` and ``marks.md`` get one row per run and a total: mazes exited out of runs.
"""

from __future__ import annotations

import csv
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

__all__ = ["MazeRow", "exit_time", "maze_exit", "maze_markdown", "maze_rows", "write_maze_tables"]


@dataclass(frozen=True)
class MazeRow:
    """One maze run: did it get out, when, how many wall contacts, how the run ended."""

    track: str
    seed: int
    exit_reached: bool
    exit_time: float | None       # sim seconds to the first sample inside the exit's green disk
    collisions: int | None        # None: the run left no summary (crashed, hung)
    result: str
    reason: str
    sim_time: float | None
    wall_time: float
    run_folder: str


def maze_exit(scene: Path) -> tuple[float, float, float]:
    """(x, y, green radius) of the scene's ``exit`` waypoint; GradeError when it has none."""
    from rob1a_bringup.grade.grader import GradeError
    from rob1a_sim import load_scene

    loaded = load_scene(scene)
    exit_wp = next((w for w in loaded.waypoints if w.name == "exit"), None)
    if exit_wp is None:
        raise GradeError(f"scene {loaded.name!r} ({scene}) has no waypoint named 'exit': not a maze "
                         "(--challenge maze grades mazes: maze1 maze2 maze3, or --generate)")
    return exit_wp.x, exit_wp.y, exit_wp.green_radius


def exit_time(trajectory: Path, exit_point: tuple[float, float, float]) -> float | None:
    """The first time (s) of ``trajectory.csv`` whose true position is inside the exit's
    green disk; None when it never was (or there is no trajectory)."""
    x, y, radius = exit_point
    try:
        with open(trajectory, newline="") as handle:
            for row in csv.DictReader(handle):
                if math.hypot(float(row["x"]) - x, float(row["y"]) - y) <= radius:
                    return float(row["t"])
    except (OSError, KeyError, ValueError):
        return None
    return None


def maze_rows(rows: Sequence, scenes: Sequence[Path]) -> list[MazeRow]:
    """The maze figures of graded runs (``GradeRow``s, in the order of their scenes)."""
    out = []
    for row, scene in zip(rows, scenes):
        folder = Path(row.run_folder) if row.run_folder else None
        reached_at = exit_time(folder / "trajectory.csv", maze_exit(scene)) if folder else None
        collisions = None
        if folder is not None and (folder / "summary.json").is_file():
            try:
                collisions = int(json.loads((folder / "summary.json").read_text()).get("collisions") or 0)
            except (OSError, ValueError):
                collisions = None
        out.append(MazeRow(row.track, row.seed, reached_at is not None, reached_at, collisions, row.result,
                           row.reason, row.sim_time, row.wall_time, row.run_folder))
    return out


def write_maze_tables(rows: Sequence[MazeRow], out: Path, *, header: str = "") -> str:
    """Write marks.csv and marks.md of maze runs (marks.md after the ``header`` line saying
    what was graded); returns the Markdown table."""
    with open(out / "marks.csv", "w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(["track", "seed", "exit_reached", "exit_time_s", "collisions", "sim_time_s", "wall_time_s",
                         "result", "reason", "run_folder"])
        for r in rows:
            writer.writerow([r.track, r.seed, "yes" if r.exit_reached else "no",
                             "" if r.exit_time is None else f"{r.exit_time:.2f}",
                             "" if r.collisions is None else r.collisions,
                             "" if r.sim_time is None else f"{r.sim_time:.2f}", f"{r.wall_time:.2f}", r.result,
                             r.reason, r.run_folder])
    table = maze_markdown(rows)
    (out / "marks.md").write_text((f"{header}\n\n" if header else "") + table + "\n")
    return table


def maze_markdown(rows: Sequence[MazeRow]) -> str:
    """The maze table in Markdown, with the total: mazes exited out of runs."""
    lines = ["| maze | seed | exit reached | time to the exit (s) | collisions | result |", "|---|---|---|---|---|---|"]
    for r in rows:
        result = r.result + (f": {r.reason}" if r.result != "succeeded" and r.reason else "")
        lines.append(f"| {r.track} | {r.seed} | {'yes' if r.exit_reached else 'no'} | "
                     f"{'-' if r.exit_time is None else f'{r.exit_time:.1f}'} | "
                     f"{'-' if r.collisions is None else r.collisions} | {result} |")
    exited = [r for r in rows if r.exit_reached]
    clean = sum(1 for r in exited if r.collisions == 0)
    lines.append("")
    total = (f"{len(exited)} of {len(rows)} mazes exited ({100.0 * len(exited) / max(1, len(rows)):.0f} %), "
             f"{clean} of them without a collision")
    if exited:
        times = [r.exit_time for r in exited if r.exit_time is not None]
        total += f"; time to the exit {min(times):.1f}-{max(times):.1f} s"
    lines.append(total)
    return "\n".join(lines)
