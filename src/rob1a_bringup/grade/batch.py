"""Running a batch: each job of each submission a ``rob1a run`` in its own process, one row each.

Each run is fast lockstep and headless, with its own claimed ROS domain, several at once to
use every core. A run that hangs past its wall-clock budget or crashes is marked 0 with its
reason and the batch goes on; each run keeps its folder (bag, log, plot) under
``runs/[<student>/]<track>-seed<N>``.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import time
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor, as_completed
from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

import yaml

from rob1a_bringup.grade.jobs import TrackJob
from rob1a_bringup.grade.submissions import Submission
from rob1a_bringup.run.processes import stop_process
from rob1a_interfaces.children import ParentPipe, start_child
from rob1a_interfaces.ros.domain import claim_domain

__all__ = ["STOP_GRACE_S", "UNFINISHED", "GradeRow", "Progress", "run_batch", "run_folder", "scene_points"]

STOP_GRACE_S = 10.0
"""Wall seconds a hung ``rob1a run`` has after SIGTERM to write its folder, before SIGKILL."""
UNFINISHED = ("interrupted",)
"""Results of a run the grader stopped (a hung run, a Ctrl-C): ``--resume`` runs it again."""


@dataclass
class GradeRow:
    """One row of the marks table."""

    track: str
    seed: int
    result: str
    reason: str
    marks: dict[str, float] = field(default_factory=dict)
    score: float = 0.0
    points: float = 0.0
    sim_time: float | None = None
    wall_time: float = 0.0
    run_folder: str = ""
    student: str = ""
    counted: bool = True       # False: its marks do not count (a crash, a hung run, a program that did not end)

    @property
    def full(self) -> bool:
        return self.points > 0 and abs(self.score - self.points) < 1e-6


Progress = Callable[[int, int, GradeRow], None]
"""Told after each run: (runs done, runs in all, the row of the run that ended)."""


def run_folder(out: Path, job: TrackJob, student: str = "") -> Path:
    """Where one run's folder is: ``runs/[<student>/]<track>-seed<N>``."""
    runs = out / "runs" / student if student else out / "runs"
    return runs / f"{job.label}-seed{job.seed}"


def run_batch(jobs: Sequence[TrackJob], submissions: Sequence[Submission], *, run: str, out: Path, workers: int = 2,
              timeout: float = 300.0, extra: Sequence[str] = (), resume: bool = False,
              progress: Progress | None = None) -> list[GradeRow]:
    """Run every job of every submission, ``workers`` at a time; rows in submission then
    job order. A submission that cannot be run (``missing``) has no runs. With ``resume``,
    a run whose folder already holds a finished run's summary keeps it; any other is run
    (again)."""
    out.mkdir(parents=True, exist_ok=True)
    work_list = [(sub, job) for sub in submissions if not sub.missing() for job in jobs]
    rows: dict[int, GradeRow] = {}

    def work(index: int, sub: Submission, job: TrackJob) -> tuple[int, GradeRow]:
        try:
            return index, _run_one(job, sub, run=run, out=out, timeout=timeout, extra=extra, resume=resume)
        except Exception as exc:  # the batch goes on whatever happens to one run
            return index, GradeRow(job.label, job.seed, "crashed", f"grader error: {exc}",
                                   points=scene_points(job.scene), student=sub.student, counted=False)

    with ThreadPoolExecutor(max_workers=workers) as pool:
        futures = [pool.submit(work, i, sub, job) for i, (sub, job) in enumerate(work_list)]
        for done, future in enumerate(as_completed(futures), start=1):
            index, row = future.result()
            rows[index] = row
            if progress:
                progress(done, len(work_list), row)
    return [rows[i] for i in range(len(work_list))]


def _run_one(job: TrackJob, submission: Submission, *, run: str, out: Path, timeout: float,
             extra: Sequence[str], resume: bool = False) -> GradeRow:
    student = submission.student
    folder = run_folder(out, job, student)
    if resume and (folder / "summary.json").is_file():
        row = _row_from_summary(job, folder, wall=0.0, submission=submission)
        if row.result not in UNFINISHED:
            return row
    if folder.exists():
        shutil.rmtree(folder)  # an unfinished run of an earlier batch (--resume): run it again
    options = submission.run_options(out / "submissions" / student / folder.name)
    cmd = [sys.executable, "-m", "rob1a_bringup.cli", "run", "--scene", str(job.scene), *options,
           "--run", run, "--seed", str(job.seed), "--quiet", "-o", str(folder), *extra]
    # Each run claims its own ROS domain, held here for the run's life and handed to it:
    # runs and batches side by side never share one. The run dies with the grader.
    claim = claim_domain(use_exported=False)
    env = claim.pass_to(dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST"))
    started = time.monotonic()
    pipe = ParentPipe()
    try:
        proc = start_child(cmd, pipe=pipe, pass_fds=() if claim.fd is None else (claim.fd,), env=env,
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, stdin=subprocess.DEVNULL)
        try:
            # communicate() reads both pipes to the end: a chatty run never blocks on a full pipe
            stdout, stderr = proc.communicate(timeout=timeout)
        except subprocess.TimeoutExpired:
            stop_process(proc, STOP_GRACE_S)
            return GradeRow(job.label, job.seed, "hung", f"no result within {timeout:g} s wall: stopped",
                            wall_time=timeout, run_folder=str(folder), points=scene_points(job.scene),
                            student=student, counted=False)
    finally:
        pipe.close()
        claim.release()
    wall = time.monotonic() - started
    if not (folder / "summary.json").exists():
        lines = [line for line in (stderr or stdout).splitlines() if line.strip()]
        return GradeRow(job.label, job.seed, "crashed", f"exit code {proc.returncode}: "
                        f"{lines[-1] if lines else 'no output'}", wall_time=wall, run_folder=str(folder),
                        points=scene_points(job.scene), student=student, counted=False)
    row = _row_from_summary(job, folder, wall=wall, submission=submission)
    if proc.returncode < 0:
        # rob1a run itself must always end with an exit code, never by a signal (an abort at exit)
        row.reason += f"; rob1a run then died by signal {-proc.returncode}"
    return row


def _row_from_summary(job: TrackJob, folder: Path, *, wall: float, submission: Submission) -> GradeRow:
    s = json.loads((folder / "summary.json").read_text())
    row = GradeRow(track=job.label, seed=job.seed, result=s["result"], reason=s.get("reason", ""),
                   marks=s.get("marks", {}), score=float(s.get("score") or 0.0),
                   points=float(s.get("points") or scene_points(job.scene)), sim_time=s.get("sim_time_s"),
                   wall_time=wall, run_folder=str(folder), student=submission.student,
                   counted=submission.counts(s["result"]))
    if not row.counted and row.score:
        row.reason += f" (the robot had {row.score:.2f} / {row.points:g} then: not counted)"
        row.score = 0.0
    return row


def scene_points(scene: Path) -> float:
    """The marks a scene's waypoints are worth in all (its ``points``; 0 when it says none)."""
    try:
        return float(yaml.safe_load(scene.read_text()).get("points", 0.0))
    except Exception:
        return 0.0
