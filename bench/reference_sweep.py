"""Sweep the reference solutions over shipped and generated lab tracks, without ROS.

For every challenge (qualify1, qualify2, lite, advanced) the reference scenario runs on
the shipped tracks and on tracks generated from seeds 100..119, each with its own sim
seed (so the battery level and the compass bias change from run to run), and the table
says what the simulator's marks were:

    python bench/reference_sweep.py                       # every challenge
    python bench/reference_sweep.py lite advanced --seeds 100-119 --sim-seeds 1-3
    python bench/reference_sweep.py advanced --only-failures --jobs 2

The harness itself (one run: ``run_once``) lives in :mod:`rob1a_bringup.labs.sweep`.
One run is the ROS stack of ``rob1a run --run <run> --scenario <scenario>`` with the
middle taken out: the simulator core (``rob1a_sim.Simulation``) -> the filter chains of
the run description's filter node (the filter library's ``SensorFilter``, the same gate
and chain the node builds) -> ``ScenarioRunner`` -> the wheel command, one iteration per
50 ms tick. What goes over the topics is converted as the messages convert it:
``sensor_msgs/Range.range`` is a float32 (raw and filtered), the heading goes through the
Imu quaternion, the wheel command through a ``geometry_msgs/Twist``. The marks are frozen
(``sim.finish_marks()``) on the tick where the scenario ends, as the sim node does when
``control/result`` arrives; a run that reaches the time budget (the sum of the scenario's
top-level task timeouts, at most ``--max-time``, 600 s as ``rob1a run``) is stopped and
marked there.
"""

from __future__ import annotations

import argparse
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from typing import Iterable, Sequence

from rob1a_bringup.labs.sweep import FILTER_DEFAULTS, MAX_TIME, RunRecord, StackSettings, run_once, stack_settings
from rob1a_interfaces.config import resolve_config
from rob1a_sim import load_scene, parse_scene
from rob1a_sim.tracks import generate_track

__all__ = ["CHALLENGES", "Challenge", "FILTER_DEFAULTS", "RunRecord", "StackSettings", "format_table", "run_once",
           "stack_settings", "sweep"]

@dataclass(frozen=True)
class Challenge:
    """A challenge's reference solution: scenario, run description, shipped tracks."""

    name: str
    scenario: str
    run: str
    shipped: tuple[str, ...]


CHALLENGES: dict[str, Challenge] = {
    "qualify1": Challenge("qualify1", "qualify1", "lab", ("qualify1",)),
    "qualify2": Challenge("qualify2", "qualify2", "lab", ("qualify2",)),
    "lite": Challenge("lite", "lite", "lab", ("lite1", "lite2", "lite3")),
    "advanced": Challenge("advanced", "advanced", "advanced", ("advanced1", "advanced2", "advanced3")),
}


# --- the sweep -------------------------------------------------------------------------------
@dataclass(frozen=True)
class Job:
    challenge: str
    scene: str | None          # shipped scene name, or None for a generated track
    track_seed: int | None
    sim_seed: int


def jobs_for(challenge: Challenge, seeds: Iterable[int], shipped_seeds: Iterable[int]) -> list[Job]:
    """The shipped tracks with each of ``shipped_seeds``, then the generated tracks of ``seeds``
    (each with the sim seed equal to its track seed)."""
    out = [Job(challenge.name, name, None, s) for name in challenge.shipped for s in shipped_seeds]
    out += [Job(challenge.name, None, s, s) for s in seeds]
    return out


def _run_job(job: Job, overrides=None, max_time: float = MAX_TIME) -> RunRecord:
    challenge = CHALLENGES[job.challenge]
    settings = stack_settings(challenge.run, overrides)
    if job.scene is not None:
        scene = load_scene(job.scene)
    else:
        track = "lite" if job.challenge == "lite" else job.challenge
        data = generate_track(track, job.track_seed)
        scene = parse_scene(data, f"<generated {track} seed {job.track_seed}>")
    return run_once(scene, resolve_config("scenarios", challenge.scenario), job.sim_seed, settings,
                    challenge=job.challenge, max_time=max_time)


def _run_job_star(args) -> RunRecord:
    return _run_job(*args)


def sweep(challenge: str, seeds: Iterable[int] = range(100, 120), shipped_seeds: Iterable[int] = (1, 2, 3),
          *, jobs: int = 1, overrides=None, max_time: float = MAX_TIME) -> list[RunRecord]:
    """Every run of one challenge (see :func:`jobs_for`)."""
    todo = jobs_for(CHALLENGES[challenge], seeds, shipped_seeds)
    if jobs <= 1:
        return [_run_job(j, overrides, max_time) for j in todo]
    with ProcessPoolExecutor(max_workers=jobs) as pool:
        return list(pool.map(_run_job_star, [(j, overrides, max_time) for j in todo]))


def format_table(records: Sequence[RunRecord], *, only_failures: bool = False) -> str:
    """One line per run, then the share of full-mark runs and the worst cases."""
    if not records:
        return "(no runs)"
    lines = [f"{records[0].challenge}: {len(records)} runs",
             f"{'track':<18} {'seed':>4} {'batt':>5} {'bias':>6}  {'marks per waypoint':<44} {'score':>9}"
             f"  {'result':<9} {'sim s':>6} {'end m':>6} {'margin':>6} {'still':>5}"]
    for r in records:
        if only_failures and r.full_marks:
            continue
        marks = " ".join(f"{m:.2f}" for m in r.marks)
        flag = "" if r.full_marks else "  <-- " + (r.reason if r.result != "succeeded" else "marks lost")
        lines.append(f"{r.track:<18} {r.seed:>4} {r.battery:5.2f} {r.compass_bias_deg:+6.1f}  {marks:<44} "
                     f"{r.score:4.2f}/{r.points:<4g}  {r.result:<9} {r.sim_time:6.1f} {r.end_distance_m:6.3f} {r.margin_m:6.3f} {r.longest_still_s:5.2f}{flag}")
    full = sum(r.full_marks for r in records)
    worst = min(records, key=lambda r: (r.score / r.points if r.points else 0.0, -r.end_distance_m))
    lines.append(f"full marks: {full}/{len(records)} ({100.0 * full / len(records):.0f} %); "
                 f"worst: {worst.track} seed {worst.seed} score {worst.score:.2f}/{worst.points:g}; "
                 f"largest end distance {max(r.end_distance_m for r in records):.3f} m; "
                 f"smallest green margin {min(r.margin_m for r in records):.3f} m; "
                 f"longest stand-still {max(r.longest_still_s for r in records):.2f} s; "
                 f"longest run {max(r.sim_time for r in records):.1f} s sim; "
                 f"wall {sum(r.wall_time for r in records):.1f} s")
    return "\n".join(lines)


def _seed_list(text: str) -> list[int]:
    out: list[int] = []
    for part in text.split(","):
        part = part.strip()
        if not part:
            continue
        if "-" in part:
            a, b = part.split("-", 1)
            out.extend(range(int(a), int(b) + 1))
        else:
            out.append(int(part))
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("challenges", nargs="*", metavar="CHALLENGE",
                        help=f"any of {', '.join(CHALLENGES)} (default: all)")
    parser.add_argument("--seeds", type=_seed_list, default=list(range(100, 120)),
                        help="generated track seeds, e.g. 100-119 or 1,5,9 (default 100-119)")
    parser.add_argument("--sim-seeds", type=_seed_list, default=[1, 2, 3],
                        help="sim seeds for each shipped track (default 1-3)")
    parser.add_argument("--jobs", type=int, default=1, help="worker processes (default 1)")
    parser.add_argument("--max-time", type=float, default=MAX_TIME, help="sim seconds at most per run")
    parser.add_argument("--only-failures", action="store_true", help="list only the runs without full marks")
    args = parser.parse_args(argv)
    unknown = [c for c in args.challenges if c not in CHALLENGES]
    if unknown:
        parser.error(f"unknown challenge {unknown[0]!r} (known: {', '.join(CHALLENGES)})")
    args.challenges = args.challenges or list(CHALLENGES)
    started = time.perf_counter()
    all_full = True
    for name in args.challenges:
        t0 = time.perf_counter()
        records = sweep(name, args.seeds, args.sim_seeds, jobs=args.jobs, max_time=args.max_time)
        print(format_table(records, only_failures=args.only_failures))
        print(f"({time.perf_counter() - t0:.1f} s wall)\n")
        all_full = all_full and all(r.full_marks for r in records)
    print(f"sweep took {time.perf_counter() - started:.1f} s wall")
    return 0 if all_full else 1


if __name__ == "__main__":
    raise SystemExit(main())
