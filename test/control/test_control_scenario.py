"""Scenario files: format, validation errors that name file / task / field / value, the runner."""

from __future__ import annotations

import json
import math

import pytest
import yaml

from rob1a_control.errors import ScenarioError
from rob1a_control.observation import Observation
from rob1a_interfaces.robot import load_robot
from rob1a_control.runner import ScenarioRunner
from rob1a_control.scenario import build_tasks, load_scenario, parse_scenario
from rob1a_control.tasks import Move, Stop, TaskResult, Turn, WallFollow


@pytest.fixture(scope="module")
def robots():
    from pathlib import Path

    base = Path(__file__).resolve().parents[2] / "src" / "rob1a_config" / "robots"
    return {name: load_robot(base / f"{name}.yaml") for name in ("rob1a", "p3dx")}


def write(tmp_path, text: str):
    path = tmp_path / "scn.yaml"
    path.write_text(text)
    return path


def test_every_shipped_scenario_loads_and_builds(config_dir, robots):
    files = sorted((config_dir / "scenarios").glob("*.yaml"))
    assert len(files) >= 4
    for path in files:
        scenario = load_scenario(path)
        robot = load_robot(scenario.robot_path())
        tasks = build_tasks(scenario, robot)
        assert len(tasks) == len(scenario.tasks) >= 1


def test_format_with_defaults_bare_words_and_names(tmp_path, robots):
    scenario = load_scenario(write(tmp_path, """
robot: rob1a
tasks:
  - turn: {by_deg: 90}
  - stop
  - move: {distance: 0.5, name: leg}
  - wall_follow: {side: left, set_point: 0.3, until: {distance: 2}}
"""))
    assert scenario.name == "scn" and scenario.period == 0.05 and scenario.robot == "rob1a"
    assert [t.kind for t in scenario.tasks] == ["turn", "stop", "move", "wall_follow"]
    assert scenario.tasks[2].name == "leg"
    tasks = build_tasks(scenario, robots["rob1a"])
    assert [type(t) for t in tasks] == [Turn, Stop, Move, WallFollow]
    assert tasks[0].using == "odometry"
    assert tasks[3].measurement.weights == {"left": 1.0}


def test_robot_path_relative_to_the_scenario_file(tmp_path, config_dir):
    (tmp_path / "robots").mkdir()
    (tmp_path / "robots" / "mine.yaml").write_text((config_dir / "robots" / "rob1a.yaml").read_text())
    scenario = load_scenario(write(tmp_path, "robot: robots/mine.yaml\ntasks: [stop]\n"))
    assert scenario.robot_path() == tmp_path / "robots" / "mine.yaml"
    with pytest.raises(ScenarioError, match=r"scn.yaml: robot: unknown robot 'nobot'"):
        load_scenario(write(tmp_path, "robot: nobot\ntasks: [stop]\n")).robot_path()


@pytest.mark.parametrize(
    "text, where, message",
    [
        ("tasks: []", "tasks", "must be a non-empty list of tasks, got []"),
        ("- stop", "", "a scenario must be a mapping"),
        ("tasks: [stop]\nspeed: 3", "speed", "unknown field (known fields: name, description, robot, period, max_collisions, run, tasks)"),
        ("period: 0\ntasks: [stop]", "period", "must be > 0, got 0"),
        ("period: fast\ntasks: [stop]", "period", "must be a finite number, got 'fast'"),
        ("tasks: [jump]", "tasks[0]", "unknown task 'jump' (known tasks: turn, move, stop"),
        ("tasks: [{turn: {by_deg: 90}, move: {distance: 1}}]", "tasks[0]", "exactly one task name"),
        ("tasks: [{turn: {by_deg: ninety}}]", "tasks[0].turn.by_deg", "must be a finite number, got 'ninety'"),
        ("tasks: [{turn: {by_deg: 90, speeed: 40}}]", "tasks[0].turn.speeed", "unknown field (known fields: by_deg"),
        ("tasks: [{turn: {}}]", "tasks[0].turn", "give exactly one of 'by_deg' and 'to_heading' (neither given)"),
        ("tasks: [{turn: {by_deg: 9, to_heading: 9, using: compass}}]", "tasks[0].turn", "(both given)"),
        ("tasks: [{turn: {to_heading: 90}}]", "tasks[0].turn.using", "to_heading needs 'using: compass'"),
        ("tasks: [{turn: {to_heading: 400, using: compass}}]", "tasks[0].turn.to_heading", "must be <= 360, got 400"),
        ("tasks: [{turn: {by_deg: 9, using: gps}}]", "tasks[0].turn.using", "must be one of odometry, compass; got 'gps'"),
        ("tasks: [{turn: {by_deg: 9, speed: 120}}]", "tasks[0].turn.speed", "must be <= 100, got 120"),
        ("tasks: [{turn: {by_deg: 9, speed: 20, min_speed: 30}}]", "tasks[0].turn.min_speed", "must not exceed speed"),
        ("tasks: [{turn: {by_deg: 9, samples: 2.5}}]", "tasks[0].turn.samples", "must be an integer, got 2.5"),
        ("tasks: [{move: {distance: 0}}]", "tasks[0].move.distance", "must not be 0"),
        ("tasks: [{move: {until_front: 0.2, safety_stop: 0.3}}]", "tasks[0].move.safety_stop", "must be below until_front"),
        ("tasks: [stop, {stop: {duration: -1}}]", "tasks[1].stop.duration", "must be >= 0, got -1"),
        ("tasks: [{stop: {wait_still: maybe}}]", "tasks[0].stop.wait_still", "must be true or false, got 'maybe'"),
        ("tasks: [{stop: {name: two words}}]", "tasks[0].stop.name", "must be one word"),
        ("tasks: [{stop: [1]}]", "tasks[0].stop", "must be a mapping of fields, got [1]"),
        ("tasks: [{wall_follow: {side: left, set_point: 0.3}}]", "tasks[0].wall_follow.until", "missing required field"),
        ("tasks: [{wall_follow: {side: up, set_point: 0.3, until: {distance: 1}}}]", "tasks[0].wall_follow.side",
         "must be one of left, right, auto; got 'up'"),
        ("tasks: [{wall_follow: {side: left, set_point: 0.3, until: {}}}]", "tasks[0].wall_follow.until",
         "needs at least one end condition"),
        ("tasks: [{wall_follow: {side: left, set_point: 0.3, until: {forever: true}}}]",
         "tasks[0].wall_follow.until.forever", "unknown field"),
        ("tasks: [{wall_follow: {side: left, set_point: 0.3, until: {back_at_start: {radius: 0}}}}]",
         "tasks[0].wall_follow.until.back_at_start.radius", "must be > 0, got 0"),
        ("tasks: [{wall_follow: {side: left, set_point: 0.3, until: {distance: 1}, controller: {type: fuzzy}}}]",
         "tasks[0].wall_follow.controller.type", "must be one of bang_bang, p, sqrt, pd, pid; got 'fuzzy'"),
        ("tasks: [{wall_follow: {side: left, set_point: 0.3, until: {distance: 1}, controller: {type: pd, kp: 1}}}]",
         "tasks[0].wall_follow.controller.kd", "missing required field"),
        ("tasks: [{wall_follow: {side: left, set_point: 0.3, until: {distance: 1}, controller: {type: p, kp: 1, kd: 2}}}]",
         "tasks[0].wall_follow.controller.kd", "unknown field (known fields: delta_max, kp, type)"),
        ("tasks: [{wall_follow: {side: left, set_point: 0.3, until: {distance: 1}, sensing: {mode: avg}}}]",
         "tasks[0].wall_follow.sensing.mode", "must be one of min, weighted; got 'avg'"),
        ("tasks: [{wall_follow: {side: left, set_point: 0.3, until: {distance: 1}, sensing: {sonars: {s1: -1}}}}]",
         "tasks[0].wall_follow.sensing.sonars.s1", "must be > 0, got -1"),
        ("tasks: [{free_direction: {exclude: [up]}}]", "tasks[0].free_direction.exclude[0]", "must be one of front"),
        ("tasks: [{turn_side: {angle_deg: 270}}]", "tasks[0].turn_side.angle_deg", "must be <= 180, got 270"),
        ("tasks: [{wander: {seed: 1.5}}]", "tasks[0].wander.seed", "must be an integer, got 1.5"),
        ("tasks: [{stop: {timeout: 0}}]", "tasks[0].stop.timeout", "must be > 0, got 0"),
        ("tasks: [{turn: {by_deg: 9, grid_deg: 0}}]", "tasks[0].turn.grid_deg", "must be > 0, got 0"),
        ("tasks: [{turn: {by_deg: 9, using: compass, grid_deg: 90}}]", "tasks[0].turn.grid_deg",
         "needs 'using: odometry'"),
        ("tasks: [{turn_side: {using: compass, grid_deg: 90}}]", "tasks[0].turn_side.grid_deg", "needs 'using: odometry'"),
        ("tasks: [{turn_side: {tolerance_deg: 0}}]", "tasks[0].turn_side.tolerance_deg", "must be > 0, got 0"),
        ("tasks: [{free_direction: {grid_deg: 400}}]", "tasks[0].free_direction.grid_deg", "must be <= 360, got 400"),
        ("tasks: [{wall_follow: {side: left, set_point: 0.4, far_limit: 0.3, until: {distance: 1}}}]",
         "tasks[0].wall_follow.far_limit", "must be above set_point (0.4), got 0.3"),
        ("tasks: [{wall_follow: {side: left, set_point: 0.4, lost_hold: -1, until: {distance: 1}}}]",
         "tasks[0].wall_follow.lost_hold", "must be >= 0, got -1"),
        ("tasks: [{wall_follow: {side: left, set_point: 0.4, front_hold: x, until: {distance: 1}}}]",
         "tasks[0].wall_follow.front_hold", "must be a finite number, got 'x'"),
        ("tasks: [{wall_follow: {side: left, set_point: 0.4, corner_clear: 0.7, until: {distance: 1}}}]",
         "tasks[0].wall_follow.corner_clear", "goes with corner_turn"),
        ("tasks: [{wall_follow: {side: left, set_point: 0.4, corner_turn: 0.4, corner_clear: 0.3, until: {distance: 1}}}]",
         "tasks[0].wall_follow.corner_clear", "must be above corner_turn (0.4), got 0.3"),
        ("tasks: [{wall_follow: {side: left, set_point: 0.4, until: {dead_end_spin: 120}}}]",
         "tasks[0].wall_follow.until.dead_end_spin", "watches the corner spin: give corner_turn too"),
        ("tasks: [{wall_follow: {side: left, set_point: 0.4, corner_turn: 0.4, until: {dead_end_spin: 400}}}]",
         "tasks[0].wall_follow.until.dead_end_spin", "must be <= 360, got 400"),
    ],
)
def test_validation_names_file_task_field_and_value(tmp_path, text, where, message):
    path = write(tmp_path, text)
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    error = info.value
    assert error.source == str(path)
    assert error.where == where
    assert message in str(error)
    assert str(error).startswith(f"{path}: {where + ': ' if where else ''}")


@pytest.mark.parametrize(
    "robot, text, where, message",
    [
        ("rob1a", "tasks: [{move: {distance: 1, sensors: [s3]}}]", "tasks[0].move.sensors[0]",
         "robot 'rob1a' has no sonar 's3' (sonars: front, back, left, right)"),
        ("rob1a", "tasks: [{move: {distance: 1, sensors: up}}]", "tasks[0].move.sensors[0]",
         "robot 'rob1a' has no sonar 'up'"),
        ("p3dx", "tasks: [{wall_follow: {side: left, set_point: 0.3, until: {distance: 1},"
         " sensing: {sonars: {front: 1.0}}}}]", "tasks[0].wall_follow.sensing.sonars[0]",
         "robot 'p3dx' has no sonar 'front'"),
    ],
)
def test_robot_dependent_errors_are_raised_when_building(tmp_path, robots, robot, text, where, message):
    scenario = load_scenario(write(tmp_path, text))
    with pytest.raises(ScenarioError) as info:
        build_tasks(scenario, robots[robot])
    assert info.value.where == where
    assert message in str(info.value)


def test_robot_without_a_compass_is_refused_for_compass_turns(tmp_path, config_dir):
    data = yaml.safe_load((config_dir / "robots" / "rob1a.yaml").read_text())
    del data["compass"]
    from rob1a_interfaces.robot import parse_robot

    robot = parse_robot(data, "nocompass.yaml")
    scenario = load_scenario(write(tmp_path, "tasks: [{turn: {by_deg: 9, using: compass}}]"))
    with pytest.raises(ScenarioError, match=r"tasks\[0\]\.turn\.using: robot 'rob1a' has no compass"):
        build_tasks(scenario, robot)


def test_unreadable_and_invalid_yaml(tmp_path):
    with pytest.raises(ScenarioError, match="cannot read scenario file"):
        load_scenario(tmp_path / "nope.yaml")
    with pytest.raises(ScenarioError, match="not valid YAML"):
        load_scenario(write(tmp_path, "tasks: [stop"))


# --- runner ------------------------------------------------------------------------------
def obs(t, tl=0, tr=0, **sonars):
    return Observation(time=t, sonars=sonars, heading=None, ticks_left=tl, ticks_right=tr)


def test_runner_moves_to_the_next_task_in_the_same_tick_and_reports(robots):
    scenario = parse_scenario({"name": "two", "tasks": [
        {"stop": {"wait_still": False}},
        {"move": {"distance": 0.1, "settle_time": 0.0, "slow_down": 0.0}},
    ]}, source="two.yaml")
    runner = ScenarioRunner(scenario, robots["rob1a"])
    step = runner.step(obs(0.0))
    assert (step.index, step.task, step.state) == (1, "move", "moving")   # stop finished at once
    assert step.state_text == "1 move moving"
    assert step.command.left > 0 and step.result is TaskResult.RUNNING
    n = round(0.1 / (2 * math.pi * 0.03 / 200))
    step = runner.step(obs(1.0, n, n))
    assert step.result is TaskResult.SUCCEEDED and step.command.is_stop
    assert step.state_text == "1 move succeeded"
    assert runner.step(obs(1.05, n, n)).command.is_stop                  # keeps commanding zero
    result = runner.result.as_dict()
    assert result["result"] == "succeeded" and result["reason"] == "all 2 tasks succeeded"
    assert result["sim_time_s"] == pytest.approx(1.0)
    assert result["distance_m"] == pytest.approx(0.1, abs=1e-3)
    assert [t["result"] for t in result["tasks"]] == ["succeeded", "succeeded"]
    json.dumps(result)                                                   # JSON-ready


def test_runner_stops_at_the_first_failure(robots):
    scenario = parse_scenario({"tasks": [
        {"move": {"distance": 1.0}}, {"stop": None},
    ]}, source="fail.yaml")
    runner = ScenarioRunner(scenario, robots["rob1a"])
    runner.step(obs(0.0, front=1.0))
    step = runner.step(obs(0.05, 5, 5, front=0.05))
    assert step.result is TaskResult.FAILED and step.command.is_stop
    result = runner.result
    assert result.reason.startswith("task 0 (move) failed: safety stop")
    reports = result.as_dict()["tasks"]
    assert reports[0]["result"] == "failed"
    assert reports[1]["result"] == "running" and reports[1]["reason"] == "not started"
