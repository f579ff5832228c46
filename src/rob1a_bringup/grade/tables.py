"""The tables of a batch: ``marks.csv`` / ``marks.md`` (one row per run: track, seed, marks
per waypoint, score, time, result) and, for students' submissions, ``students.csv`` /
``students.md`` (one row per student: the score of each run, the mark, the problems).
Each Markdown table starts with the ``header`` line saying what was graded.

The tables are the same, cell for cell, wherever the batch ran (one machine or a cluster):
what depends on the machine or the moment (each run's wall time, the worker host that made
it, its folders there and here) is in ``where.csv`` (:func:`write_where_table`) instead."""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

from rob1a_bringup.grade.batch import GradeRow
from rob1a_bringup.grade.jobs import TrackJob, run_label
from rob1a_bringup.grade.submissions import Submission

__all__ = ["ENDED_WELL", "StudentRow", "markdown_table", "student_rows", "students_markdown", "write_student_tables",
           "write_tables", "write_where_table"]

ENDED_WELL = ("finished", "succeeded")
"""Results of a run that ended as its controller meant: a program that finished, a node
whose result is ``succeeded``."""


def write_tables(rows: Sequence[GradeRow], out: Path, *, header: str = "") -> str:
    """marks.csv and marks.md (its first line ``header``: what was graded); returns the
    Markdown table."""
    n_wp = max((len(r.marks) for r in rows), default=0)
    wp_names = [f"wp{i + 1}" for i in range(n_wp)]
    students = any(r.student for r in rows)
    with open(out / "marks.csv", "w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow([*(["student"] if students else []), "track", "seed", *wp_names, "score", "points",
                         "sim_time_s", "result", "reason"])
        for r in rows:
            writer.writerow([*([r.student] if students else []), r.track, r.seed,
                             *[f"{r.marks[w]:.3f}" if w in r.marks else "" for w in wp_names],
                             f"{r.score:.3f}", f"{r.points:g}", "" if r.sim_time is None else f"{r.sim_time:.2f}",
                             r.result, r.reason])
    table = markdown_table(rows)
    (out / "marks.md").write_text((f"{header}\n\n" if header else "") + table + "\n")
    return table


def markdown_table(rows: Sequence[GradeRow]) -> str:
    """The marks table in Markdown, with a closing line: full marks share and mean score."""
    students = any(r.student for r in rows)
    lines = [("| student " if students else "") + "| track | seed | marks per waypoint | score | time (s) | result |",
             ("|---" if students else "") + "|---|---|---|---|---|---|"]
    for r in rows:
        per = " ".join(f"{v:.2f}" for v in r.marks.values()) or "-"
        time_text = "-" if r.sim_time is None else f"{r.sim_time:.1f}"
        result = r.result + (f": {r.reason}" if r.result != "succeeded" and r.reason else "")
        lines.append((f"| {r.student} " if students else "")
                     + f"| {r.track} | {r.seed} | {per} | {r.score:.2f} / {r.points:g} | {time_text} | {result} |")
    full = sum(r.full for r in rows)
    mean = sum(r.score for r in rows) / len(rows) if rows else 0.0
    lines.append("")
    lines.append(f"{full} of {len(rows)} runs at full marks ({100.0 * full / max(1, len(rows)):.0f} %), "
                 f"mean score {mean:.2f}")
    return "\n".join(lines)


@dataclass
class StudentRow:
    """One student: their runs' rows (none when the submission could not be run), the mark."""

    student: str
    runs: list[GradeRow]
    points: float
    problem: str = ""          # why nothing was run ("no lite.py")

    @property
    def mark(self) -> float:
        """The mean score over the runs, out of :attr:`points` (0 without runs)."""
        return sum(r.score for r in self.runs) / len(self.runs) if self.runs else 0.0

    @property
    def problems(self) -> list[str]:
        """The submission's problem, then each run that did not count, with its reason."""
        out = [self.problem] if self.problem else []
        out += [f"{r.track} seed {r.seed}: {r.result}: {r.reason}" for r in self.runs if r.result not in ENDED_WELL]
        return out


def student_rows(rows: Sequence[GradeRow], submissions: Sequence[Submission], points: float) -> list[StudentRow]:
    """One :class:`StudentRow` per submission, in submission order."""
    return [StudentRow(sub.student, [r for r in rows if r.student == sub.student], points, sub.missing())
            for sub in submissions]


def write_student_tables(students: Sequence[StudentRow], jobs: Sequence[TrackJob], out: Path, *,
                         header: str = "") -> str:
    """students.csv and students.md: a row per student, a column per run, the mark;
    returns the Markdown table."""
    labels = [run_label(j.label, j.seed) for j in jobs]

    def cells(s: StudentRow) -> list[str]:
        by_label = {run_label(r.track, r.seed): r for r in s.runs}
        return [f"{by_label[k].score:.2f}" if k in by_label else "-" for k in labels]

    with open(out / "students.csv", "w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(["student", *labels, "mark", "points", "runs", "finished", "problems"])
        for s in students:
            writer.writerow([s.student, *cells(s), f"{s.mark:.3f}", f"{s.points:g}", len(s.runs),
                             sum(r.result in ENDED_WELL for r in s.runs), " | ".join(s.problems)])
    table = students_markdown(students, jobs)
    (out / "students.md").write_text((f"{header}\n\n" if header else "") + table + "\n")
    return table


def students_markdown(students: Sequence[StudentRow], jobs: Sequence[TrackJob]) -> str:
    """The students' table in Markdown."""
    labels = [run_label(j.label, j.seed) for j in jobs]
    lines = ["| student | " + " | ".join(labels) + " | mark | problems |",
             "|---|" + "---|" * len(labels) + "---|---|"]
    for s in students:
        by_label = {run_label(r.track, r.seed): r for r in s.runs}
        cells = [(f"{by_label[k].score:.2f}" + ("" if by_label[k].result in ENDED_WELL else
                                                  f" ({by_label[k].result})")) if k in by_label else "-"
                 for k in labels]
        problems = "; ".join(s.problems) or "-"
        lines.append(f"| {s.student} | " + " | ".join(cells) + f" | {s.mark:.2f} / {s.points:g} | {problems} |")
    points = students[0].points if students else 0.0
    full = sum(1 for s in students if s.points > 0 and abs(s.mark - s.points) < 1e-6)
    lines += ["", f"mark: the mean score over each student's {len(jobs)} run{'' if len(jobs) == 1 else 's'}, out "
              f"of {points:g}; {full} of {len(students)} students at full marks"]
    return "\n".join(lines)


def write_where_table(rows: Sequence[GradeRow], out: Path) -> Path:
    """where.csv: per run, its wall time, the worker host that made it, its run folder here
    and on that host (its bag, unless the batch kept the runs); returns its path."""
    path = out / "where.csv"
    with open(path, "w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(["student", "track", "seed", "result", "wall_time_s", "host", "run_folder", "worker_folder"])
        for r in rows:
            writer.writerow([r.student, r.track, r.seed, r.result, f"{r.wall_time:.2f}", r.host, r.run_folder,
                             r.where])
    return path
