"""The no-ROS run harness: sim core -> filter chains -> ScenarioRunner, as ``rob1a run`` runs.

One run is the ROS stack of ``rob1a run --run <run> --scenario <scenario>`` with the
middle taken out: the simulator core (``rob1a_sim.Simulation``) -> the filter chains of
the run description's filter node (the filter library's ``SensorFilter``, the same gate
and chain the node builds) -> ``ScenarioRunner`` -> the wheel command, one iteration per
50 ms tick. What goes over the topics is converted as the messages convert it:
``sensor_msgs/Range.range`` is a float32 (raw and filtered), the heading goes through the
Imu quaternion, the wheel command through a ``geometry_msgs/Twist``; the ground-truth
pose reaches the controller only when a task needs it. The marks are frozen
(``sim.finish_marks()``) on the tick where the scenario ends, as the sim node does when
``control/result`` arrives; a run that reaches the time budget (the sum of the scenario's
top-level task timeouts, at most ``max_time``, 600 s as ``rob1a run``) is stopped there.

Used by ``bench/reference_sweep.py``, ``rob1a compare`` and the tests.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from rob1a_bringup.run.description import load_run_description
from rob1a_control import DiffDrive, Observation, ScenarioRunner, TaskResult, judge_collisions, load_scenario
from rob1a_control.angles import compass_from_quaternion
from rob1a_filters import SensorFilter, compass_from_yaw, parse_chain_spec, quaternion_from_yaw, \
    yaw_from_compass, yaw_from_quaternion
from rob1a_interfaces.config import resolve_config
from rob1a_interfaces.heading import compass_to_yaw, yaw_to_quaternion
from rob1a_sim import Simulation, load_robot
from rob1a_sim.marks import STILL_SPEED, STILL_TURN_RATE

__all__ = ["FILTER_DEFAULTS", "MAX_TIME", "RunRecord", "StackSettings", "run_once", "stack_settings"]

NS_PER_S = 1_000_000_000
MAX_TIME = 600.0
"""Sim seconds after which a run is stopped at the latest (``rob1a run --max-time``)."""

FILTER_DEFAULTS = {"sonar_chain": ["median:3", "iir:0.6"], "heading_chain": ["iir:0.6"], "sonar_reset_gap": 1}
"""The filter node's defaults (rob1a_filters.node.PARAMETERS; a test keeps them equal)."""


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
    final_result: str = ""            # the result judged against the scenario's max_collisions
    final_reason: str = ""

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
             trace: list | None = None, runner_out: list | None = None) -> RunRecord:
    """One run of ``scenario_path`` on ``scene`` (a Scene) with sim seed ``seed``.

    The robot is ``robot`` if given, else the scenario's, else the scene's, else rob1a.
    Observations carry the ground-truth pose when a task of the scenario needs it.
    ``trace``: a list that gets ``(time, pose, state text, sonars seen by the controller)``
    for every control iteration (for plots and debugging); ``runner_out`` gets the
    ScenarioRunner (to read its tasks after the run)."""
    started = time.perf_counter()
    scenario = load_scenario(scenario_path)
    robot_data = load_robot(_robot_path(robot, scenario, scene))
    sim = Simulation(robot_data, scene, seed,
                     tick_period=settings.tick_period, physics_step=settings.physics_step)
    runner = ScenarioRunner(scenario, robot_data)
    if runner_out is not None:
        runner_out.append(runner)
    ground_truth = runner.needs_ground_truth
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
                                           ticks_right=round(float(r.ticks[1])),
                                           pose=(r.pose.x, r.pose.y, r.pose.yaw) if ground_truth else None,
                                           collisions=r.collisions if ground_truth else None))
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
    outcome = judge_collisions(result.result if result else TaskResult.FAILED,
                               result.reason if result else f"no result within the {budget:g} s budget",
                               sim.collisions, scenario.max_collisions)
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
        final_result=outcome.result.value, final_reason=outcome.reason,
    )


def _robot_path(robot: str | None, scenario, scene) -> Path:
    """The robot file: the one asked for, else the scenario's, else the scene's, else rob1a."""
    if robot:
        return resolve_config("robots", robot)
    from_scenario = scenario.robot_path()
    if from_scenario is not None:
        return from_scenario
    return resolve_config("robots", getattr(scene, "robot", None) or "rob1a")


