"""``rob1a grade``: a batch of runs marked, from the command line (the batch itself is
:mod:`rob1a_bringup.grade`)."""

from __future__ import annotations

import argparse
import sys

__all__ = ["add_grade_arguments", "grade_command"]


def add_grade_arguments(sub) -> None:
    """The ``grade`` sub-command and its options."""
    grade = sub.add_parser("grade", help="mark a scenario over tracks x seeds, in parallel")
    grade.add_argument("--challenge", choices=("qualify1", "qualify2", "lite", "advanced", "maze"), required=True,
                       help="maze: exit reached, time to the exit and collisions per run (P3-DX, report 002)")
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



def grade_command(args: argparse.Namespace) -> int:
    from rob1a_bringup.grade.grader import main_grade
    from rob1a_interfaces.errors import Rob1aError

    if args.jobs is not None and args.jobs < 1:
        print(f"rob1a grade: error: --jobs must be >= 1, got {args.jobs}", file=sys.stderr)
        return 2
    try:
        return main_grade(args)
    except Rob1aError as exc:
        print(f"rob1a grade: error: {exc}", file=sys.stderr)
        return 2


