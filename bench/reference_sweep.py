"""Sweep the reference solutions over shipped and generated lab tracks, without ROS.

For every challenge (qualify1, qualify2, lite, advanced) the reference scenario runs on
the shipped tracks and on tracks generated from seeds 100..119, each with its own sim
seed (so the battery level and the compass bias change from run to run), and the table
says what the simulator's marks were:

    python bench/reference_sweep.py                       # every challenge
    python bench/reference_sweep.py lite advanced --seeds 100-119 --sim-seeds 1-3
    python bench/reference_sweep.py advanced --only-failures --jobs 2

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
import math
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Sequence

import numpy as np

from rob1a_bringup.run_description import load_run_description
from rob1a_control import DiffDrive, Observation, ScenarioRunner, load_scenario
from rob1a_control.angles import compass_from_quaternion
from rob1a_filters import SensorFilter, compass_from_yaw, parse_chain_spec, quaternion_from_yaw, \
    yaw_from_compass, yaw_from_quaternion
from rob1a_interfaces.config import resolve_config
from rob1a_interfaces.heading import compass_to_yaw, yaw_to_quaternion
from rob1a_sim import Simulation, load_robot, load_scene, parse_scene
from rob1a_sim.marks import STILL_SPEED, STILL_TURN_RATE
from rob1a_sim.tracks import generate_track

__all__ = ["CHALLENGES", "Challenge", "RunRecord", "StackSettings", "format_table", "run_once",
           "stack_settings", "sweep"]

NS_PER_S = 1_000_000_000
MAX_TIME = 600.0
"""Sim seconds after which a run is stopped at the latest (``rob1a run --max-time``)."""

FILTER_DEFAULTS = {"sonar_chain": ["median:3", "iir:0.6"], "heading_chain": ["iir:0.6"], "sonar_reset_gap": 1}
"""The filter node's defaults (rob1a_filters.node.PARAMETERS; a test keeps them equal)."""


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


@dataclass(frozen=True)
class StackSettings:
    """What the nodes of a run description would be started with (the parts that matter here)."""

    run: str
    filtered_sonars: tuple[str, ...]   # the filter node's ``sonars``: the others never reach the controller
    sonar_chain: tuple[str, ...]
    heading_chain: tuple[str, ...]
    sonar_reset_gap: int
    use_filtered: bool
    period: float            # control period, 0 = the scenario's
    tick_period: float
    physics_step: float


def stack_settings(run: str = "lab", overrides: dict[str, dict[str, Any]] | None = None, *,
                   sonars: Sequence[str] = ("front", "back", "left", "right")) -> StackSettings:
    """Read the filter, control and sim parameters of run description ``run`` (``sonars``:
    the robot's sonar names, for ``${sonars}``)."""
    variables = {"scene": "", "robot": "rob1a", "scenario": "", "seed": 0, "mode": "fast",
                 "real_time_factor": 1.0, "max_sim_time": MAX_TIME, "sonars": list(sonars)}
    description = load_run_description(run, variables, overrides)
    filters = {**FILTER_DEFAULTS, **_params(description, "rob1a_filters.node:FilterNode")}
    control = _params(description, "rob1a_control.node:ControlNode")
    sim = _params(description, "rob1a_sim.node:SimNode")
    return StackSettings(
        run=description.name, filtered_sonars=tuple(filters.get("sonars", sonars)),
        sonar_chain=tuple(filters["sonar_chain"]), heading_chain=tuple(filters["heading_chain"]),
        sonar_reset_gap=int(filters["sonar_reset_gap"]),
        use_filtered=bool(control.get("use_filtered", True)), period=float(control.get("period", 0.0)),
        tick_period=float(sim.get("tick_period", 0.05)), physics_step=float(sim.get("physics_step", 0.05)),
    )


def _params(description, entry: str) -> dict[str, Any]:
    for node in description.nodes:
        if node.entry == entry:
            return dict(node.parameters)
    return {}


@dataclass
class RunRecord:
    """One run's outcome."""

    challenge: str
    track: str
    seed: int
    marks: list[float]
    score: float
    points: float
    result: str
    reason: str
    sim_time: float
    battery: float
    compass_bias_deg: float
    collisions: int
    wall_time: float = 0.0
    end_distance_m: float = math.nan     # end position to the last waypoint
    end_pose: tuple[float, float, float] = (math.nan, math.nan, math.nan)
    closest_m: list[float] = field(default_factory=list)   # pass: closest approach; stop: end distance
    green_radii: list[float] = field(default_factory=list)
    longest_still_s: float = 0.0      # longest stand-still (as the marks count it) before the end
    tasks: list[dict[str, Any]] = field(default_factory=list)

    @property
    def margin_m(self) -> float:
        """Smallest distance by which the robot stayed inside a green disk (negative: outside)."""
        return min((green - c for green, c in zip(self.green_radii, self.closest_m)), default=math.nan)

    @property
    def full_marks(self) -> bool:
        return bool(self.marks) and all(m >= 1.0 for m in self.marks)


def _f32(value: float) -> float:
    """What a float32 message field (sensor_msgs/Range.range) gives back."""
    return float(np.float32(value))


def run_once(scene, scenario_path: str | Path, seed: int, settings: StackSettings, *,
             challenge: str = "", max_time: float = MAX_TIME, robot: str | None = None,
             trace: list | None = None) -> RunRecord:
    """One run of ``scenario_path`` on ``scene`` (a Scene) with sim seed ``seed``.

    ``trace``: a list that gets ``(time, pose, state text, sonars seen by the controller)``
    for every control iteration (for plots and debugging)."""
    started = time.perf_counter()
    scenario = load_scenario(scenario_path)
    robot_path = resolve_config("robots", robot) if robot else (scenario.robot_path() or resolve_config("robots", "rob1a"))
    robot_data = load_robot(robot_path)
    sim = Simulation(robot_data, scene, seed,
                     tick_period=settings.tick_period, physics_step=settings.physics_step)
    runner = ScenarioRunner(scenario, robot_data)
    drive = DiffDrive.from_robot(robot_data)
    period_ns = round((settings.period or scenario.period) * NS_PER_S)
    sonar_spec = parse_chain_spec(list(settings.sonar_chain))
    heading_spec = parse_chain_spec(list(settings.heading_chain), angular=True)
    sonar_filters = {s.name: SensorFilter.for_range(sonar_spec, reset_after=settings.sonar_reset_gap)
                     for s in sim.sonars if s.name in settings.filtered_sonars}
    heading_filter = SensorFilter.for_heading(heading_spec)
    budget = min(max_time, sum(task.timeout for task in runner.tasks))
    budget_ns = round(budget * NS_PER_S)

    waypoints = list(scene.waypoints)
    closest = [math.inf] * len(waypoints)
    sonars: dict[str, float] = {}      # what the control node holds: the latest of each topic
    heading: float | None = None
    next_due: int | None = None
    r = sim.readings
    still_since: float | None = None
    longest_still = 0.0
    last_pose = r.pose
    while True:
        if r.tick > 0:   # the marks' stand-still test (rob1a_sim.marks), to see how close runs come to 5 s
            dt = sim.tick_period
            speed = math.hypot(r.pose.x - last_pose.x, r.pose.y - last_pose.y) / dt
            turn = abs(math.remainder(r.pose.yaw - last_pose.yaw, math.tau)) / dt
            if speed < STILL_SPEED and turn < STILL_TURN_RATE:
                still_since = r.time - dt if still_since is None else still_since
                longest_still = max(longest_still, r.time - still_since)
            else:
                still_since = None
        last_pose = r.pose
        for i, wp in enumerate(waypoints):
            closest[i] = min(closest[i], math.hypot(r.pose.x - wp.x, r.pose.y - wp.y))
        # --- the filter node: each fresh raw message, through its own chain -----------------
        for name in r.fresh_sonars:
            raw = _f32(r.sonar_ranges[name])
            if settings.use_filtered:
                if name in sonar_filters:
                    sonars[name] = _f32(sonar_filters[name].update(raw))
            else:
                sonars[name] = raw
        if r.heading_fresh and r.heading_deg is not None:
            q = yaw_to_quaternion(compass_to_yaw(r.heading_deg))
            if settings.use_filtered:
                value = heading_filter.update(compass_from_yaw(yaw_from_quaternion(*q)))
                if math.isfinite(value):
                    q = quaternion_from_yaw(yaw_from_compass(value))
            heading = compass_from_quaternion(*q)
        # --- the control node: one iteration when the period is due --------------------------
        stamp = r.time_ns
        if next_due is None or stamp >= next_due - period_ns // 100:
            step = runner.step(Observation(time=stamp / NS_PER_S, sonars=dict(sonars), heading=heading,
                                           ticks_left=round(float(r.ticks[0])),
                                           ticks_right=round(float(r.ticks[1]))))
            if trace is not None:
                trace.append((r.time, r.pose, step.state_text, dict(sonars)))
            v, omega = drive.percent_to_twist(step.command.left, step.command.right)
            sim.command_twist(float(v), float(omega))
            if next_due is None:
                next_due = stamp
            while next_due <= stamp:
                next_due += period_ns
            if runner.done:
                break   # control/result: the sim freezes the marks at this tick
        if stamp >= budget_ns:
            break       # the sim's duration: marks frozen here
        r = sim.step()
    sim.finish_marks()
    result = runner.result
    pose = sim.pose
    last = scene.waypoints[-1] if scene.waypoints else None
    return RunRecord(
        challenge=challenge, track=scene.name, seed=seed, marks=list(sim.marks.marks),
        score=sim.marks.score, points=float(scene.points or 0.0),
        result=result.result.value if result else "timeout",
        reason=result.reason if result else f"no result within the {budget:g} s budget",
        sim_time=sim.time, battery=sim.battery, compass_bias_deg=sim.compass_bias_deg,
        collisions=sim.collisions, wall_time=time.perf_counter() - started,
        end_distance_m=math.hypot(pose.x - last.x, pose.y - last.y) if last else math.nan,
        end_pose=(pose.x, pose.y, pose.yaw),
        longest_still_s=longest_still,
        green_radii=[wp.green_radius for wp in waypoints],
        closest_m=[math.hypot(pose.x - wp.x, pose.y - wp.y) if getattr(wp, "kind", "pass") == "stop" else c
                   for wp, c in zip(waypoints, closest)],
        tasks=[t.as_dict() for t in (result.tasks if result else runner.reports())],
    )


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
