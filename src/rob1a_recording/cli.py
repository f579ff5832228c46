"""Commands: ``rob1a record``, ``rob1a bag info|repair``, ``rob1a plot``.

Each ``main_*(argv)`` takes the arguments after the command word and returns the exit
code: 0 on success, 2 with one line on stderr for bad input (missing bag, not a bag, bad
option), never a traceback. Only ``main_record`` imports rclpy (lazily).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import NoReturn, Sequence

from rob1a_interfaces.errors import Rob1aError
from rob1a_recording.errors import RecordingError

__all__ = ["main", "main_bag", "main_plot", "main_record"]


class _Parser(argparse.ArgumentParser):
    """argparse that reports a usage error in one line and exits 2."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def _stdout_closed() -> int:
    """``rob1a bag info x | head``: the reader went away; stop quietly, as other tools do."""
    import os

    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, sys.stdout.fileno())
    return 0


def _fail(prog: str, exc: BaseException) -> int:
    print(f"{prog}: error: {exc}", file=sys.stderr)
    return 2


def _split_ros_args(argv: Sequence[str]) -> tuple[list[str], list[str]]:
    argv = list(argv)
    if "--ros-args" in argv:
        i = argv.index("--ros-args")
        return argv[:i], argv[i:]
    return argv, []


def main_record(argv: Sequence[str] | None = None) -> int:
    """``rob1a record [--output DIR] [--topics T ...] [--meta KEY=VALUE ...] [--ros-args ...]``."""
    prog = "rob1a record"
    own, ros_args = _split_ros_args(sys.argv[1:] if argv is None else argv)
    parser = _Parser(prog=prog, description="Record topics into a rosbag2 MCAP bag until Ctrl-C or SIGTERM "
                     "(as ros2 bag record). Arguments after --ros-args go to the node.")
    parser.add_argument("-o", "--output", default="", help="bag folder to create (default rob1a_<date>-<time>)")
    parser.add_argument("--topics", nargs="+", metavar="TOPIC", help="record only these topics (default: all)")
    parser.add_argument("--meta", action="append", default=[], metavar="KEY=VALUE",
                        help="run metadata stored in the bag, e.g. --meta scene=basic --meta seed=3")
    parser.add_argument("--scene", help="shorthand for --meta scene=SCENE (the plot draws its walls)")
    parser.add_argument("--wall-time", action="store_true", help="log times from the wall clock, not /clock")
    parser.add_argument("--flush-period", type=float, help="wall seconds between chunk flushes (default 0.5)")
    parser.add_argument("--compression", choices=("zstd", "lz4", "none"))
    args = parser.parse_args(own)
    meta = {}
    for item in args.meta:
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            parser.error(f"argument --meta: expected KEY=VALUE, got {item!r}")
        meta[key.strip()] = value.strip()
    if args.scene:
        meta["scene"] = args.scene
    if args.flush_period is not None and not 0.01 <= args.flush_period <= 1.0:
        parser.error(f"argument --flush-period: must be in [0.01, 1] s, got {args.flush_period:g}")
    from rob1a_recording.recorder_main import run_recorder
    from rob1a_recording.recorder_options import RecorderOptions

    options = RecorderOptions(output=args.output, topics=args.topics, run_metadata=meta or None,
                              flush_period=args.flush_period, compression=args.compression,
                              use_sim_time=False if args.wall_time else None)
    return run_recorder(prog, ["rob1a-record", *ros_args], options)


def main_bag(argv: Sequence[str] | None = None) -> int:
    """``rob1a bag info <bag>`` / ``rob1a bag repair <bag>``."""
    prog = "rob1a bag"
    parser = _Parser(prog=prog, description="Inspect or repair a rosbag2 MCAP bag.")
    sub = parser.add_subparsers(dest="action", required=True, parser_class=_Parser)
    info = sub.add_parser("info", help="duration, times, messages and topics (also of a killed bag)")
    info.add_argument("bag", help="bag folder (or its .mcap file)")
    repair = sub.add_parser("repair", help="complete a bag whose recorder was killed")
    repair.add_argument("bag", help="bag folder (or its .mcap file)")
    args = parser.parse_args(sys.argv[1:] if argv is None else list(argv))
    from rob1a_recording.bag_info import format_bag_info
    from rob1a_recording.bag_reader import read_bag_info
    from rob1a_recording.repair import repair_bag

    try:
        if args.action == "info":
            print(format_bag_info(read_bag_info(args.bag)))
        else:
            print(repair_bag(args.bag).describe())
        sys.stdout.flush()
    except BrokenPipeError:
        return _stdout_closed()
    except (RecordingError, OSError) as exc:
        return _fail(f"{prog} {args.action}", exc)
    return 0


def main_plot(argv: Sequence[str] | None = None) -> int:
    """``rob1a plot <bag> [-o out.png] [--csv out.csv] [--scene S] [--json]``."""
    prog = "rob1a plot"
    parser = _Parser(prog=prog, description="Plot a recorded run (walls, waypoints, trajectory by task, "
                     "collisions), write its trajectory CSV and print its summary.")
    parser.add_argument("bag", help="bag folder (or its .mcap file)")
    parser.add_argument("-o", "--output", help="PNG to write (default <bag>/plot.png)")
    parser.add_argument("--csv", help="trajectory CSV to write (default <bag>/trajectory.csv)")
    parser.add_argument("--no-csv", action="store_true", help="do not write the CSV")
    parser.add_argument("--scene", help="scene name or file to draw (default: the one stored in the bag)")
    parser.add_argument("--namespace", default="", help="robot namespace of the topics (default none)")
    parser.add_argument("--json", action="store_true", help="print the summary as JSON")
    args = parser.parse_args(sys.argv[1:] if argv is None else list(argv))
    from rob1a_recording.bag_reader import locate_bag
    from rob1a_recording.plot import plot_run
    from rob1a_recording.run_summary import load_run, summarize_run, write_trajectory_csv

    try:
        loc = locate_bag(args.bag)
        run = load_run(args.bag, namespace=args.namespace)
        png = Path(args.output) if args.output else loc.folder / "plot.png"
        plot_run(run, png, scene=args.scene)
        csv_path = None
        if not args.no_csv:
            csv_path = write_trajectory_csv(run, Path(args.csv) if args.csv else loc.folder / "trajectory.csv")
        summary = summarize_run(run)
    except (Rob1aError, OSError) as exc:  # BagError, ConfigError (bad --scene), unwritable output
        return _fail(prog, exc)
    try:
        print(json.dumps(summary, indent=2) if args.json else _summary_text(summary))
        sys.stdout.flush()
    except BrokenPipeError:
        return _stdout_closed()
    print(f"wrote {png}" + (f" and {csv_path}" if csv_path else ""), file=sys.stderr)
    return 0


def _summary_text(s: dict) -> str:
    from rob1a_recording.run_summary import marks_text

    lines = [f"run {s['bag']}" + ("" if s["complete"] else " (incomplete bag: up to its last chunk)")]
    lines.append(f"  scene            {s['scene'] or 'unknown'}" + (f", robot {s['robot']}" if s["robot"] else "")
                 + (f", seed {s['seed']}" if s["seed"] is not None else ""))
    lines.append(f"  sim duration     {s['sim_duration_s']:.2f} s")
    lines.append(f"  distance         {s['distance_m']:.3f} m (ground truth), average speed "
                 f"{s['average_speed_m_s']:.3f} m/s")
    if s["collisions"] is not None:
        times = ", ".join(f"{t:.2f}" for t in s["collision_times_s"])
        lines.append(f"  collisions       {s['collisions']}" + (f" (at {times} s)" if times else ""))
    if s["control_state"]:
        cs = s["control_state"]
        lines.append(f"  control state    {cs['index']} {cs['task']} {cs['state']}".rstrip())
    if s["control_result"]:
        r = s["control_result"]
        lines.append(f"  control result   {r.get('result', '?')}" + (f": {r['reason']}" if r.get("reason") else ""))
    marks = marks_text(s["marks"])
    if marks:
        lines.append(f"  marks            {marks}")
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m rob1a_recording record|bag|plot ...`` (what ``rob1a`` wires in)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    commands = {"record": main_record, "bag": main_bag, "plot": main_plot}
    if not argv or argv[0] not in commands:
        got = repr(argv[0]) if argv else "nothing"
        print(f"rob1a: error: expected a command ({', '.join(commands)}), got {got}", file=sys.stderr)
        return 2
    return commands[argv[0]](argv[1:])
