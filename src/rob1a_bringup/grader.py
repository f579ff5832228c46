"""``rob1a grade``: the lab's automatic marking, in batch.

Runs a scenario over a set of tracks x seeds, each run a ``rob1a run`` in its own
process (fast lockstep, headless, its own claimed ROS domain), several at once to use every core.
A run that hangs past its wall-clock budget or crashes is marked 0 with its reason and
the batch goes on. Writes ``marks.csv`` and ``marks.md`` (one row per run: track, seed,
marks per waypoint, score, time, result) and keeps each run's folder (bag, log, plot).
"""

from __future__ import annotations

import csv
import json
import os
import shutil
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor, as_completed
from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

import yaml

from rob1a_bringup.output_folder import make_output_folder
from rob1a_interfaces.children import ParentPipe, start_child
from rob1a_interfaces.errors import Rob1aError
from rob1a_interfaces.ros.domain import claim_domain

__all__ = ["GradeError", "GradeRow", "TrackJob", "grade", "main_grade"]


MAX_SEED = 2**31 - 1
"""The largest sim seed (an int32 parameter)."""


class GradeError(Rob1aError):
    """Bad grader input (unknown challenge, track or scenario)."""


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

    @property
    def full(self) -> bool:
        return self.points > 0 and abs(self.score - self.points) < 1e-6


def _run_one(job: TrackJob, *, scenario: str, run: str, out: Path, timeout: float,
             extra: Sequence[str], resume: bool = False) -> GradeRow:
    folder = out / "runs" / f"{job.label}-seed{job.seed}"
    if resume and (folder / "summary.json").is_file():
        return _row_from_summary(job, folder, wall=0.0)
    if folder.exists():
        shutil.rmtree(folder)  # an unfinished run of an earlier batch (--resume): run it again
    cmd = [sys.executable, "-m", "rob1a_bringup.cli", "run", "--scene", str(job.scene), "--scenario", scenario,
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
            stdout, stderr = proc.communicate(timeout=timeout)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.communicate()
            return GradeRow(job.label, job.seed, "hung", f"no result within {timeout:g} s wall",
                            wall_time=timeout, run_folder=str(folder), points=_points(job.scene))
    finally:
        pipe.close()
        claim.release()
    wall = time.monotonic() - started
    summary_file = folder / "summary.json"
    if not summary_file.exists():
        lines = [line for line in (stderr or stdout).splitlines() if line.strip()]
        return GradeRow(job.label, job.seed, "crashed", f"exit code {proc.returncode}: "
                        f"{lines[-1] if lines else 'no output'}", wall_time=wall, run_folder=str(folder),
                        points=_points(job.scene))
    return _row_from_summary(job, folder, wall=wall)


def _row_from_summary(job: TrackJob, folder: Path, *, wall: float) -> GradeRow:
    s = json.loads((folder / "summary.json").read_text())
    return GradeRow(track=job.label, seed=job.seed, result=s["result"], reason=s.get("reason", ""),
                    marks=s.get("marks", {}), score=float(s.get("score") or 0.0),
                    points=float(s.get("points") or _points(job.scene)), sim_time=s.get("sim_time_s"),
                    wall_time=wall, run_folder=str(folder))


def _points(scene: Path) -> float:
    try:
        return float(yaml.safe_load(scene.read_text()).get("points", 0.0))
    except Exception:
        return 0.0


def grade(jobs: Sequence[TrackJob], *, scenario: str, run: str, out: Path, workers: int = 2,
          timeout: float = 300.0, extra: Sequence[str] = (), progress=None, resume: bool = False) -> list[GradeRow]:
    """Run every job, ``workers`` at a time; rows in job order. With ``resume``, a run whose
    folder already holds a summary keeps it; any other is run (again)."""
    out.mkdir(parents=True, exist_ok=True)
    rows: dict[int, GradeRow] = {}

    def work(index: int, job: TrackJob) -> tuple[int, GradeRow]:
        try:
            return index, _run_one(job, scenario=scenario, run=run, out=out, timeout=timeout,
                                   extra=extra, resume=resume)
        except Exception as exc:  # the batch goes on whatever happens to one run
            return index, GradeRow(job.label, job.seed, "crashed", f"grader error: {exc}", points=_points(job.scene))

    with ThreadPoolExecutor(max_workers=workers) as pool:
        futures = [pool.submit(work, i, job) for i, job in enumerate(jobs)]
        for done, future in enumerate(as_completed(futures), start=1):
            index, row = future.result()
            rows[index] = row
            if progress:
                progress(done, len(jobs), row)
    ordered = [rows[i] for i in range(len(jobs))]
    write_tables(ordered, out)
    return ordered


def write_tables(rows: Sequence[GradeRow], out: Path) -> None:
    """marks.csv and marks.md."""
    n_wp = max((len(r.marks) for r in rows), default=0)
    wp_names = [f"wp{i + 1}" for i in range(n_wp)]
    with open(out / "marks.csv", "w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(["track", "seed", *wp_names, "score", "points", "sim_time_s", "wall_time_s", "result",
                         "reason", "run_folder"])
        for r in rows:
            writer.writerow([r.track, r.seed, *[f"{r.marks[w]:.3f}" if w in r.marks else "" for w in wp_names],
                             f"{r.score:.3f}", f"{r.points:g}", "" if r.sim_time is None else f"{r.sim_time:.2f}",
                             f"{r.wall_time:.2f}", r.result, r.reason, r.run_folder])
    (out / "marks.md").write_text(markdown_table(rows) + "\n")


def markdown_table(rows: Sequence[GradeRow]) -> str:
    """The marks table in Markdown, with a closing line: full marks share and mean score."""
    lines = ["| track | seed | marks per waypoint | score | time (s) | result |", "|---|---|---|---|---|---|"]
    for r in rows:
        per = " ".join(f"{v:.2f}" for v in r.marks.values()) or "-"
        time_text = "-" if r.sim_time is None else f"{r.sim_time:.1f}"
        result = r.result + (f": {r.reason}" if r.result != "succeeded" and r.reason else "")
        lines.append(f"| {r.track} | {r.seed} | {per} | {r.score:.2f} / {r.points:g} | {time_text} | {result} |")
    full = sum(r.full for r in rows)
    mean = sum(r.score for r in rows) / len(rows) if rows else 0.0
    lines.append("")
    lines.append(f"{full} of {len(rows)} runs at full marks ({100.0 * full / max(1, len(rows)):.0f} %), "
                 f"mean score {mean:.2f}")
    return "\n".join(lines)


def _progress_bar(stream):
    start = time.monotonic()

    def show(done: int, total: int, row: GradeRow) -> None:
        width = 30
        filled = int(width * done / total)
        elapsed = time.monotonic() - start
        line = (f"[{'#' * filled}{'.' * (width - filled)}] {done}/{total}  {elapsed:5.0f} s  "
                f"{row.track} seed {row.seed}: {row.score:.2f}/{row.points:g} {row.result}")
        if stream.isatty():
            stream.write("\r" + line[:120].ljust(120))
            if done == total:
                stream.write("\n")
        else:
            stream.write(line + "\n")
        stream.flush()
    return show


def _parse_seeds(text: str) -> list[int]:
    seeds: list[int] = []
    for part in text.split(","):
        part = part.strip()
        if not part:
            continue
        try:
            if "-" in part:
                lo, hi = (int(p) for p in part.split("-", 1))
                if hi < lo:
                    raise ValueError
                seeds.extend(range(lo, hi + 1))
            else:
                seeds.append(int(part))
        except ValueError:
            raise GradeError(f"seeds must look like 1,2,5-9, got {text!r}") from None
    if any(s < 0 or s > MAX_SEED for s in seeds) or not seeds:
        raise GradeError(f"seeds must be whole numbers in [0, {MAX_SEED}], got {text!r}")
    return seeds


def build_jobs(args, out: Path) -> list[TrackJob]:
    """The runs the command line asks for: shipped tracks x seeds, plus generated tracks."""
    from rob1a_interfaces.config import ConfigError, resolve_config
    from rob1a_sim import generate_maze, generate_track, load_scene

    jobs: list[TrackJob] = []
    seeds = _parse_seeds(args.seeds)
    for name in args.tracks or []:
        try:
            path = resolve_config("scenes", name)
            load_scene(path)
        except ConfigError as exc:
            raise GradeError(str(exc)) from None
        jobs.extend(TrackJob(Path(name).stem, path, seed) for seed in seeds)
    if args.generate:
        track_dir = out / "tracks"
        track_dir.mkdir(parents=True, exist_ok=True)
        for seed in _parse_seeds(args.generate):
            if args.challenge == "maze":  # report 002's mazes (rob1a_bringup.maze_grade scores them)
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
        from rob1a_bringup.maze_grade import maze_exit

        for job in jobs:
            maze_exit(job.scene)  # every track must be a maze: refused before any run
    return jobs


def main_grade(args) -> int:
    """The ``rob1a grade`` command."""
    from rob1a_bringup.lab_run import LabRunError, check_inputs, run_variables
    from rob1a_bringup.run_description import load_run_description
    from rob1a_interfaces.config import ConfigError

    out = Path(args.out)
    resume = bool(getattr(args, "resume", False))
    check_grade_folder(out, resume=resume)
    jobs = build_jobs(args, out)
    scenario = args.scenario or {"maze": "maze_explorer"}.get(args.challenge, args.challenge)
    run = args.run or ("lab" if not _has_run(args.challenge) else args.challenge)
    try:
        inputs = check_inputs(str(jobs[0].scene), None, scenario)
        load_run_description(run, run_variables(inputs, seed=jobs[0].seed))
    except (LabRunError, ConfigError) as exc:
        raise GradeError(str(exc)) from None
    make_output_folder(out, "grade folder", may_hold_files=True)
    from rob1a_interfaces.ros.shm_cleanup import clean_stale_shm

    clean_stale_shm()  # what killed runs left in /dev/shm (only files whose owner is gone)
    workers = args.jobs or max(1, os.cpu_count() or 1)
    print(f"grading scenario {scenario!r} (run {run!r}) on {len(jobs)} runs, {workers} at a time -> {out}",
          file=sys.stderr)
    started = time.monotonic()
    rows = grade(jobs, scenario=scenario, run=run, out=out, workers=workers, timeout=args.timeout,
                 progress=_progress_bar(sys.stderr), resume=resume)
    elapsed = time.monotonic() - started
    if args.challenge == "maze":  # exit reached, time to the exit, collisions (not waypoint marks)
        from rob1a_bringup.maze_grade import maze_rows, write_maze_tables

        print(write_maze_tables(maze_rows(rows, [job.scene for job in jobs]), out))
    else:
        print(markdown_table(rows))
    print(f"\n{len(rows)} runs in {elapsed:.1f} s wall; tables: {out / 'marks.csv'}, {out / 'marks.md'}")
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
