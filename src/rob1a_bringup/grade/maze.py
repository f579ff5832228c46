"""The figures and marks of maze runs (report 002) for ``rob1a grade --challenge maze``.

A maze has no waypoint marks to win: a run is scored by whether the robot got out (its
ground-truth position inside the green disk of the scene's ``exit`` waypoint at some time),
when it got there (the first such time, in sim seconds, from the run folder's
``trajectory.csv``) and how often it touched a wall (``collisions`` of the run's
``summary.json``). From these each run gets a mark out of :data:`MAZE_POINTS`
(:func:`maze_mark`, stated by :data:`MAZE_MARK_RULE` in the tables' header line). The
tables ``marks.csv`` and ``marks.md`` get one row per run and a total: mazes exited out of
runs; a student's mark is the mean of their runs' marks (``students.csv`` / ``students.md``).
"""

from __future__ import annotations

import csv
import json
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Sequence

from rob1a_bringup.grade.batch import GradeRow
from rob1a_bringup.grade.errors import GradeError

__all__ = ["COLLISION_PENALTY", "EXITED_AT_LEAST", "MAZE_MARK_RULE", "MAZE_POINTS", "MazeRow", "exit_time",
           "maze_exit", "maze_mark", "maze_markdown", "maze_rows", "maze_scored", "write_maze_tables"]

MAZE_POINTS = 10.0
"""A maze run's full mark: the exit reached within the run's time limit, without a collision."""
COLLISION_PENALTY = 2.0
"""Marks a maze run that reached the exit loses per collision (a wall touched)..."""
EXITED_AT_LEAST = 4.0
"""... down to this: getting out with collisions is worth more than not getting out (0)."""
MAZE_MARK_RULE = (f"maze mark per run out of {MAZE_POINTS:g}: {MAZE_POINTS:g} for the exit reached within the time "
                  f"limit without a collision, {COLLISION_PENALTY:g} less per collision (at least "
                  f"{EXITED_AT_LEAST:g} with the exit reached), 0 when the exit is not reached or the run does not "
                  "count (crashed, stalled, hung)")
"""How :func:`maze_mark` marks a run, as the tables' header line says it."""


def maze_mark(exit_reached: bool, collisions: int | None, *, counted: bool = True) -> float:
    """A maze run's mark out of :data:`MAZE_POINTS` (:data:`MAZE_MARK_RULE`): 0 when the
    exit was not reached, the run does not count or its collisions are unknown."""
    if not (counted and exit_reached) or collisions is None:
        return 0.0
    return max(EXITED_AT_LEAST, MAZE_POINTS - COLLISION_PENALTY * collisions)


@dataclass(frozen=True)
class MazeRow:
    """One maze run: did it get out, when, how many wall contacts, how the run ended, its mark."""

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
    student: str = ""
    counted: bool = True          # False: the submission's rule does not count this result

    @property
    def mark(self) -> float:
        """The run's mark out of :attr:`points` (:func:`maze_mark`)."""
        return maze_mark(self.exit_reached, self.collisions, counted=self.counted)

    @property
    def points(self) -> float:
        return MAZE_POINTS


def maze_exit(scene: Path) -> tuple[float, float, float]:
    """(x, y, green radius) of the scene's ``exit`` waypoint; GradeError when it has none."""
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
    from rob1a_bringup.run.lab_rules import first_time_inside

    try:
        with open(trajectory, newline="") as handle:
            rows = ((float(r["t"]), float(r["x"]), float(r["y"])) for r in csv.DictReader(handle))
            return first_time_inside(rows, *exit_point)
    except (OSError, KeyError, ValueError):
        return None


def maze_rows(rows: Sequence[GradeRow], scenes: Sequence[Path]) -> list[MazeRow]:
    """The maze figures of graded runs (in the order of their scenes)."""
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
                           row.reason, row.sim_time, row.wall_time, row.run_folder, row.student, row.counted))
    return out


def maze_scored(rows: Sequence[GradeRow], mazes: Sequence[MazeRow]) -> list[GradeRow]:
    """The graded rows with their maze marks as scores, out of :data:`MAZE_POINTS` (for the
    students' tables)."""
    return [replace(row, marks={}, score=maze.mark, points=maze.points) for row, maze in zip(rows, mazes)]


def write_maze_tables(rows: Sequence[MazeRow], out: Path, *, header: str = "") -> str:
    """Write marks.csv and marks.md of maze runs (marks.md after the ``header`` line saying
    what was graded); returns the Markdown table."""
    students = any(r.student for r in rows)
    with open(out / "marks.csv", "w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow([*(["student"] if students else []), "track", "seed", "exit_reached", "exit_time_s",
                         "collisions", "sim_time_s", "result", "reason", "mark", "points"])
        for r in rows:
            writer.writerow([*([r.student] if students else []), r.track, r.seed, "yes" if r.exit_reached else "no",
                             "" if r.exit_time is None else f"{r.exit_time:.2f}",
                             "" if r.collisions is None else r.collisions,
                             "" if r.sim_time is None else f"{r.sim_time:.2f}", r.result, r.reason,
                             f"{r.mark:.3f}", f"{r.points:g}"])
    table = maze_markdown(rows)
    (out / "marks.md").write_text((f"{header}\n\n" if header else "") + table + "\n")
    return table


def maze_markdown(rows: Sequence[MazeRow]) -> str:
    """The maze table in Markdown, with the mean mark and the total: mazes exited out of runs."""
    students = any(r.student for r in rows)
    lines = [("| student " if students else "") + "| maze | seed | exit reached | time to the exit (s) | collisions | "
             "result | mark |", ("|---" if students else "") + "|---|---|---|---|---|---|---|"]
    for r in rows:
        result = r.result + (f": {r.reason}" if r.result != "succeeded" and r.reason else "")
        lines.append((f"| {r.student} " if students else "")
                     + f"| {r.track} | {r.seed} | {'yes' if r.exit_reached else 'no'} | "
                     f"{'-' if r.exit_time is None else f'{r.exit_time:.1f}'} | "
                     f"{'-' if r.collisions is None else r.collisions} | {result} | {r.mark:.2f} / {r.points:g} |")
    exited = [r for r in rows if r.exit_reached]
    clean = sum(1 for r in exited if r.collisions == 0)
    mean = sum(r.mark for r in rows) / len(rows) if rows else 0.0
    lines += ["", f"mean mark {mean:.2f} / {MAZE_POINTS:g}"]
    total = (f"{len(exited)} of {len(rows)} mazes exited ({100.0 * len(exited) / max(1, len(rows)):.0f} %), "
             f"{clean} of them without a collision")
    if exited:
        times = [r.exit_time for r in exited if r.exit_time is not None]
        total += f"; time to the exit {min(times):.1f}-{max(times):.1f} s"
    lines.append(total)
    return "\n".join(lines)
