"""Control against the simulator core, in process (no ROS): turns, moves, wall following.

Ground truth comes from the simulator's pose, so these tests measure what the robot did,
not what its sensors believed.
"""

from __future__ import annotations

import math
from pathlib import Path

import pytest

import rob1a_sim
from rob1a_control import DiffDrive, Observation, ScenarioRunner, wrap_180
from rob1a_interfaces.robot import load_robot
from rob1a_control.scenario import load_scenario, parse_scenario
from rob1a_control.tasks import TaskResult

REPO = Path(__file__).resolve().parents[2]
ROBOTS = REPO / "src" / "rob1a_config" / "robots"


def observation(r) -> Observation:
    return Observation(time=r.time, sonars=dict(r.sonar_ranges), heading=r.heading_deg,
                       ticks_left=r.ticks[0], ticks_right=r.ticks[1])


def run(scenario: dict | Path, *, robot: str = "rob1a", scene: str | Path = "basic", seed: int = 3,
        max_time: float = 300.0):
    """Run a scenario in the simulator; returns (sim, runner, trace of (time, pose))."""
    if isinstance(scenario, Path):
        parsed = load_scenario(scenario)
        robot_path = parsed.robot_path()
    else:
        parsed = parse_scenario(scenario, source="test")
        robot_path = ROBOTS / f"{robot}.yaml"
    sim = rob1a_sim.Simulation(robot=rob1a_sim.load_robot(str(robot_path)),
                               scene=rob1a_sim.load_scene(str(scene)), seed=seed)
    data = load_robot(robot_path)
    drive = DiffDrive.from_robot(data)
    runner = ScenarioRunner(parsed, data)
    trace = []
    r = sim.readings
    while r.time <= max_time:
        step = runner.step(observation(r))
        trace.append((r.time, r.pose, step.index))
        if runner.done:
            break
        sim.command_twist(*drive.percent_to_twist(step.command.left, step.command.right))
        r = sim.step()
    assert runner.done, f"scenario still running after {max_time} s: {runner.last_step}"
    return sim, runner, trace


def turned_deg(sim, start_heading: float = 90.0) -> float:
    """Clockwise turn from the start heading, by ground truth."""
    return wrap_180(sim.pose.heading_deg - start_heading)


@pytest.fixture
def scene_with_battery(tmp_path):
    def make(level: float) -> Path:
        path = tmp_path / f"battery_{level}.yaml"
        path.write_text(
            "name: battery_test\n"
            "walls:\n  - {points: [[-3, -3], [3, -3], [3, 3], [-3, 3]], closed: true, thickness: 0.05}\n"
            "start: {x: 0.0, y: 0.0, heading: 90.0}\n"
            f"noise: {{battery: {{min: {level}, max: {level}}}}}\n"
        )
        return path

    return make


@pytest.fixture
def long_wall(tmp_path) -> Path:
    """A 15 m straight wall 0.5 m left of the start, robot 5 degrees off parallel."""
    path = tmp_path / "long_wall.yaml"
    path.write_text(
        "name: long_wall\n"
        "walls:\n  - {points: [[-1, 0.5], [14, 0.5]], closed: false, thickness: 0.05}\n"
        "start: {x: 0.0, y: 0.0, heading: 85.0}\n"
    )
    return path


# --- turns -------------------------------------------------------------------------------
@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize("by_deg", [90, -90])
def test_turn_90_by_odometry_within_2_deg(seed, by_deg):
    sim, runner, _ = run({"tasks": [{"turn": {"by_deg": by_deg}}]}, seed=seed)
    assert runner.result.result is TaskResult.SUCCEEDED
    assert abs(turned_deg(sim) - by_deg) < 2.0
    assert math.hypot(sim.pose.x, sim.pose.y) < 0.01       # in place


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
@pytest.mark.parametrize("by_deg", [90, -90])
def test_turn_90_by_compass_within_2_deg_despite_bias_and_noise(seed, by_deg):
    sim, runner, _ = run({"tasks": [{"turn": {"by_deg": by_deg, "using": "compass"}}]}, seed=seed)
    assert runner.result.result is TaskResult.SUCCEEDED, runner.result.reason
    assert sim.compass_bias_deg != 0.0
    assert abs(turned_deg(sim) - by_deg) < 2.0


# --- moves -------------------------------------------------------------------------------
@pytest.mark.parametrize("level", [0.7, 0.85, 1.0])
def test_move_1m_by_odometry_within_2cm_whatever_the_battery(scene_with_battery, level):
    sim, runner, _ = run({"tasks": [{"move": {"distance": 1.0, "speed": 60}}]},
                         scene=scene_with_battery(level))
    assert sim.battery == pytest.approx(level)
    assert runner.result.result is TaskResult.SUCCEEDED
    assert abs(sim.pose.x - 1.0) < 0.02 and abs(sim.pose.y) < 0.02


@pytest.mark.parametrize("seed", [4, 5, 6])
def test_move_1m_by_odometry_with_drawn_battery_levels(seed):
    sim, runner, _ = run({"tasks": [{"move": {"distance": 1.0}}, {"move": {"distance": -0.5}}]}, seed=seed)
    assert runner.result.result is TaskResult.SUCCEEDED
    assert abs(sim.pose.x - 0.5) < 0.02


@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize("set_point", [0.3, 0.6])
def test_move_until_wall_stops_within_3cm_of_the_set_distance(seed, set_point):
    sim, runner, _ = run({"tasks": [{"move": {"until_front": set_point, "speed": 70}}]}, seed=seed)
    assert runner.result.result is TaskResult.SUCCEEDED, runner.result.reason
    true_front = sim.true_sonar_ranges()["front"]                 # noise-free range to the wall
    assert abs(true_front - set_point) < 0.03


def test_safety_stop_before_a_wall(tmp_path):
    sim, runner, _ = run({"tasks": [{"move": {"distance": 5.0, "safety_stop": 0.2}}]})
    assert runner.result.result is TaskResult.FAILED
    assert "safety stop" in runner.result.reason
    assert sim.collisions == 0
    assert 0.1 < sim.true_sonar_ranges()["front"] < 0.2


# --- wall following ----------------------------------------------------------------------
def follow(long_wall, controller: dict, seed: int = 1):
    sim, runner, trace = run({"tasks": [{"wall_follow": {
        "side": "left", "set_point": 0.3, "speed": 50, "controller": controller,
        "until": {"distance": 9.0}}}]}, scene=long_wall, seed=seed)
    assert runner.result.result is TaskResult.SUCCEEDED, runner.result.reason
    assert sim.collisions == 0
    # the left sonar (0.07 m left of the axle) reads 0.475 - y - 0.07 for a parallel robot
    errors = [(t, 0.475 - (pose.y + 0.07 * math.cos(pose.yaw)) - 0.3) for t, pose, _ in trace]
    return runner, errors


def test_pd_wall_following_holds_the_set_distance(long_wall):
    runner, errors = follow(long_wall, {"type": "pd", "kp": 100.0, "kd": 80.0, "delta_max": 20.0})
    settled = [abs(e) for t, e in errors if t > 8.0]
    assert max(settled) < 0.03
    assert sum(settled) / len(settled) < 0.01
    assert runner.result.tasks[0].metrics["wall_lost_ticks"] == 0


def test_p_wall_following_error_stays_bounded(long_wall):
    """Pure P on a side sonar level with the axle has no damping: the robot weaves about the
    set point (the handout's reason for PD); over a 9 m wall the error stays within 0.2 m and
    the wall is never lost. With the sonar's 0.1 s refresh the weave grows slowly (about
    0.11 -> 0.15 m over 50 s at kp = 30), so a long run needs PD."""
    runner, errors = follow(long_wall, {"type": "p", "kp": 30.0, "delta_max": 8.0})
    late = [abs(e) for t, e in errors if t > 8.0]
    assert max(late) < 0.2
    assert runner.result.tasks[0].metrics["wall_lost_ticks"] == 0


def test_p3dx_weighted_multi_sensor_following(long_wall):
    sim, runner, trace = run({"tasks": [{"wall_follow": {
        "side": "auto", "set_point": 0.3, "speed": 30,
        "controller": {"type": "pid", "kp": 60.0, "ki": 5.0, "kd": 40.0, "integral_max": 0.5, "delta_max": 15.0},
        "sensing": {"mode": "weighted", "sonars": {"s0": 0.75, "s1": 0.55, "s2": 0.5, "s3": 0.25,
                                                    "s4": 0.25, "s5": 0.5, "s6": 0.55, "s7": 0.75}},
        "until": {"distance": 8.0}}}]}, robot="p3dx", scene=long_wall)
    assert runner.result.result is TaskResult.SUCCEEDED
    assert runner.tasks[0].side == "left"
    settled = [abs(0.475 - (pose.y + 0.136) - 0.3) for t, pose, _ in trace if t > 8.0]
    assert max(settled) < 0.03


# --- shipped scenarios -------------------------------------------------------------------
@pytest.mark.parametrize("name", ["square", "wall_follow_basic", "find_free_direction", "p3dx_wall_follow"])
def test_shipped_scenarios_succeed_on_the_basic_scene(name):
    sim, runner, _ = run(REPO / "src" / "rob1a_config" / "scenarios" / f"{name}.yaml", seed=2, max_time=400.0)
    assert runner.result.result is TaskResult.SUCCEEDED, runner.result.reason
    assert sim.collisions == 0
    if name == "square":
        assert math.hypot(sim.pose.x, sim.pose.y) < 0.05         # back at the start corner
    if name == "wall_follow_basic":
        assert math.hypot(sim.pose.x - 2.6, sim.pose.y) < 0.3    # where the following began


@pytest.mark.parametrize("seed", [0, 1])
@pytest.mark.parametrize("name", ["qualify1", "qualify2"])
def test_qualify_scenarios_stop_inside_the_green_disk_of_the_finish(name, seed):
    scene = REPO / "src" / "rob1a_config" / "scenes" / f"{name}.yaml"
    if not scene.exists():
        pytest.skip(f"no {name} track")
    sim, runner, _ = run(REPO / "src" / "rob1a_config" / "scenarios" / f"{name}.yaml", scene=scene, seed=seed)
    assert runner.result.result is TaskResult.SUCCEEDED, runner.result.reason
    finish = sim.scene.waypoints[-1]
    assert math.hypot(sim.pose.x - finish.x, sim.pose.y - finish.y) < finish.green_radius
    assert sim.collisions == 0


@pytest.mark.parametrize("task, check", [
    ({"move": {"distance": 1.0, "speed": 40}}, lambda sim: abs(sim.pose.x - 1.0) < 0.005),
    ({"move": {"distance": 0.013}}, lambda sim: abs(sim.pose.x - 0.013) < 0.003),
    ({"turn": {"by_deg": -90}}, lambda sim: abs(turned_deg(sim) + 90) < 2.0),
])
def test_p3dx_final_approach_does_not_hunt(task, check):
    """The P3-DX's minimum speed covers more than the tolerance in one period; the last
    steps are capped to the remaining error, so the task ends instead of hunting."""
    sim, runner, _ = run({"tasks": [task]}, robot="p3dx", max_time=20.0)
    assert runner.result.result is TaskResult.SUCCEEDED, runner.result.reason
    assert runner.result.time_taken < 5.0
    assert check(sim)
