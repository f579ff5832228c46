"""``rob1a grade``: a batch of runs marked, from the command line (the batch itself is
:mod:`rob1a_bringup.grade`)."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import TYPE_CHECKING, TextIO

from rob1a_bringup.grade.request import CHALLENGES

if TYPE_CHECKING:
    from rob1a_bringup.grade import GradeRequest, GradeRow, Progress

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
    grade.add_argument("--jobs", type=int, help="runs at a time (default: one per core)")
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
                        jobs=args.jobs, timeout=args.timeout, out=Path(args.out), resume=args.resume)


def grade_command(args: argparse.Namespace) -> int:
    """``rob1a grade``: the header and the progress on stderr, the tables on stdout; a bad
    input is one line and exit code 2."""
    from rob1a_bringup.grade import grade_plan, plan_grading
    from rob1a_interfaces.errors import Rob1aError

    try:
        plan = plan_grading(grade_request_from_args(args))
        print(f"{plan.header}\n{plan.total} runs, {plan.workers} at a time -> {plan.request.out}", file=sys.stderr)
        result = grade_plan(plan, progress=_progress_bar(sys.stderr))
    except Rob1aError as exc:
        print(f"rob1a grade: error: {exc}", file=sys.stderr)
        return 2
    print(plan.header + "\n")
    print(result.marks_table)
    if result.students_table:
        print("\n" + result.students_table)
    print(f"\n{len(result.rows)} runs in {result.elapsed:.1f} s wall; tables: "
          f"{', '.join(str(t) for t in result.tables)}")
    return 0


def _progress_bar(stream: TextIO) -> Progress:
    """A progress bar on ``stream``: redrawn in place on a terminal, a line per run otherwise."""
    start = time.monotonic()

    def show(done: int, total: int, row: GradeRow) -> None:
        width = 30
        filled = int(width * done / total)
        elapsed = time.monotonic() - start
        who = f"{row.student}: " if row.student else ""
        line = (f"[{'#' * filled}{'.' * (width - filled)}] {done}/{total}  {elapsed:5.0f} s  "
                f"{who}{row.track} seed {row.seed}: {row.score:.2f}/{row.points:g} {row.result}")
        if stream.isatty():
            stream.write("\r" + line[:120].ljust(120))
            if done == total:
                stream.write("\n")
        else:
            stream.write(line + "\n")
        stream.flush()
    return show
