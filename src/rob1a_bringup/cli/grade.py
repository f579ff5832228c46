"""``rob1a grade``: a batch of runs marked, from the command line (the batch itself is
:mod:`rob1a_bringup.grade`)."""

from __future__ import annotations

import argparse
import logging
import sys
from collections import Counter
from pathlib import Path
from typing import TYPE_CHECKING, TextIO

from rob1a_bringup.grade.request import CHALLENGES

if TYPE_CHECKING:
    from rob1a_bringup.grade import GradeRequest
    from rob1a_bringup.grade.batch import BatchStatus

__all__ = ["add_grade_arguments", "grade_command", "grade_request_from_args"]


def add_grade_arguments(sub) -> None:
    """The ``grade`` sub-command and its options."""
    grade = sub.add_parser("grade", help="mark a scenario over tracks x seeds, in parallel")
    grade.add_argument("--challenge", choices=CHALLENGES, required=True,
                       help="maze: exit reached, time to the exit, collisions and a mark per run (P3-DX, report 002)")
    grade.add_argument("--tracks", nargs="*", help="shipped track names or scene files (e.g. lite1 lite2 lite3)")
    grade.add_argument("--seeds", default="0", help="sim seeds for the given tracks, e.g. 0,1,5-9 (default 0)")
    grade.add_argument("--generate", help="also generate tracks from these seeds, e.g. 100-119 (the sim "
                       "seed of each run is the track's seed)")
    grade.add_argument("--scenario", help="scenario (default: the challenge's reference scenario)")
    grade.add_argument("--programs", metavar="FOLDER", help="grade the students' programs instead: one "
                       "sub-folder per student, with the main program (--entry) and its own modules")
    grade.add_argument("--nodes", metavar="FOLDER", help="grade the students' rclpy controller nodes instead: "
                       "one sub-folder per student, each run with rob1a run --node (docs/own_controller.md)")
    grade.add_argument("--entry", metavar="NAME.py", help="the main program's file name in each submission "
                       "(default <challenge>.py, e.g. lite.py); with --nodes file.py[:Class] (default: the "
                       "folder's one Node class)")
    grade.add_argument("--run", help="run description (default: program with --programs, node with --nodes, else the "
                       "challenge's, else lab)")
    grade.add_argument("--max-time", type=float, help="sim seconds before a run is stopped (default 600)")
    grade.add_argument("--jobs", type=int, help="runs at a time on this machine: the local cluster's worker "
                       "processes (default: one per core)")
    grade.add_argument("--scheduler", metavar="tcp://HOST:PORT", help="run the batch on this running Dask cluster "
                       "(dask scheduler + dask worker on each machine, or a scheduler file's path); default: a "
                       "local cluster of --jobs workers (docs/running.md)")
    grade.add_argument("--plots", action="store_true", help="draw each run's plot.png (about 0.35 s of CPU a run; "
                       "default: none, rob1a plot draws one from a kept bag)")
    grade.add_argument("--keep-runs", action="store_true", help="bring each run's bag (and plot) back from its "
                       "worker into runs/ (default: they stay on the worker, where.csv says where)")
    grade.add_argument("--markers", action="store_true", help="the sim publishes markers/world and markers/robot "
                       "for ROS viewers in each run (default: not, no mark depends on them; about 4 %% of a lite "
                       "run's CPU)")
    grade.add_argument("--timeout", type=float, default=300.0, help="wall seconds before a run counts as hung")
    grade.add_argument("-o", "--out", default="grades", help="folder for marks.csv, marks.md and the runs")
    grade.add_argument("--resume", action="store_true", help="the -o folder holds an earlier batch: keep its "
                       "finished runs, run the others (without it such a folder is refused)")


def grade_request_from_args(args: argparse.Namespace) -> GradeRequest:
    """The :class:`~rob1a_bringup.grade.GradeRequest` of ``rob1a grade``'s arguments
    (checked as it is built: a bad value raises GradeError)."""
    from rob1a_bringup.grade import GradeRequest

    return GradeRequest(challenge=args.challenge, tracks=tuple(args.tracks or ()), seeds=args.seeds,
                        generate=args.generate or "", scenario=args.scenario or "", programs=args.programs or "",
                        nodes=args.nodes or "", entry=args.entry or "", run=args.run or "", max_time=args.max_time,
                        jobs=args.jobs, timeout=args.timeout, out=Path(args.out), resume=args.resume,
                        scheduler=args.scheduler or "", plots=args.plots, keep_runs=args.keep_runs,
                        markers=args.markers)


def grade_command(args: argparse.Namespace) -> int:
    """``rob1a grade``: the header and the progress on stderr, the tables on stdout; a bad
    input (or a cluster that cannot run the batch) is one line and exit code 2; Ctrl-C keeps
    the runs that ended, says how to resume and exits 130."""
    from rob1a_bringup.grade import grade_plan, plan_grading
    from rob1a_bringup.grade.grading import GradingInterrupted
    from rob1a_interfaces.errors import Rob1aError

    logging.getLogger("distributed").setLevel(logging.CRITICAL)   # the grader says what went wrong, in one line
    shown = _BatchProgress(sys.stderr)
    try:
        plan = plan_grading(grade_request_from_args(args))
        where = f"on {args.scheduler}" if args.scheduler else f"{plan.workers} at a time"
        print(f"{plan.header}\n{plan.total} runs, {where} -> {plan.request.out}", file=sys.stderr)
        result = grade_plan(plan, progress=shown)
    except Rob1aError as exc:
        shown.close()
        print(f"rob1a grade: error: {exc}", file=sys.stderr)
        return 2
    except GradingInterrupted as stopped:
        shown.close()
        print(f"rob1a grade: interrupted: {len(stopped.result.rows)} of {stopped.total} runs done, in "
              f"{', '.join(str(t) for t in stopped.result.tables)}; run the same command with --resume to run the "
              "rest", file=sys.stderr)
        return 130
    shown.close()
    print(plan.header + "\n")
    print(result.marks_table)
    if result.students_table:
        print("\n" + result.students_table)
    hosts = Counter(row.host for row in result.rows if row.host)
    print(f"\n{len(result.rows)} runs in {result.elapsed:.1f} s wall"
          + (f" (runs per worker host: {', '.join(f'{h} {n}' for h, n in sorted(hosts.items()))})" if hosts else "")
          + f"; tables: {', '.join(str(t) for t in result.tables)}; wall times and hosts: {result.where}")
    return 0


class _BatchProgress:
    """The batch at a glance on ``stream`` (rich): on a terminal a live bar with done /
    running / failed / left, runs per minute, the ETA and the runs per worker host; elsewhere
    (a log file) a line per run that ended. The dashboard's address once, when there is one."""

    def __init__(self, stream: TextIO) -> None:
        from rich.console import Console

        self.console = Console(file=stream, highlight=False, soft_wrap=True)
        self.live = None
        self.task = None
        self.dashboard_said = False

    def __call__(self, status: BatchStatus) -> None:
        if status.dashboard and not self.dashboard_said:
            self.console.print(f"Dask dashboard: {status.dashboard}")
            self.dashboard_said = True
        counts = _counts(status)
        if self.console.is_terminal:
            self._redraw(status, counts)
        elif status.row is not None:
            row = status.row
            who = f"{row.student}: " if row.student else ""
            self.console.print(f"{status.done}/{status.total}  {counts}  {who}{row.track} seed {row.seed}: "
                               f"{row.score:.2f}/{row.points:g} {row.result}" + (f" [{row.host}]" if row.host else ""))

    def _redraw(self, status: BatchStatus, counts: str) -> None:
        from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn

        if self.live is None:
            self.live = Progress(TextColumn("grading"), BarColumn(), MofNCompleteColumn(),
                                 TextColumn("{task.fields[counts]}"), console=self.console)
            self.live.start()
            self.task = self.live.add_task("grading", total=status.total, counts="")
        hosts = ", ".join(f"{host} {n}" for host, n in sorted(status.hosts.items()))
        assert self.task is not None
        self.live.update(self.task, completed=status.done, counts=counts + (f"  runs per host: {hosts}" if hosts else ""))

    def close(self) -> None:
        if self.live is not None:
            self.live.stop()
            self.live = None


def _counts(status: BatchStatus) -> str:
    """``running R, failed F, left L, N runs/min, ETA M s`` of a batch."""
    made = status.done - status.kept
    rate = 60.0 * made / status.elapsed if status.elapsed > 0 and made else 0.0
    eta = f"ETA {60.0 * (status.left + status.running) / rate:.0f} s" if rate else "ETA -"
    return f"running {status.running}, failed {status.failed}, left {status.left}, {rate:.1f} runs/min, {eta}"
