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
from rob1a_bringup.run.inputs import choose_robot
from rob1a_control import DiffDrive, Observation, ScenarioRunner, TaskResult, judge_collisions, load_scenario
from rob1a_control.angles import compass_from_quaternion
from rob1a_filters import SensorFilter, compass_from_yaw, parse_chain_spec, quaternion_from_yaw, \
    yaw_from_compass, yaw_from_quaternion
from rob1a_interfaces.heading import compass_to_yaw, yaw_to_quaternion
from rob1a_sim import Simulation
from rob1a_sim.engine import TickReadings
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
                 "real_time_factor": 1.0, "max_sim_time": MAX_TIME, "sonars": list(sonars), "markers": False}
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


class _StandStill:
    """The marks' stand-still test (rob1a_sim.marks), to see how close runs come to 5 s."""

    def __init__(self, pose: Any) -> None:
        self.longest = 0.0
        self._since: float | None = None
        self._last = pose

    def update(self, r: TickReadings, dt: float) -> None:
        if r.tick > 0:
            speed = math.hypot(r.pose.x - self._last.x, r.pose.y - self._last.y) / dt
            turn = abs(math.remainder(r.pose.yaw - self._last.yaw, math.tau)) / dt
            if speed < STILL_SPEED and turn < STILL_TURN_RATE:
                self._since = r.time - dt if self._since is None else self._since
                self.longest = max(self.longest, r.time - self._since)
            else:
                self._since = None
        self._last = r.pose


class _FilterStage:
    """The filter node: each fresh raw message through its own chain, as the topics carry it
    (float32 ranges, the heading through the Imu quaternion); holds the latest of each, as
    the control node does."""

    def __init__(self, settings: StackSettings, sonar_names: Sequence[str]) -> None:
        sonar_spec = parse_chain_spec(list(settings.sonar_chain))
        self._use_filtered = settings.use_filtered
        self._sonar_filters = {name: SensorFilter.for_range(sonar_spec, reset_after=settings.sonar_reset_gap)
                               for name in sonar_names if name in settings.filtered_sonars}
        self._heading_filter = SensorFilter.for_heading(parse_chain_spec(list(settings.heading_chain), angular=True))
        self.sonars: dict[str, float] = {}
        self.heading: float | None = None

    def update(self, r: TickReadings) -> None:
        for name in r.fresh_sonars:
            raw = _f32(r.sonar_ranges[name])
            if not self._use_filtered:
                self.sonars[name] = raw
            elif name in self._sonar_filters:
                self.sonars[name] = _f32(self._sonar_filters[name].update(raw))
        if r.heading_fresh and r.heading_deg is not None:
            q = yaw_to_quaternion(compass_to_yaw(r.heading_deg))
            if self._use_filtered:
                value = self._heading_filter.update(compass_from_yaw(yaw_from_quaternion(*q)))
                if math.isfinite(value):
                    q = quaternion_from_yaw(yaw_from_compass(value))
            self.heading = compass_from_quaternion(*q)


class _ControlStage:
    """The control node: one ScenarioRunner iteration each time the control period is due."""

    def __init__(self, runner: ScenarioRunner, robot: Any, period_s: float, trace: list | None) -> None:
        self.runner = runner
        self._drive = DiffDrive.from_robot(robot)
        self._period_ns = round(period_s * NS_PER_S)
        self._ground_truth = runner.needs_ground_truth
        self._next_due: int | None = None
        self._trace = trace

    def update(self, r: TickReadings, inputs: _FilterStage, sim: Simulation) -> None:
        stamp = r.time_ns
        if self._next_due is not None and stamp < self._next_due - self._period_ns // 100:
            return
        truth = self._ground_truth
        step = self.runner.step(Observation(
            time=stamp / NS_PER_S, sonars=dict(inputs.sonars), heading=inputs.heading,
            ticks_left=round(float(r.ticks[0])), ticks_right=round(float(r.ticks[1])),
            pose=(r.pose.x, r.pose.y, r.pose.yaw) if truth else None, collisions=r.collisions if truth else None))
        if self._trace is not None:
            self._trace.append((r.time, r.pose, step.state_text, dict(inputs.sonars)))
        v, omega = self._drive.percent_to_twist(step.command.left, step.command.right)
        sim.command_twist(float(v), float(omega))
        due = stamp if self._next_due is None else self._next_due
        while due <= stamp:
            due += self._period_ns
        self._next_due = due


def run_once(scene, scenario_path: str | Path, seed: int, settings: StackSettings, *,
             challenge: str = "", max_time: float = MAX_TIME, robot: str | None = None,
             trace: list | None = None, runner_out: list | None = None) -> RunRecord:
    """One run of ``scenario_path`` on ``scene`` (a Scene) with sim seed ``seed``.

    The robot is chosen by the rule every run follows (rob1a_bringup.run.inputs.choose_robot:
    the scene's, else ``robot``, else the scenario's, else rob1a). Observations carry the
    ground-truth pose when a task of the scenario needs it. ``trace``: a list that gets
    ``(time, pose, state text, sonars seen by the controller)`` for every control iteration
    (for plots and debugging); ``runner_out`` gets the ScenarioRunner (to read its tasks
    after the run)."""
    started = time.perf_counter()
    scenario = load_scenario(scenario_path)
    robot_data = choose_robot(scene, robot, scenario.robot_path(), what=f"scenario {scenario.name!r}")
    sim = Simulation(robot_data, scene, seed, tick_period=settings.tick_period, physics_step=settings.physics_step)
    runner = ScenarioRunner(scenario, robot_data)
    if runner_out is not None:
        runner_out.append(runner)
    filters = _FilterStage(settings, [s.name for s in sim.sonars])
    control = _ControlStage(runner, robot_data, settings.period or scenario.period, trace)
    budget = min(max_time, sum(task.timeout for task in runner.tasks))
    budget_ns = round(budget * NS_PER_S)
    waypoints = list(scene.waypoints)
    closest = [math.inf] * len(waypoints)
    r = sim.readings
    still = _StandStill(r.pose)
    while True:
        still.update(r, sim.tick_period)
        for i, wp in enumerate(waypoints):
            closest[i] = min(closest[i], math.hypot(r.pose.x - wp.x, r.pose.y - wp.y))
        filters.update(r)
        control.update(r, filters, sim)
        if runner.done:
            break   # control/result: the sim freezes the marks at this tick
        if r.time_ns >= budget_ns:
            break   # the sim's duration: marks frozen here
        r = sim.step()
    sim.finish_marks()
    return _record(sim, scene, scenario, runner, challenge=challenge, seed=seed, budget=budget, closest=closest,
                   longest_still=still.longest, wall=time.perf_counter() - started)


def _record(sim: Simulation, scene: Any, scenario: Any, runner: ScenarioRunner, *, challenge: str, seed: int,
            budget: float, closest: list[float], longest_still: float, wall: float) -> RunRecord:
    result = runner.result
    pose = sim.pose
    no_result = f"no result within the {budget:g} s budget"
    outcome = judge_collisions(result.result if result else TaskResult.FAILED,
                               result.reason if result else no_result, sim.collisions, scenario.max_collisions)
    waypoints = list(scene.waypoints)
    last = waypoints[-1] if waypoints else None
    return RunRecord(
        challenge=challenge, track=scene.name, seed=seed, marks=list(sim.marks.marks),
        score=sim.marks.score, points=float(scene.points or 0.0),
        result=result.result.value if result else "timeout", reason=result.reason if result else no_result,
        sim_time=sim.time, battery=sim.battery, compass_bias_deg=sim.compass_bias_deg,
        collisions=sim.collisions, wall_time=wall,
        end_distance_m=math.hypot(pose.x - last.x, pose.y - last.y) if last else math.nan,
        end_pose=(pose.x, pose.y, pose.yaw), longest_still_s=longest_still,
        green_radii=[wp.green_radius for wp in waypoints],
        closest_m=[math.hypot(pose.x - wp.x, pose.y - wp.y) if getattr(wp, "kind", "pass") == "stop" else c
                   for wp, c in zip(waypoints, closest)],
        tasks=[t.as_dict() for t in (result.tasks if result else runner.reports())],
        final_result=outcome.result.value, final_reason=outcome.reason,
    )
