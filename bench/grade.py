"""What grading costs beyond the runs: a fixed batch through ``rob1a grade``, this checkout against another.

The grader is driven only through its command line, ``<checkout>/.venv/bin/python -m
rob1a_bringup.cli grade``, with flags that this checkout and 292f953 both have, so any
grader behind it (a pool of subprocesses, a Dask cluster) is measured the same way.
The batches (``--batch``):

- ``lite``: ``--challenge lite --generate 1000-1019``: 20 generated tracks, the challenge's
  reference scenario;
- ``programs``: the four students' submissions of test/bringup/grade/test_grade_programs.py
  (its own ``submissions()``: alice finishes, bob crashes after 4 MB of output, carol never
  stops, dave has no lite.py and so no runs) x 5 tracks (``--tracks lite1 lite2 lite3
  --seeds 1`` and ``--generate 1000-1001``), ``--max-time 100`` as in that test: 15 runs.

For each batch:

- wall time of the ``rob1a grade`` process, start to exit;
- CPU time (user + sys) of the grader and all its descendants (below);
- sim seconds: the sum over the batch's runs of ``run_sim_time_s`` in each run's
  summary.json (the run's whole simulated time, as the stack's rate below counts it;
  ``sim_time_s``, the task's time, where a summary lacks it). The summaries are looked for
  under the out folder's ``runs/`` and in the folders marks.csv's ``run_folder`` column
  names; when fewer summaries than rows are found (a grader that keeps the runs on its
  workers), the ``sim_time_s`` column of marks.csv, found by name. Where they came from
  is printed; with neither, n/a;
- sim seconds per CPU second of the whole batch, and that as a % of the stack's own: one
  fast lab run (lite on lite1, seed 1) in a fresh process of the same checkout just before
  each batch, timed as bench/versus.py times it (its driver: bench/stack.py:fast_run,
  ``time.process_time`` around the run, so the interpreter's start and imports left out);
- the per-run overhead: (batch CPU - batch sim seconds / the stack's rate) / runs: what a
  run costs beyond the simulation itself (processes, imports, DDS, bag, summary, plot,
  the grader's own work). For the programs batch the yardstick is still the reference run.

What the CPU time counts. The kernel adds a process's CPU to its parent's "children" times
when the parent waits for it, so a descendant counts once it has ended and been waited for.
The bench makes itself a child subreaper (Linux ``PR_SET_CHILD_SUBREAPER``): a descendant
whose parent ended without waiting for it (a Dask worker its nanny left, multiprocessing's
resource tracker, a daemonised helper) becomes the bench's child, and after the grader exits
the bench waits up to 30 s for such orphans. A Dask ``LocalCluster``'s workers (children of
the grader when their nannies run in it, grandchildren when the cluster has a process of
its own; ``rob1a run``s and students' programs below them) are thus counted whether or not
the grader joins them; the number of orphans the bench had to reap is printed. The CPU is ``getrusage(RUSAGE_CHILDREN)``'s difference around the batch.
Not counted: a descendant still running 30 s after the grader ended (printed as "still
alive"), processes outside the grader's tree (a cluster started elsewhere with
``--scheduler``, a ROS 2 daemon), time the hypervisor takes away, and this bench itself.

With ``--other DIR`` the same batch (the same submissions folder) is graded by that
checkout's own ``rob1a grade`` (its .venv), in rounds: each round grades it once on each
side, the side that goes first alternating. Each side's median and the median of the
rounds' own ratios (this / other) are printed; each round's figures in brackets.

    python bench/grade.py [--other /path/to/old/checkout] [--batch lite|programs|both] [--rounds 3] [--jobs 2]
"""

from __future__ import annotations

import argparse
import csv
import ctypes
import importlib.util
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Sequence

from versus import one_round

HERE = Path(__file__).resolve().parents[1]
PR_SET_CHILD_SUBREAPER = 36
REAP_S = 30.0
PROGRAMS_TEST = Path("test") / "bringup" / "grade" / "test_grade_programs.py"
STACK_RUN = ("lite1", "lite", 1)   # scene, scenario, seed of the stack's own run


def batch_flags(batch: str, programs: Path) -> list[str]:
    """``rob1a grade``'s flags for ``batch`` (all of them in both checkouts)."""
    if batch == "lite":
        return ["--challenge", "lite", "--generate", "1000-1019"]
    return ["--challenge", "lite", "--programs", str(programs), "--tracks", "lite1", "lite2", "lite3", "--seeds", "1",
            "--generate", "1000-1001", "--max-time", "100"]


@dataclass
class Graded:
    """One batch graded once by one checkout."""

    wall: float
    cpu: float
    runs: int | None
    sim: float | None
    source: str
    orphans: int
    alive: int
    stack_rate: float | None     # the stack's own sim s / CPU s, measured just before

    @property
    def rate(self) -> float | None:
        return ratio(self.sim, self.cpu)

    @property
    def share(self) -> float | None:
        return ratio(self.rate, self.stack_rate)

    @property
    def overhead(self) -> float | None:
        if self.sim is None or not self.runs or not self.stack_rate:
            return None
        return (self.cpu - self.sim / self.stack_rate) / self.runs


def ratio(a: float | None, b: float | None) -> float | None:
    return None if a is None or b is None or b <= 0 else a / b


def checkout_python(checkout: Path) -> Path:
    python = checkout / ".venv" / "bin" / "python"
    if python.exists():
        return python
    if checkout == HERE:
        return Path(sys.executable)
    # Another Python would import this checkout's rob1a (installed editable), not that one's.
    raise SystemExit(f"bench/grade.py: {checkout}: no .venv/bin/python, so not that checkout's own rob1a grade")


def become_subreaper() -> bool:
    """Make the orphans of this process's descendants its own children (Linux); False elsewhere."""
    try:
        return ctypes.CDLL(None, use_errno=True).prctl(PR_SET_CHILD_SUBREAPER, 1, 0, 0, 0) == 0
    except (OSError, AttributeError):
        return False


def reap_children(deadline_s: float) -> tuple[int, int]:
    """Wait for this process's children (orphans handed over), up to ``deadline_s``: (reaped, still alive)."""
    reaped = 0
    end = time.monotonic() + deadline_s
    while True:
        try:
            pid, _, _ = os.wait4(-1, os.WNOHANG)
        except ChildProcessError:
            return reaped, 0
        if pid:
            reaped += 1
        elif time.monotonic() >= end:
            return reaped, len(live_children())
        else:
            time.sleep(0.05)


def live_children() -> list[int]:
    mine = str(os.getpid())
    children = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except (OSError, IndexError):
            continue
        if fields[1] == mine:
            children.append(int(stat.parent.name))
    return children


def cpu_of_children() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def stack_rate(checkout: Path) -> float | None:
    """The stack's own sim s / CPU s in ``checkout`` (bench/versus.py's driver); None if the run failed."""
    try:
        return one_round(checkout, *STACK_RUN)[1]
    except SystemExit as exc:
        print(f"  (the stack's own run failed in {checkout}: {exc}; its rate is n/a)", file=sys.stderr)
        return None


def grade_once(checkout: Path, flags: Sequence[str], jobs: int, timeout: float) -> Graded:
    """Grade the batch once with ``checkout``'s ``rob1a grade``, in a fresh out folder."""
    rate = stack_rate(checkout)
    reap_children(REAP_S)   # nothing the stack's run left may be counted in the batch
    with tempfile.TemporaryDirectory(prefix="rob1a-grade-bench-") as tmp:
        out = Path(tmp) / "grades"
        cmd = [str(checkout_python(checkout)), "-m", "rob1a_bringup.cli", "grade", *flags, "--jobs", str(jobs),
               "-o", str(out)]
        log_path = Path(tmp) / "grade.log"
        cpu = cpu_of_children()
        start = time.perf_counter()
        with open(log_path, "w") as log:
            proc = subprocess.Popen(cmd, cwd=checkout, stdin=subprocess.DEVNULL, stdout=log, stderr=subprocess.STDOUT,
                                    start_new_session=True)
            try:
                code = proc.wait(timeout=timeout)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, 9)   # the grader's own session, started here
                proc.wait()
                raise SystemExit(f"bench/grade.py: {checkout}: rob1a grade took over {timeout:g} s: stopped") from None
        wall = time.perf_counter() - start
        orphans, alive = reap_children(REAP_S)
        cpu = cpu_of_children() - cpu
        if code != 0:
            tail = log_path.read_text(errors="replace")[-800:]
            raise SystemExit(f"bench/grade.py: {checkout}: rob1a grade exited with {code}:\n{tail}")
        runs, sim, source = sim_seconds(out)
    return Graded(wall, cpu, runs, sim, source, orphans, alive, rate)


def sim_seconds(out: Path) -> tuple[int | None, float | None, str]:
    """(runs, sim seconds, where they came from) of the batch graded into ``out``."""
    rows = None
    if (out / "marks.csv").is_file():
        with open(out / "marks.csv", newline="") as handle:
            rows = list(csv.DictReader(handle))
    found = set((out / "runs").rglob("summary.json")) if (out / "runs").is_dir() else set()
    for row in rows or []:
        summary = Path(row.get("run_folder") or "") / "summary.json"
        if row.get("run_folder") and summary.is_file():
            found.add(summary)
    summaries = [json.loads(p.read_text()) for p in {p.resolve() for p in found}]
    runs = len(rows) if rows is not None else (len(summaries) or None)
    if summaries and len(summaries) >= (runs or 0):
        return runs, *summed(summaries, f"{len(summaries)} runs' summary.json")
    if rows and "sim_time_s" in rows[0]:
        blank = sum(not r["sim_time_s"] for r in rows)
        total = sum(float(r["sim_time_s"]) for r in rows if r["sim_time_s"])
        return runs, total, "marks.csv's sim_time_s column" + (f" ({blank} runs without one)" if blank else "")
    if summaries:
        return runs, *summed(summaries, f"only {len(summaries)} of {runs} runs' summary.json")
    return runs, None, "no summary.json found and no sim_time_s column in marks.csv"


def summed(summaries: list[dict], where: str) -> tuple[float, str]:
    """The summaries' sim seconds (``run_sim_time_s``, else ``sim_time_s``) and what was read."""
    task_only = sum("run_sim_time_s" not in s for s in summaries)
    total = sum(float(s.get("run_sim_time_s", s.get("sim_time_s")) or 0.0) for s in summaries)
    return total, f"run_sim_time_s of {where}" + (f"; sim_time_s of {task_only} without it" if task_only else "")


def students_submissions(root: Path) -> Path:
    """The students' submissions of test/bringup/grade/test_grade_programs.py, written by its own
    ``submissions()`` under ``root``."""
    path = HERE / PROGRAMS_TEST
    sys.path.append(str(HERE / "test"))    # the test module imports its helpers from there
    spec = importlib.util.spec_from_file_location("rob1a_bench_grade_programs", path)
    if spec is None or spec.loader is None or not path.is_file():
        raise SystemExit(f"bench/grade.py: {path}: not found; the programs batch takes its submissions from it")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.submissions(root)


def show(value: float | None, spec: str, unit: str = "") -> str:
    return "n/a" if value is None else f"{value:{spec}}{unit}"


def figure(label: str, values: Sequence[float | None], spec: str, unit: str = "") -> str:
    """``label  median X [each round]``; n/a where a round's figure could not be measured."""
    known = [v for v in values if v is not None]
    median = statistics.median(known) if known else None
    return f"    {label:16s} median {show(median, spec, unit)}  [{', '.join(show(v, spec) for v in values)}]"


def report_side(name: str, graded: list[Graded]) -> None:
    def each(get: Callable[[Graded], float | None]) -> list[float | None]:
        return [get(g) for g in graded]

    print(f"  {name}")
    last = graded[-1]
    print(f"    runs {show(last.runs, 'd')}, sim {show(last.sim, '.1f', ' s')} ({last.source})")
    print(figure("wall", each(lambda g: g.wall), ".1f", " s"))
    print(figure("CPU", each(lambda g: g.cpu), ".1f", " s") + f"  (grader + descendants; orphans reaped by the "
          f"bench {sum(g.orphans for g in graded)}, still alive {sum(g.alive for g in graded)})")
    print(figure("sim s / CPU s", each(lambda g: g.rate), ".1f"))
    print(figure("stack's own", each(lambda g: g.stack_rate), ".1f") + "  (sim s / CPU s of one fast run, "
          f"{STACK_RUN[1]} on {STACK_RUN[0]})")
    print(figure("batch / stack", each(lambda g: None if g.share is None else 100 * g.share), ".0f", " %"))
    print(figure("overhead / run", each(lambda g: g.overhead), ".2f", " CPU s"))


def report(batch: str, flags: Sequence[str], jobs: int, sides: dict[str, list[Graded]], labels: dict[str, str]) -> None:
    print(f"batch {batch}: rob1a grade {' '.join(flags)} --jobs {jobs}  ({len(sides['this'])} rounds"
          + (", alternating" if "other" in sides else "") + "; each round's figure in brackets)")
    for name, graded in sides.items():
        report_side(labels[name], graded)
    if "other" not in sides:
        return
    pairs = list(zip(sides["this"], sides["other"]))
    for label, get in (("wall", lambda g: g.wall), ("CPU", lambda g: g.cpu)):
        print(figure(f"this/other {label}", [ratio(get(a), get(b)) for a, b in pairs], ".2f")
              + "  (median of the rounds' ratios)")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--other", type=Path, help="another checkout (with its .venv) to grade the same batch")
    parser.add_argument("--batch", choices=("lite", "programs", "both"), default="both")
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--jobs", type=int, default=os.cpu_count() or 2, help="rob1a grade --jobs (default: cores)")
    parser.add_argument("--timeout", type=float, default=3600.0, help="wall seconds one grading may take")
    args = parser.parse_args()
    if args.rounds < 1 or args.jobs < 1:
        parser.error("--rounds and --jobs must be at least 1")
    checkouts = {"this": HERE} | ({"other": args.other.resolve()} if args.other else {})
    labels = {name: f"{name} ({path})" for name, path in checkouts.items()}
    for path in checkouts.values():
        checkout_python(path)
    if not become_subreaper():
        print("(not a child subreaper here: orphaned descendants' CPU is not counted)", file=sys.stderr)
    with tempfile.TemporaryDirectory(prefix="rob1a-grade-bench-subs-") as tmp:
        programs = students_submissions(Path(tmp) / "submissions") if args.batch != "lite" else Path(tmp)
        for batch in ("lite", "programs") if args.batch == "both" else (args.batch,):
            flags = batch_flags(batch, programs)
            sides: dict[str, list[Graded]] = {name: [] for name in checkouts}
            for k in range(args.rounds):
                order = list(checkouts) if k % 2 == 0 else list(reversed(checkouts))
                for name in order:
                    print(f"[{batch} round {k + 1}/{args.rounds}: {name}]", file=sys.stderr, flush=True)
                    sides[name].append(grade_once(checkouts[name], flags, args.jobs, args.timeout))
            report(batch, flags, args.jobs, sides, labels)


if __name__ == "__main__":
    main()
