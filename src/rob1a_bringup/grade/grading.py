"""A whole batch, in two steps: :func:`plan_grading` checks a :class:`GradeRequest` against
the files (the submissions, tracks, scenario, run description), makes the grade folder and
the generated tracks, and says what will run (:class:`GradePlan`, its ``header`` the line
every table starts with); :func:`grade_plan` runs it and writes the tables
(:class:`GradeResult`). Nothing is printed here: ``rob1a grade`` (:mod:`rob1a_bringup.cli.grade`)
prints the header, the progress and the tables."""

from __future__ import annotations

import dataclasses
import os
import shutil
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

from rob1a_bringup.grade.batch import BatchInterrupted, BatchStatus, BatchSettings, GradeRow, Progress, run_batch, scene_points
from rob1a_bringup.grade.checks import check_grade_inputs
from rob1a_bringup.grade.errors import GradeError
from rob1a_bringup.grade.jobs import TrackJob, build_jobs
from rob1a_bringup.grade.maze import MAZE_MARK_RULE, MAZE_POINTS, MazeRow, maze_rows, maze_scored, write_maze_tables
from rob1a_bringup.grade.request import GradeRequest
from rob1a_bringup.grade.submissions import NodeSubmission, ProgramSubmission, ScenarioSubmission, find_submissions
from rob1a_bringup.grade.tables import StudentRow, student_rows, write_student_tables, write_tables, write_where_table
from rob1a_bringup.grade.travel import SUBMISSION_CAP, folder_size
from rob1a_bringup.run.output_folder import make_output_folder

__all__ = ["GradePlan", "GradeResult", "GradingInterrupted", "check_grade_folder", "describe_grading", "grade_plan",
           "plan_grading"]


@dataclass(frozen=True)
class GradePlan:
    """A checked batch, ready to run: its jobs, its submissions (none: the ``scenario``), the
    ``run`` description, ``workers`` runs at a time, and the ``header`` of its tables."""

    request: GradeRequest
    jobs: tuple[TrackJob, ...]
    submissions: tuple[ProgramSubmission, ...]
    scenario: str
    run: str
    workers: int
    header: str

    @property
    def total(self) -> int:
        """The runs to make: each job of each submission that can be run (of the scenario)."""
        runnable = [s for s in self.submissions if not s.missing()]
        return len(self.jobs) * (len(runnable) if self.submissions else 1)


@dataclass(frozen=True)
class GradeResult:
    """A batch graded: a row per run (``mazes``, their maze figures, for ``--challenge
    maze``), a row per student (none for a scenario), the Markdown tables as written (without
    the header) and the files, where.csv (each run's wall time, host and folders: what
    differs from one machine to the next stays out of the tables) and the batch's wall time."""

    rows: tuple[GradeRow, ...]
    mazes: tuple[MazeRow, ...]
    students: tuple[StudentRow, ...]
    marks_table: str
    students_table: str
    tables: tuple[Path, ...]
    elapsed: float
    where: Path | None = None


class GradingInterrupted(Exception):
    """Ctrl-C during a batch: ``result`` holds the runs that ended (their tables are
    written), ``total`` the runs asked for; ``--resume`` runs the rest."""

    def __init__(self, result: GradeResult, total: int) -> None:
        super().__init__(f"interrupted: {len(result.rows)} of {total} runs done")
        self.result = result
        self.total = total


def plan_grading(request: GradeRequest) -> GradePlan:
    """Check ``request`` against the files (nothing is written on bad input: GradeError),
    then make the grade folder and the generated tracks."""
    out = request.out
    check_grade_folder(out, resume=request.resume)
    submissions = _submissions(request)
    _check_sizes(submissions)
    scenario = request.scenario_name
    run = request.run or ("program" if request.programs else "node" if request.nodes
                          else request.challenge if _has_run(request.challenge) else "lab")
    with tempfile.TemporaryDirectory(prefix="rob1a-grade-check-") as scratch:
        # checked with generated tracks in a scratch folder: nothing is written on bad input
        checked = build_jobs(request, Path(scratch))
        check_grade_inputs(request.challenge, checked, submissions, entry=request.entry_name, scenario=scenario,
                           run=run)
        make_output_folder(out, "grade folder", may_hold_files=True)
        jobs = [_moved_track(job, out / "tracks") for job in checked]
    return GradePlan(request, tuple(jobs), tuple(submissions), scenario, run,
                     workers=request.jobs or max(1, os.cpu_count() or 1),
                     header=describe_grading(request, scenario=scenario, run=run, submissions=submissions))


def _moved_track(job: TrackJob, folder: Path) -> TrackJob:
    """``job``, its generated track copied from the scratch folder to ``folder`` (the grade
    folder's ``tracks/``): made once, not again."""
    if not job.generated:
        return job
    folder.mkdir(parents=True, exist_ok=True)
    target = folder / job.scene.name
    shutil.copyfile(job.scene, target)
    return dataclasses.replace(job, scene=target)


def grade_plan(plan: GradePlan, *, progress: Progress | None = None) -> GradeResult:
    """Run every job of ``plan`` (``progress`` told as runs start and end) and write its
    tables; Ctrl-C: :class:`GradingInterrupted`, the tables written with the runs that ended.
    Without ``scheduler`` the local cluster's workers are started with multiprocessing's
    ``spawn``: a script that calls this needs the ``if __name__ == "__main__":`` guard."""
    request = plan.request
    settings = BatchSettings(run=plan.run, out=request.out, challenge=request.challenge,
                             max_time=request.run_time_limit, timeout=request.timeout, workers=plan.workers,
                             scheduler=request.scheduler, resume=request.resume, plots=request.plots,
                             keep_runs=request.keep_runs, markers=request.markers)
    started = time.monotonic()
    if progress and request.challenge == "maze":
        progress = _maze_progress(progress, plan.jobs)
    try:
        rows = run_batch(plan.jobs, plan.submissions or [ScenarioSubmission(plan.scenario)], settings,
                         progress=progress)
    except BatchInterrupted as stopped:
        raise GradingInterrupted(_write_tables(plan, stopped.rows, time.monotonic() - started),
                                 stopped.total) from None
    return _write_tables(plan, rows, time.monotonic() - started)


def _write_tables(plan: GradePlan, rows: Sequence[GradeRow], elapsed: float) -> GradeResult:
    out = plan.request.out
    mazes: list[MazeRow] = []
    scored, points = list(rows), scene_points(plan.jobs[0].scene)
    if plan.request.challenge == "maze":  # exit reached, time to the exit, collisions (not waypoint marks)
        scenes = {(job.label, job.seed): job.scene for job in plan.jobs}
        mazes = maze_rows(rows, [scenes[(row.track, row.seed)] for row in rows])
        marks_table = write_maze_tables(mazes, out, header=plan.header)
        scored, points = maze_scored(rows, mazes), MAZE_POINTS
    else:
        marks_table = write_tables(rows, out, header=plan.header)
    tables = [out / "marks.csv", out / "marks.md"]
    students: list[StudentRow] = []
    students_table = ""
    if plan.submissions:
        students = student_rows(scored, plan.submissions, points)
        students_table = write_student_tables(students, plan.jobs, out, header=plan.header)
        tables += [out / "students.csv", out / "students.md"]
    where = write_where_table(rows, out)
    return GradeResult(tuple(rows), tuple(mazes), tuple(students), marks_table, students_table, tuple(tables),
                       elapsed, where)


def _maze_progress(progress: Progress, jobs: Sequence[TrackJob]) -> Progress:
    """``progress`` told each maze run's mark as its score (out of :data:`MAZE_POINTS`)."""
    scenes = {(job.label, job.seed): job.scene for job in jobs}

    def show(status: BatchStatus) -> None:
        row = status.row
        if row is not None:
            row = maze_scored([row], maze_rows([row], [scenes[(row.track, row.seed)]]))[0]
        progress(dataclasses.replace(status, row=row))
    return show


def describe_grading(request: GradeRequest, *, scenario: str, run: str,
                     submissions: Sequence[ProgramSubmission]) -> str:
    """The tables' first line: what was graded (challenge, scenario or programs, run
    description, tracks, seeds, generated tracks, time limits; for a maze how a run is marked)."""
    count = f"({len(submissions)} submission{'' if len(submissions) == 1 else 's'})"
    if submissions and isinstance(submissions[0], NodeSubmission):
        what = f"nodes {Path(request.nodes) / '*' / (request.entry_name or '(its Node class)')} {count}"
    elif submissions:
        what = f"programs {Path(request.programs) / '*' / request.entry_name} {count}"
    else:
        what = f"scenario {scenario}"
    parts = [f"challenge {request.challenge}", what, f"run description {run}",
             f"tracks {' '.join(request.tracks) if request.tracks else '-'}",
             f"seeds {request.seeds if request.tracks else '-'}", f"generated tracks {request.generate or '-'}",
             f"max time {request.run_time_limit:g} s sim", f"timeout {request.timeout:g} s wall"]
    if request.challenge == "maze":
        parts.append(MAZE_MARK_RULE)
    return "Graded: " + ", ".join(parts)


def check_grade_folder(out: Path, *, resume: bool) -> None:
    """Refuse a file, and a folder holding an earlier batch's runs unless ``resume``."""
    if out.exists() and not out.is_dir():
        raise GradeError(f"grade folder {out} is a file, not a folder: choose another with -o/--out")
    runs = out / "runs"
    earlier = sorted(p.name for p in runs.iterdir()) if runs.is_dir() else []
    if earlier and not resume:
        raise GradeError(f"grade folder {out} already holds {len(earlier)} run folder(s) of an earlier batch: "
                         f"choose another -o, remove it, or give --resume to keep its finished runs and run the rest")


def _check_sizes(submissions: Sequence[ProgramSubmission], cap: int = SUBMISSION_CAP) -> None:
    """Each submission travels to a worker for each run: one over ``cap`` bytes is refused."""
    for sub in submissions:
        if sub.missing():
            continue
        size = folder_size(sub.folder)
        if size > cap:
            raise GradeError(f"submission {sub.folder}: it holds {size / 1e6:.1f} MB of files, more than the "
                             f"{cap / 1e6:.1f} MB a submission may hold (each run sends it to a worker): remove "
                             "what the program does not need")


def _submissions(request: GradeRequest) -> list[ProgramSubmission]:
    if request.programs:
        return find_submissions(request.programs, request.entry_name)
    if request.nodes:
        return find_submissions(request.nodes, request.entry_name, option="--nodes", kind=NodeSubmission)
    return []


def _has_run(challenge: str) -> bool:
    from rob1a_interfaces.config import ConfigNotFound, resolve_config

    try:
        resolve_config("runs", challenge)
        return True
    except ConfigNotFound:
        return False
