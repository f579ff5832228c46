"""``rob1a grade``: the lab's automatic marking, in batch.

Runs a scenario, or every student's submitted program (``--programs FOLDER``, one
sub-folder per student), over a set of tracks x seeds, each run a ``rob1a run`` in its own
process (fast lockstep, headless, its own claimed ROS domain), several at once to use every
core. A run that hangs past its wall-clock budget or crashes is marked 0 with its reason and
the batch goes on. Writes ``marks.csv`` and ``marks.md`` (one row per run: track, seed,
marks per waypoint, score, time, result) and keeps each run's folder (bag, log, plot); with
``--programs`` also ``students.csv`` and ``students.md`` (one row per student).

What is graded is a :class:`Submission`: how a run of it is made (the ``rob1a run``
options, a private copy of a program's folder) and which results count. The reference
scenario (:class:`ScenarioSubmission`) and a student's program (:class:`ProgramSubmission`)
are the two kinds today; another (a student's node) is one more small class.
"""

from __future__ import annotations

import csv
import json
import math
import os
import shutil
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor, as_completed
from dataclasses import dataclass, field
from pathlib import Path
from typing import ClassVar, Protocol, Sequence

import yaml

from rob1a_bringup.run.output_folder import make_output_folder
from rob1a_bringup.run.processes import stop_process
from rob1a_bringup.run.seeds import parse_seed_range
from rob1a_interfaces.children import ParentPipe, start_child
from rob1a_interfaces.errors import Rob1aError
from rob1a_interfaces.ros.domain import claim_domain

__all__ = ["GradeError", "GradeRow", "ProgramSubmission", "ScenarioSubmission", "StudentRow", "Submission",
           "find_submissions", "students_markdown", "write_student_tables",
           "TrackJob", "grade", "main_grade", "student_rows"]


STOP_GRACE_S = 10.0
"""Wall seconds a hung ``rob1a run`` has after SIGTERM to write its folder, before SIGKILL."""
UNFINISHED = ("interrupted",)
"""Results of a run the grader stopped (a hung run, a Ctrl-C): ``--resume`` runs it again."""


class GradeError(Rob1aError):
    """Bad grader input (unknown challenge, track, scenario, run description, programs folder)."""


# -- what is graded -------------------------------------------------------------------------


class Submission(Protocol):
    """One thing to grade: the reference scenario, or one student's program."""

    @property
    def student(self) -> str:
        """The student's name (their folder), "" for the reference scenario."""
        ...

    def missing(self) -> str:
        """Why it cannot be run at all ("no lite.py"), "" when it can."""
        ...

    def run_options(self, private: Path) -> list[str]:
        """The ``rob1a run`` options of one run; ``private`` is this run's own folder for a
        copy of the submission (made here, fresh)."""
        ...

    def counts(self, result: str) -> bool:
        """True when a run with this result keeps its marks (else it is marked 0)."""
        ...


@dataclass(frozen=True)
class ScenarioSubmission:
    """A scenario of the control node (the challenge's reference): every result keeps its marks."""

    scenario: str
    student: str = ""

    def missing(self) -> str:
        return ""

    def run_options(self, private: Path) -> list[str]:
        return ["--scenario", self.scenario]

    def counts(self, result: str) -> bool:
        return True


@dataclass(frozen=True)
class ProgramSubmission:
    """A student's folder: the ``entry`` program and their own modules (control.py, filt.py).

    Each run gets a private copy of the folder (the program cannot change the original or
    another run's files through it), run with ``rob1a run`` :attr:`RUN_OPTION` (a student's
    node is the same with ``--node``: a subclass that changes it). Only a program that
    ``finished`` (exit code 0) keeps its marks: crashed, stopped at the time limit or hung is 0."""

    student: str
    folder: Path
    entry: str
    RUN_OPTION: ClassVar[str] = "--program"

    def missing(self) -> str:
        return "" if (self.folder / self.entry).is_file() else f"no {self.entry}"

    def run_options(self, private: Path) -> list[str]:
        if private.exists():
            shutil.rmtree(private)
        private.parent.mkdir(parents=True, exist_ok=True)
        shutil.copytree(self.folder, private, symlinks=True, ignore=shutil.ignore_patterns("__pycache__"))
        return [self.RUN_OPTION, str(private / self.entry)]

    def counts(self, result: str) -> bool:
        return result == "finished"


@dataclass(frozen=True)
class NodeSubmission(ProgramSubmission):
    """A student's folder holding their rclpy controller node (docs/own_controller.md), run
    with ``rob1a run --node`` from a private copy. ``entry`` names it (``file.py`` or
    ``file.py:Class``); empty: the one ``Node`` class in the folder's ``.py`` files, found
    without running them. A node may end the run with its result, by ending, or at the
    time limit (a node without ``control/result``), and is marked there; a crash, a node that
    cannot be built or a hung run is 0."""

    RUN_OPTION: ClassVar[str] = "--node"

    def missing(self) -> str:
        from rob1a_bringup.controllers.node_spec import find_node_entry

        try:
            find_node_entry(self.folder, self.entry or None)
        except Rob1aError as exc:
            return str(exc).replace(str(self.folder), self.student)
        return "" if self.entry == "" or (self.folder / self.entry.partition(":")[0]).is_file() \
            else f"no {self.entry.partition(':')[0]}"

    def run_options(self, private: Path) -> list[str]:
        from rob1a_bringup.controllers.node_spec import find_node_entry

        super().run_options(private)  # the private copy
        return find_node_entry(private, self.entry or None).cli_args()

    def counts(self, result: str) -> bool:
        return result in ("succeeded", "failed", "finished", "time limit")


# -- runs and rows --------------------------------------------------------------------------


@dataclass(frozen=True)
class TrackJob:
    """One run to make: a scene file, the sim seed and the label it gets in the table."""

    label: str
    scene: Path
    seed: int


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

    @property
    def full(self) -> bool:
        return self.points > 0 and abs(self.score - self.points) < 1e-6


def run_folder(out: Path, job: TrackJob, student: str = "") -> Path:
    """Where one run's folder is: ``runs/[<student>/]<track>-seed<N>``."""
    runs = out / "runs" / student if student else out / "runs"
    return runs / f"{job.label}-seed{job.seed}"


def _run_one(job: TrackJob, *, scenario: str = "", run: str, out: Path, timeout: float,
             extra: Sequence[str], resume: bool = False, submission: Submission | None = None) -> GradeRow:
    submission = submission or ScenarioSubmission(scenario)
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
                            wall_time=timeout, run_folder=str(folder), points=_points(job.scene), student=student)
    finally:
        pipe.close()
        claim.release()
    wall = time.monotonic() - started
    summary_file = folder / "summary.json"
    if not summary_file.exists():
        lines = [line for line in (stderr or stdout).splitlines() if line.strip()]
        return GradeRow(job.label, job.seed, "crashed", f"exit code {proc.returncode}: "
                        f"{lines[-1] if lines else 'no output'}", wall_time=wall, run_folder=str(folder),
                        points=_points(job.scene), student=student)
    row = _row_from_summary(job, folder, wall=wall, submission=submission)
    if proc.returncode < 0:
        # rob1a run itself must always end with an exit code, never by a signal (an abort at exit)
        row.reason += f"; rob1a run then died by signal {-proc.returncode}"
    return row


def _row_from_summary(job: TrackJob, folder: Path, *, wall: float, submission: Submission | None = None) -> GradeRow:
    s = json.loads((folder / "summary.json").read_text())
    row = GradeRow(track=job.label, seed=job.seed, result=s["result"], reason=s.get("reason", ""),
                   marks=s.get("marks", {}), score=float(s.get("score") or 0.0),
                   points=float(s.get("points") or _points(job.scene)), sim_time=s.get("sim_time_s"),
                   wall_time=wall, run_folder=str(folder), student=submission.student if submission else "")
    if submission is not None and not submission.counts(row.result) and row.score:
        row.reason += f" (the robot had {row.score:.2f} / {row.points:g} then: not counted)"
        row.score = 0.0
    return row


def _points(scene: Path) -> float:
    try:
        return float(yaml.safe_load(scene.read_text()).get("points", 0.0))
    except Exception:
        return 0.0


def grade(jobs: Sequence[TrackJob], *, scenario: str = "", run: str, out: Path, workers: int = 2,
          timeout: float = 300.0, extra: Sequence[str] = (), progress=None, resume: bool = False,
          submissions: Sequence[Submission] = (), header: str = "") -> list[GradeRow]:
    """Run every job of every submission (default: the scenario alone), ``workers`` at a
    time; rows in submission then job order. A submission that cannot be run (``missing``)
    has no runs. With ``resume``, a run whose folder already holds a finished run's summary
    keeps it; any other is run (again)."""
    out.mkdir(parents=True, exist_ok=True)
    subs: Sequence[Submission] = submissions or [ScenarioSubmission(scenario)]
    work_list = [(sub, job) for sub in subs if not sub.missing() for job in jobs]
    rows: dict[int, GradeRow] = {}

    def work(index: int, sub: Submission, job: TrackJob) -> tuple[int, GradeRow]:
        try:
            return index, _run_one(job, run=run, out=out, timeout=timeout, extra=extra, resume=resume,
                                   submission=sub)
        except Exception as exc:  # the batch goes on whatever happens to one run
            return index, GradeRow(job.label, job.seed, "crashed", f"grader error: {exc}", points=_points(job.scene),
                                   student=sub.student)

    with ThreadPoolExecutor(max_workers=workers) as pool:
        futures = [pool.submit(work, i, sub, job) for i, (sub, job) in enumerate(work_list)]
        for done, future in enumerate(as_completed(futures), start=1):
            index, row = future.result()
            rows[index] = row
            if progress:
                progress(done, len(work_list), row)
    ordered = [rows[i] for i in range(len(work_list))]
    write_tables(ordered, out, header=header)
    return ordered


def write_tables(rows: Sequence[GradeRow], out: Path, *, header: str = "") -> None:
    """marks.csv and marks.md (its first line ``header``: what was graded)."""
    n_wp = max((len(r.marks) for r in rows), default=0)
    wp_names = [f"wp{i + 1}" for i in range(n_wp)]
    students = any(r.student for r in rows)
    with open(out / "marks.csv", "w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow([*(["student"] if students else []), "track", "seed", *wp_names, "score", "points",
                         "sim_time_s", "wall_time_s", "result", "reason", "run_folder"])
        for r in rows:
            writer.writerow([*([r.student] if students else []), r.track, r.seed,
                             *[f"{r.marks[w]:.3f}" if w in r.marks else "" for w in wp_names],
                             f"{r.score:.3f}", f"{r.points:g}", "" if r.sim_time is None else f"{r.sim_time:.2f}",
                             f"{r.wall_time:.2f}", r.result, r.reason, r.run_folder])
    (out / "marks.md").write_text((f"{header}\n\n" if header else "") + markdown_table(rows) + "\n")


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


# -- one row per student --------------------------------------------------------------------


ENDED_WELL = ("finished", "succeeded")
"""Results of a run that ended as its controller meant: a program that finished, a node
whose result is ``succeeded``."""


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


def _run_label(track: str, seed: int) -> str:
    return f"{track} seed {seed}"


def write_student_tables(students: Sequence[StudentRow], jobs: Sequence[TrackJob], out: Path, *,
                         header: str = "") -> None:
    """students.csv and students.md: a row per student, a column per run, the mark."""
    labels = [_run_label(j.label, j.seed) for j in jobs]

    def cells(s: StudentRow) -> list[str]:
        by_label = {_run_label(r.track, r.seed): r for r in s.runs}
        return [f"{by_label[k].score:.2f}" if k in by_label else "-" for k in labels]

    with open(out / "students.csv", "w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(["student", *labels, "mark", "points", "runs", "finished", "problems"])
        for s in students:
            writer.writerow([s.student, *cells(s), f"{s.mark:.3f}", f"{s.points:g}", len(s.runs),
                             sum(r.result in ENDED_WELL for r in s.runs), " | ".join(s.problems)])
    (out / "students.md").write_text((f"{header}\n\n" if header else "") + students_markdown(students, jobs) + "\n")


def students_markdown(students: Sequence[StudentRow], jobs: Sequence[TrackJob]) -> str:
    """The students' table in Markdown."""
    labels = [_run_label(j.label, j.seed) for j in jobs]
    lines = ["| student | " + " | ".join(labels) + " | mark | problems |",
             "|---|" + "---|" * len(labels) + "---|---|"]
    for s in students:
        by_label = {_run_label(r.track, r.seed): r for r in s.runs}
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


def _progress_bar(stream):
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


# -- the command line -----------------------------------------------------------------------


def build_jobs(args, out: Path) -> list[TrackJob]:
    """The runs the command line asks for: shipped tracks x seeds, plus generated tracks
    (written to ``out/tracks``)."""
    from rob1a_interfaces.config import ConfigError, resolve_config
    from rob1a_sim import generate_maze, generate_track, load_scene

    jobs: list[TrackJob] = []
    seeds = parse_seed_range(args.seeds)
    for name in args.tracks or []:
        try:
            path = resolve_config("scenes", name)
            load_scene(path)
        except (ConfigError, Rob1aError) as exc:
            raise GradeError(str(exc)) from None
        jobs.extend(TrackJob(Path(name).stem, path, seed) for seed in seeds)
    if args.generate:
        track_dir = out / "tracks"
        track_dir.mkdir(parents=True, exist_ok=True)
        for seed in parse_seed_range(args.generate, "--generate seeds"):
            if args.challenge == "maze":  # report 002's mazes (rob1a_bringup.grade.maze scores them)
                data = generate_maze(seed, name=f"maze_seed{seed}")
            else:
                data = generate_track(args.challenge, seed, name=f"{args.challenge}_seed{seed}")
            path = track_dir / f"{data['name']}.yaml"
            path.write_text(yaml.safe_dump(data, sort_keys=False, default_flow_style=None))
            # A generated track is run with its own seed: battery and compass bias vary too.
            jobs.append(TrackJob(data["name"], path, seed))
    if not jobs:
        raise GradeError("nothing to grade: give --tracks and/or --generate")
    if args.challenge == "maze":
        from rob1a_bringup.grade.maze import maze_exit

        for job in jobs:
            maze_exit(job.scene)  # every track must be a maze: refused before any run
    return jobs


def find_submissions(folder_text: str, entry: str, *, option: str = "--programs",
                     kind: type[ProgramSubmission] = ProgramSubmission) -> list[ProgramSubmission]:
    """One ``kind`` of submission per sub-folder of ``folder_text`` (the ``option``'s
    value), by name; a bad folder or ``entry`` (no .py file name, in no submission at all)
    is refused."""
    file = entry.partition(":")[0] if kind is NodeSubmission else entry
    if kind is NodeSubmission and not entry:
        pass  # each submission's one Node class
    elif Path(file).name != file or not file.endswith(".py") or file == ".py":
        raise GradeError(f"--entry {entry!r}: expected the main program's file name, e.g. lite.py"
                         + (" (or file.py:ClassName for a node)" if kind is NodeSubmission else ""))
    folder = Path(folder_text).expanduser()
    if not folder.is_dir():
        raise GradeError(f"{option} {folder_text}: no such folder" if not folder.exists() else
                         f"{option} {folder_text}: not a folder (expected one sub-folder per student)")
    subs = [kind(p.name, p.resolve(), entry) for p in sorted(folder.iterdir())
            if p.is_dir() and not p.name.startswith((".", "__"))]
    if not subs and entry and (folder / file).is_file():
        raise GradeError(f"{option} {folder_text}: this is one submission (it holds {entry}): give the folder "
                         f"that holds one sub-folder per student")
    if not subs:
        raise GradeError(f"{option} {folder_text}: no submissions in it (expected one sub-folder per student, "
                         f"each with its {entry})")
    if all(s.missing() for s in subs) and kind is NodeSubmission:
        raise GradeError(f"{option} {folder_text}: none of the {len(subs)} submissions can be graded "
                         f"({subs[0].student}: {subs[0].missing()})")
    if all(s.missing() for s in subs):
        found = sorted({p.name for s in subs for p in s.folder.glob("*.py")})
        raise GradeError(f"--entry {entry}: none of the {len(subs)} submissions in {folder_text} has it "
                         f"(their .py files: {', '.join(found) or 'none'}); give --entry NAME")
    return subs


def _has_program_bridge(description) -> bool:
    from rob1a_vrep.node import ProgramBridge

    return any(issubclass(node.load_class(), ProgramBridge) for node in description.nodes)


def check_grade_inputs(args, jobs: Sequence[TrackJob], submissions: Sequence[ProgramSubmission],
                       scenario: str, run: str) -> None:
    """Every input that a run would refuse, refused here before any run starts: each
    track with the scenario (or a program), the run description (and that it runs a
    program exactly when programs are graded), the time figures."""
    from rob1a_bringup.controllers.program import ProgramController
    from rob1a_bringup.controllers.scenario import ScenarioController
    from rob1a_bringup.run.inputs import check_inputs, run_variables
    from rob1a_bringup.run.request import LabRunError
    from rob1a_bringup.controllers.program import ProgramError, check_program
    from rob1a_bringup.run.checks import RunCheckError, check_participants
    from rob1a_bringup.run.description import load_run_description
    from rob1a_interfaces.config import ConfigError

    if not (math.isfinite(args.timeout) and args.timeout > 0):
        raise GradeError(f"--timeout must be a positive number of wall seconds, got {args.timeout}")
    max_time = getattr(args, "max_time", None)
    if max_time is not None and not (math.isfinite(max_time) and max_time > 0):
        raise GradeError(f"--max-time must be a positive number of sim seconds, got {max_time}")
    program = None
    nodes = bool(submissions) and isinstance(submissions[0], NodeSubmission)
    if submissions:
        first = next(s for s in submissions if not s.missing())
        try:
            # a node's folder stands in the scenario's place only to check each scene with the robot
            program = first.folder if nodes else check_program(str(first.folder / args.entry))
        except ProgramError as exc:
            raise GradeError(str(exc)) from None
    try:
        scenes = dict.fromkeys(str(job.scene) for job in jobs)  # each track once, in order
        controller = ProgramController(program) if program else ScenarioController(scenario)
        inputs = [check_inputs(scene, None, controller) for scene in scenes]
        description = load_run_description(run, run_variables(inputs[0], seed=jobs[0].seed))
        if not nodes:  # a node run leaves the control node out (rob1a_bringup.controllers.node_run)
            check_participants(description)
    except (LabRunError, ConfigError, RunCheckError) as exc:
        raise GradeError(str(exc)) from None
    bridge = _has_program_bridge(description)
    if nodes:
        if bridge:
            raise GradeError(f"--run {run}: run description {description.name!r} runs a student's program: "
                             "give --programs FOLDER for programs, or --run node for the nodes")
        return
    if submissions and not bridge:
        raise GradeError(f"--run {run}: run description {description.name!r} ({description.file}) has no program "
                         "bridge (rob1a_vrep.node:ProgramBridge) to run the programs: use --run program")
    if not submissions and bridge:
        raise GradeError(f"--run {run}: run description {description.name!r} runs a student's program: "
                         "give --programs FOLDER, or another --run for a scenario")


def describe_grading(args, *, scenario: str, run: str, submissions: Sequence[ProgramSubmission]) -> str:
    """The tables' first line: what was graded (challenge, scenario or programs, run
    description, tracks, seeds, generated tracks, time limits)."""
    count = f"({len(submissions)} submission{'' if len(submissions) == 1 else 's'})"
    if submissions and isinstance(submissions[0], NodeSubmission):
        what = f"nodes {Path(args.nodes) / '*' / (args.entry or '(its Node class)')} {count}"
    elif submissions:
        what = f"programs {Path(args.programs) / '*' / args.entry} {count}"
    else:
        what = f"scenario {scenario}"
    parts = [f"challenge {args.challenge}", what, f"run description {run}",
             f"tracks {' '.join(args.tracks) if args.tracks else '-'}",
             f"seeds {args.seeds if args.tracks else '-'}", f"generated tracks {args.generate or '-'}",
             f"max time {getattr(args, 'max_time', None) or 600:g} s sim", f"timeout {args.timeout:g} s wall"]
    return "Graded: " + ", ".join(parts)


def main_grade(args) -> int:
    """The ``rob1a grade`` command."""
    out = Path(args.out)
    resume = bool(getattr(args, "resume", False))
    check_grade_folder(out, resume=resume)
    programs = getattr(args, "programs", None)
    nodes = getattr(args, "nodes", None)
    if programs and nodes:
        raise GradeError("--programs and --nodes: give one kind of submission")
    entry = getattr(args, "entry", None) or ("" if nodes else f"{args.challenge}.py")
    args.entry = entry
    kind = "--programs" if programs else "--nodes"
    if (programs or nodes) and args.scenario:
        raise GradeError(f"--scenario and {kind}: give one (the submissions stand in for the scenario)")
    submissions: list[ProgramSubmission] = (
        find_submissions(programs, entry) if programs
        else find_submissions(nodes, entry, option="--nodes", kind=NodeSubmission) if nodes else [])
    scenario = args.scenario or {"maze": "maze_explorer"}.get(args.challenge, args.challenge)
    run = args.run or ("program" if programs else "node" if nodes else "lab" if not _has_run(args.challenge)
                       else args.challenge)
    with tempfile.TemporaryDirectory(prefix="rob1a-grade-check-") as scratch:
        # checked with generated tracks in a scratch folder: nothing is written on bad input
        check_grade_inputs(args, build_jobs(args, Path(scratch)), submissions, scenario, run)
    make_output_folder(out, "grade folder", may_hold_files=True)
    jobs = build_jobs(args, out)
    from rob1a_interfaces.ros.shm_cleanup import clean_stale_shm

    clean_stale_shm()  # what killed runs left in /dev/shm (only files whose owner is gone)
    workers = args.jobs or max(1, os.cpu_count() or 1)
    header = describe_grading(args, scenario=scenario, run=run, submissions=submissions)
    runnable = [s for s in submissions if not s.missing()]
    total = len(jobs) * (len(runnable) if submissions else 1)
    print(f"{header}\n{total} runs, {workers} at a time -> {out}", file=sys.stderr)
    extra = ["--max-time", f"{args.max_time:g}"] if getattr(args, "max_time", None) else []
    started = time.monotonic()
    rows = grade(jobs, scenario=scenario, run=run, out=out, workers=workers, timeout=args.timeout, extra=extra,
                 progress=_progress_bar(sys.stderr), resume=resume, submissions=submissions, header=header)
    elapsed = time.monotonic() - started
    print(header + "\n")
    if args.challenge == "maze":  # exit reached, time to the exit, collisions (not waypoint marks)
        from rob1a_bringup.grade.maze import maze_rows, write_maze_tables

        print(write_maze_tables(maze_rows(rows, [job.scene for job in jobs]), out, header=header))
    else:
        print(markdown_table(rows))
    tables = [out / "marks.csv", out / "marks.md"]
    if submissions:
        students = student_rows(rows, submissions, _points(jobs[0].scene))
        write_student_tables(students, jobs, out, header=header)
        print("\n" + students_markdown(students, jobs))
        tables += [out / "students.csv", out / "students.md"]
    print(f"\n{len(rows)} runs in {elapsed:.1f} s wall; tables: {', '.join(str(t) for t in tables)}")
    return 0


def check_grade_folder(out: Path, *, resume: bool) -> None:
    """Refuse a file, and a folder holding an earlier batch's runs unless ``resume``."""
    if out.exists() and not out.is_dir():
        raise GradeError(f"grade folder {out} is a file, not a folder: choose another with -o/--out")
    runs = out / "runs"
    earlier = sorted(p.name for p in runs.iterdir()) if runs.is_dir() else []
    if earlier and not resume:
        raise GradeError(f"grade folder {out} already holds {len(earlier)} run folder(s) of an earlier batch: "
                         f"choose another -o, remove it, or give --resume to keep its finished runs and run the rest")


def _has_run(challenge: str) -> bool:
    from rob1a_interfaces.config import ConfigNotFound, resolve_config

    try:
        resolve_config("runs", challenge)
        return True
    except ConfigNotFound:
        return False
