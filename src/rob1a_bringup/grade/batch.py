"""Running a batch on Dask: a job per run of each submission, one row each.

Every run is a :class:`~rob1a_bringup.grade.travel.RunJob` made here and sent to a warm
worker (:mod:`rob1a_bringup.grade.worker`) of the batch's cluster
(:mod:`rob1a_bringup.grade.cluster`: a running one with ``scheduler``, else a local one), the
same code path either way. A submission is packed once and sent with each of its jobs. What a job gives back is written into its run folder here,
``runs/[<student>/]<track>-seed<N>`` (summary.json, run.log, trajectory.csv, the program's
log; the bag and plot.png too with ``keep_runs``, else they stay on the worker, at the row's
``where``). Rows come back by their job's index: a job Dask runs again after its worker
died still gives one row, and a job whose workers kept dying is a row that says so.
"""

from __future__ import annotations

import json
import queue
import shutil
import time
import uuid
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Sequence

import yaml

from rob1a_bringup.grade.identity import rob1a_identity
from rob1a_bringup.grade.jobs import TrackJob, longest_first
from rob1a_bringup.grade.submissions import Submission
from rob1a_bringup.grade.travel import JobResult, RunJob, pack_folder, unpack_folder

__all__ = ["UNFINISHED", "BatchInterrupted", "BatchSettings", "BatchStatus", "GradeRow", "Progress", "run_batch",
           "run_folder", "scene_points"]

UNFINISHED = ("interrupted", "hung")
"""Results of a run that was stopped before its end (a Ctrl-C, a hung run): ``--resume`` runs it again."""


@dataclass
class GradeRow:
    """One row of the marks table (``wall_time``, ``host`` and ``where`` go to where.csv only)."""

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
    host: str = ""             # the worker's host that made the run ("" for a run kept by --resume)
    where: str = ""            # the run's folder on that host (its bag, unless --keep-runs)

    @property
    def full(self) -> bool:
        return self.points > 0 and abs(self.score - self.points) < 1e-6


@dataclass(frozen=True)
class BatchSettings:
    """How a batch runs: the ``run`` description, ``max_time`` sim seconds and ``timeout``
    wall seconds per run, into ``out``; on the cluster at ``scheduler`` (""; a local one of
    ``workers`` processes); ``resume`` keeps finished runs in ``out``; ``plots`` draws each
    run's plot; ``keep_runs`` brings each run's bag and plot back; ``markers``: the sim's
    marker topics in each run."""

    run: str
    out: Path
    challenge: str
    max_time: float = 600.0
    timeout: float = 300.0
    workers: int = 2
    scheduler: str = ""
    resume: bool = False
    plots: bool = False
    keep_runs: bool = False
    markers: bool = False


@dataclass(frozen=True)
class BatchStatus:
    """The batch at a glance: runs in all, done (of which ``kept`` from an earlier batch by
    ``--resume``, ``failed``: did not count), running, per worker host the runs it made, the
    row that just ended (None: a run started or the cluster is ready), the cluster's
    dashboard ("" without one), its workers, wall seconds since the cluster was ready."""

    total: int
    done: int
    kept: int
    running: int
    failed: int
    hosts: dict[str, int]
    row: GradeRow | None
    dashboard: str
    workers: int
    elapsed: float

    @property
    def left(self) -> int:
        """Runs neither done nor running."""
        return max(0, self.total - self.done - self.running)


Progress = Callable[[BatchStatus], None]
"""Told when the cluster is ready, when a run starts and after each run (from the grader's thread)."""


class BatchInterrupted(Exception):
    """Ctrl-C during a batch: the runs not done were cancelled; ``rows`` are those that ended."""

    def __init__(self, rows: list[GradeRow], total: int) -> None:
        super().__init__(f"interrupted: {len(rows)} of {total} runs done")
        self.rows = rows
        self.total = total


def run_folder(out: Path, job: TrackJob, student: str = "") -> Path:
    """Where one run's folder is: ``runs/[<student>/]<track>-seed<N>``."""
    runs = out / "runs" / student if student else out / "runs"
    return runs / f"{job.label}-seed{job.seed}"


def run_batch(jobs: Sequence[TrackJob], submissions: Sequence[Submission], settings: BatchSettings, *,
              progress: Progress | None = None) -> list[GradeRow]:
    """Run every job of every submission; rows in submission then job order. A submission
    that cannot be run (``missing``) has no runs. With ``resume``, a run whose folder
    already holds a finished run's summary keeps it; any other is run (again). A submission
    over the cap is a GradeError before any run; Ctrl-C is :class:`BatchInterrupted`."""
    settings.out.mkdir(parents=True, exist_ok=True)
    work_list = [(sub, job) for sub in submissions if not sub.missing() for job in jobs]
    rows: dict[int, GradeRow] = {}
    todo = []
    for index, (sub, job) in enumerate(work_list):
        kept = _kept_row(job, sub, settings.out) if settings.resume else None
        if kept is not None:
            rows[index] = kept
        else:
            todo.append(index)
    if todo:
        packs = _packs([sub for sub in submissions if not sub.missing()])
        batch = f"{settings.out.resolve().name}-{uuid.uuid4().hex[:8]}"
        specs = {i: _job(i, work_list[i][0], work_list[i][1], settings, packs, batch) for i in todo}
        _run_on_cluster(specs, work_list, rows, settings, progress)
    return [rows[i] for i in range(len(work_list))]


def _packs(submissions: Sequence[Submission]) -> dict[str, bytes]:
    """Each submission's folder packed once, for all its runs (a scenario has none; the size
    cap was checked when the batch was planned)."""
    packs: dict[str, bytes] = {}
    for sub in submissions:
        folder = getattr(sub, "folder", None)
        packs[sub.student] = pack_folder(folder) if folder else b""
    return packs


def _job(index: int, sub: Submission, job: TrackJob, settings: BatchSettings, packs: dict[str, bytes],
         batch: str) -> RunJob:
    kind = getattr(sub, "RUN_OPTION", "--scenario").removeprefix("--")
    return RunJob(index=index, student=sub.student, track=job.label, seed=job.seed, challenge=settings.challenge,
                  generated=job.generated, scene_name=job.scene.name,
                  scene_text="" if job.generated else job.scene.read_text(), kind=kind,
                  scenario=getattr(sub, "scenario", ""), entry=getattr(sub, "entry", ""), files=packs[sub.student],
                  run=settings.run, max_time=settings.max_time, timeout=settings.timeout, plots=settings.plots,
                  keep_runs=settings.keep_runs, markers=settings.markers, batch=batch, identity=rob1a_identity())


def _run_on_cluster(specs: dict[int, RunJob], work_list: list[tuple[Submission, TrackJob]],
                    rows: dict[int, GradeRow], settings: BatchSettings, progress: Progress | None) -> None:
    """Submit ``specs`` to the batch's cluster and fill ``rows`` as they come back."""
    from rob1a_bringup.grade.cluster import grading_cluster
    from rob1a_bringup.grade.worker import STARTED_TOPIC, run_job

    with grading_cluster(settings.scheduler, settings.workers) as cluster:
        client = cluster.client
        events: queue.Queue[tuple[str, Any]] = queue.Queue()
        client.subscribe_topic(STARTED_TOPIC, lambda event: events.put(("started", event[1])))
        futures = {}
        order = longest_first({index: work_list[index][1].route_m for index in specs})
        for rank, index in enumerate(order):
            spec = specs[index]
            # The longest runs first (Dask starts the highest priority first), so the
            # workers run out of work close together, not one waiting on a long last run.
            future = client.submit(run_job, spec, key=f"rob1a-run-{spec.batch}-{index}", pure=False,
                                   priority=len(order) - rank)
            future.add_done_callback(lambda f, i=index: events.put(("done", i)))
            futures[index] = future
        tally = _Tally(len(work_list), len(rows), cluster.dashboard, len(cluster.workers), progress)
        tally.tell(None)
        try:
            pending = set(futures)
            while pending:
                try:
                    kind, item = events.get(timeout=0.5)
                except queue.Empty:
                    continue
                if kind == "started" and item["index"] in pending:
                    tally.started(item["index"], item["host"])
                elif kind == "done" and item in pending:
                    pending.discard(item)
                    sub, job = work_list[item]
                    rows[item] = _collect(futures[item], job, sub, settings)
                    tally.ended(item, rows[item])
        except KeyboardInterrupt:
            client.cancel(list(futures.values()), force=True)
            raise BatchInterrupted([rows[i] for i in sorted(rows)], len(work_list)) from None
        finally:
            client.unsubscribe_topic(STARTED_TOPIC)


class _Tally:
    """The counts :class:`BatchStatus` reports, kept as runs start and end."""

    def __init__(self, total: int, done: int, dashboard: str, workers: int, progress: Progress | None) -> None:
        self.total, self.done, self.kept, self.failed = total, done, done, 0
        self.running: dict[int, str] = {}
        self.hosts: Counter[str] = Counter()
        self.dashboard, self.workers, self.progress = dashboard, workers, progress
        self.start = time.monotonic()

    def started(self, index: int, host: str) -> None:
        self.running[index] = host
        self.tell(None)

    def ended(self, index: int, row: GradeRow) -> None:
        self.running.pop(index, None)
        self.done += 1
        self.failed += not row.counted
        self.hosts[row.host or "?"] += 1
        self.tell(row)

    def tell(self, row: GradeRow | None) -> None:
        if self.progress is not None:
            self.progress(BatchStatus(self.total, self.done, self.kept, len(self.running), self.failed, dict(self.hosts), row,
                                      self.dashboard, self.workers, time.monotonic() - self.start))


def _collect(future: Any, job: TrackJob, sub: Submission, settings: BatchSettings) -> GradeRow:
    """The row of a finished job; its files written into its run folder here."""
    from distributed import KilledWorker

    folder = run_folder(settings.out, job, sub.student)
    if folder.exists():
        shutil.rmtree(folder)  # an unfinished run of an earlier batch (--resume): replaced
    points = scene_points(job.scene)
    try:
        result: JobResult = future.result()
    except KilledWorker as exc:
        return GradeRow(job.label, job.seed, "crashed", f"the workers running it died ({_short(exc)})",
                        points=points, student=sub.student, counted=False)
    except Exception as exc:  # the batch goes on whatever happens to one run
        return GradeRow(job.label, job.seed, "crashed", f"grader error: {type(exc).__name__}: {_short(exc)}",
                        points=points, student=sub.student, counted=False)
    unpack_folder(result.files, folder)
    unpack_folder(result.kept, folder)
    if result.summary is None:
        return GradeRow(job.label, job.seed, "crashed", result.problem, wall_time=result.wall_time,
                        run_folder=str(folder), points=points, student=sub.student, counted=False,
                        host=result.host, where=result.where)
    row = _row_from_summary(job, folder, wall=result.wall_time, submission=sub)
    row.host, row.where = result.host, result.where
    return row


def _kept_row(job: TrackJob, sub: Submission, out: Path) -> GradeRow | None:
    """The row of a run an earlier batch finished in ``out`` (``--resume``), else None."""
    folder = run_folder(out, job, sub.student)
    if not (folder / "summary.json").is_file():
        return None
    row = _row_from_summary(job, folder, wall=0.0, submission=sub)
    return None if row.result in UNFINISHED else row


def _row_from_summary(job: TrackJob, folder: Path, *, wall: float, submission: Submission) -> GradeRow:
    s = json.loads((folder / "summary.json").read_text())
    row = GradeRow(track=job.label, seed=job.seed, result=s["result"], reason=s.get("reason", ""),
                   marks=s.get("marks", {}), score=float(s.get("score") or 0.0),
                   points=float(s.get("points") or scene_points(job.scene)), sim_time=s.get("sim_time_s"),
                   wall_time=wall, run_folder=str(folder), student=submission.student,
                   counted=submission.counts(s["result"]) and s["result"] not in UNFINISHED)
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


def _short(exc: BaseException) -> str:
    text = str(exc).strip() or type(exc).__name__
    return text.splitlines()[0][:200]

