"""The grading room: a batch of runs over tracks x seeds, marked, on Dask.

What is graded is the challenge's reference scenario or a class of students' submissions
(programs or rclpy nodes, one folder each). A :class:`GradeRequest` says what to grade and
how; :func:`plan_grading` checks it against the files and says what will run;
:func:`grade_plan` runs it, a job per run on a Dask cluster (a local one, or a running one
at ``scheduler``), and writes the tables (``marks.csv`` / ``marks.md``, ``students.csv`` /
``students.md``, the same wherever the batch ran, and ``where.csv``: wall times, hosts,
folders). Report 002's mazes are marked by their own rule (:mod:`rob1a_bringup.grade.maze`).
The modules, one job each: ``request`` (the request), ``submissions`` (what is graded),
``jobs`` (which runs), ``checks`` (inputs refused before any run), ``travel`` (what a job
carries and gives back), ``worker`` (one run on a warm worker), ``cluster`` (the cluster
and its workers' check), ``identity`` (which rob1a a process runs), ``batch`` (the jobs
sent and collected, a row each), ``tables``, ``maze``, ``grading`` (the two steps),
``errors``. Nothing here prints: that is ``rob1a grade``'s (:mod:`rob1a_bringup.cli.grade`).
Its names are imported on first use (``rob1a``'s parser reads :data:`CHALLENGES` without
loading the batch machinery).
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from rob1a_bringup.grade.batch import BatchStatus, GradeRow, Progress, run_batch, run_folder
    from rob1a_bringup.grade.errors import GradeError
    from rob1a_bringup.grade.grading import (GradePlan, GradeResult, GradingInterrupted, describe_grading, grade_plan,
                                             plan_grading)
    from rob1a_bringup.grade.jobs import TrackJob, build_jobs
    from rob1a_bringup.grade.maze import MAZE_MARK_RULE, MAZE_POINTS, MazeRow, maze_mark
    from rob1a_bringup.grade.request import CHALLENGES, GradeRequest
    from rob1a_bringup.grade.submissions import (NodeSubmission, ProgramSubmission, ScenarioSubmission, Submission,
                                                 find_submissions)
    from rob1a_bringup.grade.tables import StudentRow, markdown_table, student_rows, students_markdown

_HOMES = {
    "batch": ("BatchStatus", "GradeRow", "Progress", "run_batch", "run_folder"),
    "errors": ("GradeError",),
    "grading": ("GradePlan", "GradeResult", "GradingInterrupted", "describe_grading", "grade_plan", "plan_grading"),
    "jobs": ("TrackJob", "build_jobs"),
    "maze": ("MAZE_MARK_RULE", "MAZE_POINTS", "MazeRow", "maze_mark"),
    "request": ("CHALLENGES", "GradeRequest"),
    "submissions": ("NodeSubmission", "ProgramSubmission", "ScenarioSubmission", "Submission", "find_submissions"),
    "tables": ("StudentRow", "markdown_table", "student_rows", "students_markdown"),
}
_MODULE_OF = {name: module for module, names in _HOMES.items() for name in names}

__all__ = ["CHALLENGES", "MAZE_MARK_RULE", "MAZE_POINTS", "BatchStatus", "GradeError", "GradePlan", "GradeRequest",
           "GradeResult", "GradeRow", "GradingInterrupted", "MazeRow", "NodeSubmission", "ProgramSubmission", "Progress", "ScenarioSubmission",
           "StudentRow", "Submission", "TrackJob", "build_jobs", "describe_grading", "find_submissions", "grade_plan",
           "markdown_table", "maze_mark", "plan_grading", "run_batch", "run_folder", "student_rows",
           "students_markdown"]


def __getattr__(name: str) -> object:
    module = _MODULE_OF.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    return getattr(importlib.import_module(f"{__name__}.{module}"), name)
