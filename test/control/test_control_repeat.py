"""The repeat loop (tasks.Repeat, ``- repeat:`` in scenario files) as tables, and its validation.

Observations in, state / result / command out, as test_control_tasks.py. Rob1A: one
odometer tick is 0.942 mm of wheel travel.
"""

from __future__ import annotations

import math
from functools import partial
from pathlib import Path

import pytest

from rob1a_control.errors import ScenarioError
from rob1a_control.observation import Observation
from rob1a_interfaces.robot import load_robot
from rob1a_control.runner import ScenarioRunner
from rob1a_control.scenario import build_tasks, load_scenario, parse_scenario
from rob1a_control.tasks import Move, Repeat, Stop, TaskResult, dead_end_ranges

R, OK, KO = TaskResult.RUNNING, TaskResult.SUCCEEDED, TaskResult.FAILED
INF = math.inf
MPT = 2 * math.pi * 0.03 / 200
ROBOTS = Path(__file__).resolve().parents[2] / "src" / "rob1a_config" / "robots"


@pytest.fixture(scope="module")
def rob1a():
    return load_robot(ROBOTS / "rob1a.yaml")


@pytest.fixture(scope="module")
def p3dx():
    return load_robot(ROBOTS / "p3dx.yaml")


def obs(t: float, tl: int = 0, tr: int = 0, **sonars: float) -> Observation:
    return Observation(time=t, sonars=sonars, heading=None, ticks_left=tl, ticks_right=tr)


def ticks(metres: float) -> int:
    return round(metres / MPT)


def leg(robot, metres: float = 0.1):
    """A body task: move ``metres`` by odometry, no slow-down, no settling."""
    return partial(Move, robot, distance=metres, slow_down=0.0, settle_time=0.0, safety_stop=0.05)


def run_table(task, rows):
    """rows: (observation, expected state or None, expected result, 'fwd' / 'stop' / None)."""
    steps = []
    for i, (o, state, result, command) in enumerate(rows):
        step = task.step(o)
        where = f"row {i} (t={o.time}): got {step}"
        if state is not None:
            assert step.state == state, where
        assert step.result is result, where
        if command == "fwd":
            assert step.command.left > 0 and step.command.right > 0, where
        elif command == "stop":
            assert step.command.is_stop, where
        steps.append(step)
    return steps


OPEN = dict(front=INF, left=0.3, right=INF)        # a corridor: one side open
DEAD = dict(front=0.31, left=0.33, right=0.34)     # the dead end at a lite finish


# --- the loop as a state machine ---------------------------------------------------------
def test_repeat_until_dead_end_checks_before_every_body_task(rob1a):
    task = Repeat(rob1a, body=[leg(rob1a)], dead_end=0.6, max_rounds=5, name="corners")
    d = ticks(0.1)
    steps = run_table(task, [
        (obs(0.0, 0, 0, **OPEN), "round 1 move moving", R, "fwd"),
        (obs(0.1, d, d, **OPEN), "round 2 move moving", R, "fwd"),         # leg done, same tick: next round
        (obs(0.2, 2 * d, 2 * d, **DEAD), None, OK, "stop"),               # leg done, then the dead end
    ])
    assert steps[-1].reason == "dead end after 2 round(s) (front 0.31 m, left 0.33 m, right 0.34 m; all < 0.6 m)"
    metrics = task.metrics()
    assert metrics["rounds"] == 2
    assert metrics["exit_ranges_m"] == {"front": 0.31, "left": 0.33, "right": 0.34}
    assert [(s["round"], s["task"], s["result"]) for s in metrics["steps"]] == [
        (1, "move", "succeeded"), (2, "move", "succeeded")]
    assert task.step(obs(0.3, 2 * d, 2 * d, **OPEN)).result is OK     # finished loops stay finished


def test_repeat_dead_end_between_two_body_tasks_and_at_once(rob1a):
    task = Repeat(rob1a, body=[leg(rob1a), leg(rob1a)], dead_end=0.6)
    d = ticks(0.1)
    steps = run_table(task, [
        (obs(0.0, 0, 0, **OPEN), "round 1 move moving", R, "fwd"),
        (obs(0.1, d, d, **DEAD), None, OK, "stop"),
    ])
    assert "dead end in round 1 before task 1" in steps[-1].reason
    task = Repeat(rob1a, body=[leg(rob1a)], dead_end=0.6)
    steps = run_table(task, [(obs(0.0, **DEAD), None, OK, "stop")])    # already in a dead end: no round
    assert "after 0 round(s)" in steps[0].reason


@pytest.mark.parametrize("sonars, dead", [
    (DEAD, True),
    (dict(DEAD, right=INF), False),                 # an open side: a corner, not a dead end
    (dict(DEAD, front=0.65), False),                # not close enough ahead
    (dict(DEAD, left=-INF), True),                  # closer than the sonar minimum counts as a wall
    ({"front": 0.3, "left": 0.3}, False),           # a sonar that has not reported: no dead end
])
def test_dead_end_test_needs_front_left_and_right(rob1a, sonars, dead):
    holds, ranges = dead_end_ranges(rob1a, obs(0.0, **sonars), 0.6)
    assert holds is dead
    assert set(ranges) == {"front", "left", "right"}


def test_dead_end_uses_the_direction_groups_on_the_p3dx(p3dx):
    walls = dict(s3=0.4, s4=0.5, s0=0.3, s15=0.35, s7=0.3, s8=0.4)
    assert dead_end_ranges(p3dx, obs(0.0, **walls), 0.6)[0] is True
    assert dead_end_ranges(p3dx, obs(0.0, **dict(walls, s8=0.7)), 0.6)[0] is True     # group = nearest
    assert dead_end_ranges(p3dx, obs(0.0, **dict(walls, s7=INF, s8=INF)), 0.6)[0] is False


def test_repeat_fails_after_max_rounds_without_a_dead_end(rob1a):
    task = Repeat(rob1a, body=[leg(rob1a)], dead_end=0.6, max_rounds=2)
    d = ticks(0.1)
    steps = run_table(task, [
        (obs(0.0, 0, 0, **OPEN), "round 1 move moving", R, "fwd"),
        (obs(0.1, d, d, **OPEN), "round 2 move moving", R, "fwd"),
        (obs(0.2, 2 * d, 2 * d, **OPEN), None, KO, "stop"),
    ])
    assert steps[-1].reason == "no dead end after 2 round(s) (front none, left 0.30 m, right none)"


def test_repeat_times_runs_the_body_exactly_n_times(rob1a):
    task = Repeat(rob1a, body=[leg(rob1a), partial(Stop, rob1a, wait_still=False)], times=2)
    d = ticks(0.1)
    steps = run_table(task, [
        (obs(0.0, 0, 0), "round 1 move moving", R, "fwd"),
        (obs(0.1, d, d), "round 2 move moving", R, "fwd"),              # stop ends at once: round 2
        (obs(0.2, 2 * d, 2 * d, **DEAD), None, OK, "stop"),             # no exit test with times
    ])
    assert steps[-1].reason == "2 round(s) done"
    assert [s["kind"] for s in task.metrics()["steps"]] == ["move", "stop", "move", "stop"]


def test_a_failed_body_task_fails_the_loop_naming_round_and_task(rob1a):
    task = Repeat(rob1a, body=[leg(rob1a, 1.0)], dead_end=0.6)
    steps = run_table(task, [
        (obs(0.0, 0, 0, front=1.0, left=0.3, right=INF), "round 1 move moving", R, "fwd"),
        (obs(0.1, 5, 5, front=0.04, left=0.3, right=INF), None, KO, "stop"),
    ])
    assert steps[-1].reason.startswith("round 1, task 0 (move) failed: safety stop: obstacle ahead at 0.040 m")


def test_every_round_gets_fresh_tasks(rob1a):
    made = []

    def factory():
        made.append(Stop(rob1a, wait_still=False))
        return made[-1]

    task = Repeat(rob1a, body=[factory], times=3)
    assert task.step(obs(0.0)).result is OK           # three instant rounds in one tick
    assert len(made) == 3 and len({id(t) for t in made}) == 3
    assert all(t.result is OK for t in made)


@pytest.mark.parametrize("kwargs, message", [
    (dict(body=[]), "at least one task"),
    (dict(body=["x"]), "exactly one of an exit test"),
    (dict(body=["x"], dead_end=0.6, times=2), "exactly one of an exit test"),
    (dict(body=["x"], times=2, max_rounds=3), "max goes with until"),
    (dict(body=["x"], dead_end=0.0), "dead_end must be > 0"),
])
def test_repeat_arguments_are_checked(rob1a, kwargs, message):
    with pytest.raises(ValueError, match=message):
        Repeat(rob1a, **kwargs)


# --- the scenario format -----------------------------------------------------------------
LOOP = {"repeat": {"name": "corners", "until": {"dead_end": 0.6}, "max": 12, "tasks": [
    {"move": {"until_front": 0.31, "speed": 80}},
    {"turn_side": {"angle_deg": 90, "grid_deg": 90}},
]}}


def test_repeat_in_a_scenario_runs_under_the_runner(rob1a):
    scenario = parse_scenario({"name": "lite", "tasks": [LOOP, {"stop": {"wait_still": False}}]}, source="lite.yaml")
    assert scenario.tasks[0].kind == "repeat"
    body = scenario.tasks[0].fields["tasks"]
    assert [b.where for b in body] == ["tasks[0].repeat.tasks[0].move", "tasks[0].repeat.tasks[1].turn_side"]
    tasks = build_tasks(scenario, rob1a)
    assert isinstance(tasks[0], Repeat) and tasks[0].max_rounds == 12 and tasks[0].dead_end == 0.6
    runner = ScenarioRunner(scenario, rob1a)
    step = runner.step(obs(0.0, **OPEN))
    assert step.state_text == "0 corners round 1 move approaching"
    step = runner.step(obs(0.05, **DEAD))            # the move is still settling: the loop does not look
    assert step.index == 0
    result = runner.result
    assert result is None


def test_the_shipped_lite_scenario_is_a_loop(config_dir, rob1a):
    scenario = load_scenario(config_dir / "scenarios" / "lite.yaml")
    loop = build_tasks(scenario, rob1a)[0]
    assert isinstance(loop, Repeat) and loop.dead_end is not None


@pytest.mark.parametrize("repeat, where, message", [
    ("{tasks: [stop]}", "tasks[0].repeat", "give exactly one of 'until' (an exit test) and 'times' (neither given)"),
    ("{times: 2, until: {dead_end: 0.6}, tasks: [stop]}", "tasks[0].repeat", "(both given)"),
    ("{times: 2, max: 3, tasks: [stop]}", "tasks[0].repeat.max", "goes with 'until', not with 'times'"),
    ("{until: {}, tasks: [stop]}", "tasks[0].repeat.until", "needs an exit test (dead_end)"),
    ("{until: {dead_end: 0.6}}", "tasks[0].repeat.tasks", "missing required field"),
    ("{until: {dead_end: 0.6}, tasks: []}", "tasks[0].repeat.tasks", "must be a non-empty list of tasks, got []"),
    ("{until: {dead_end: -1}, tasks: [stop]}", "tasks[0].repeat.until.dead_end", "must be > 0, got -1"),
    ("{until: {wall: 1}, tasks: [stop]}", "tasks[0].repeat.until.wall", "unknown field (known fields: dead_end)"),
    ("{times: 0, tasks: [stop]}", "tasks[0].repeat.times", "must be >= 1, got 0"),
    ("{times: two, tasks: [stop]}", "tasks[0].repeat.times", "must be an integer, got 'two'"),
    ("{until: {dead_end: 0.6}, max: 1.5, tasks: [stop]}", "tasks[0].repeat.max", "must be an integer, got 1.5"),
    ("{times: 2, tasks: [jump]}", "tasks[0].repeat.tasks[0]", "unknown task 'jump'"),
    ("{times: 2, tasks: [stop, {move: {speed: 3}}]}", "tasks[0].repeat.tasks[1].move",
     "give exactly one of 'distance' and 'until_front' (neither given)"),
    ("{times: 2, tasks: [{repeat: {times: 1, tasks: [{turn: {by_deg: x}}]}}]}",
     "tasks[0].repeat.tasks[0].repeat.tasks[0].turn.by_deg", "must be a finite number, got 'x'"),
    ("{times: 2, tasks: [stop], speed: 3}", "tasks[0].repeat.speed", "unknown field"),
])
def test_repeat_validation_names_file_path_field_and_value(tmp_path, repeat, where, message):
    path = tmp_path / "loop.yaml"
    path.write_text(f"tasks:\n  - repeat: {repeat}\n")
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    assert info.value.where == where
    assert message in str(info.value)
    assert str(info.value).startswith(f"{path}: {where}: ")


def test_repeat_robot_dependent_errors_name_the_nested_task(tmp_path, rob1a):
    path = tmp_path / "loop.yaml"
    path.write_text("tasks:\n  - stop\n  - repeat: {times: 2, tasks: [stop, {move: {distance: 1, sensors: [s3]}}]}\n")
    scenario = load_scenario(path)
    with pytest.raises(ScenarioError) as info:
        build_tasks(scenario, rob1a)
    assert info.value.where == "tasks[1].repeat.tasks[1].move.sensors[0]"
    assert "robot 'rob1a' has no sonar 's3'" in str(info.value)
