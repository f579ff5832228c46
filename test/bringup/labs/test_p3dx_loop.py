"""Report 003 on the P3-DX: one wall-follow loop in the arena, closed within 7 cm by ground
truth with zero collisions, for both sensing methods at both speeds; the new scenario and
scene fields fail with located one-line errors; ``rob1a compare`` writes Table II."""

from __future__ import annotations

import csv

import pytest

from rob1a_bringup.labs.compare import DEFAULT_GAINS, LoopVariant, compare, loop_scenario
from rob1a_bringup.labs.sweep import run_once, stack_settings
from rob1a_control import Observation, ScenarioError, TaskResult, judge_collisions, parse_scenario
from rob1a_control.tasks import BackAtStart, WallEnd, WallFollow
from rob1a_interfaces.config import ConfigError, resolve_config
from rob1a_sim import load_robot, load_scene, parse_scene

P3DX = load_robot("p3dx")


@pytest.fixture(scope="module")
def arena():
    return load_scene("p3dx_arena")


def _floor_area(scene) -> float:
    outer = [w for w in scene.walls][:6]   # the room's closed polyline comes first
    pts = [w.a for w in outer]
    return 0.5 * abs(sum(x0 * y1 - x1 * y0 for (x0, y0), (x1, y1) in zip(pts, pts[1:] + pts[:1])))


def test_arena_is_a_15_m2_p3dx_room(arena):
    assert arena.robot == "p3dx"
    assert _floor_area(arena) == pytest.approx(15.0, abs=0.5)


@pytest.fixture(scope="module")
def table(tmp_path_factory):
    """Table II of the reference: both methods at both speeds, seed 3 (turn and direction drawn)."""
    variants = [LoopVariant(m, DEFAULT_GAINS[m][k], seed=3, setting=("slow", "fast")[k])
                for m in DEFAULT_GAINS for k in (0, 1)]
    rows = compare(variants, tmp_path_factory.mktemp("table"), scene="p3dx_arena", jobs=2)
    return {(r.values["method"], r.values["setting"]): r.values for r in rows}


@pytest.mark.parametrize("method", list(DEFAULT_GAINS))
@pytest.mark.parametrize("setting", ["slow", "fast"])
def test_reference_loop_closes_within_7_cm_without_collisions(table, method, setting):
    row = table[(method, setting)]
    assert row["result"] == "succeeded", row["reason"]
    assert row["collisions"] == 0
    assert row["loop_closure_m"] <= 0.07
    assert row["distance_m"] > 15.0          # a whole loop round the room, not a shortcut
    assert row["navigation_error_cm"] > 0
    assert row["loop_collisions"] == 0        # the wall-follow task's own count (ground truth)


def test_weighted_beats_min_at_the_fast_setting_as_report_003_found(table):
    fast_min, fast_weighted = table[("min", "fast")], table[("weighted", "fast")]
    assert fast_weighted["navigation_error_cm"] < fast_min["navigation_error_cm"]
    # and the fast setting is faster than the slow one for each method
    for method in DEFAULT_GAINS:
        assert table[(method, "fast")]["loop_time_s"] < table[(method, "slow")]["loop_time_s"]


def test_shipped_loop_scenario_closes_counter_clockwise_too(tmp_path, arena):
    """The seeded direction: seed 4 draws ccw (wall on the right)."""
    variant = LoopVariant("weighted", 7.5, seed=4)
    assert variant.drawn()[1] == "ccw"
    row = compare([variant], tmp_path, scene="p3dx_arena")[0].values
    assert (row["result"], row["collisions"]) == ("succeeded", 0) and row["loop_closure_m"] <= 0.07


def test_compare_writes_table_ii_traces_and_reproducible_scenarios(tmp_path):
    rows = compare([LoopVariant("min", 1.6, seed=1, direction="cw", setting="fast")], tmp_path, scene="p3dx_arena")
    with open(tmp_path / "table.csv") as f:
        table = list(csv.DictReader(f))
    assert [r["variant"] for r in table] == [rows[0].values["variant"]]
    assert float(table[0]["loop_time_s"]) > 0 and int(table[0]["collisions"]) == 0
    md = (tmp_path / "table.md").read_text()
    assert "Navigation error (report's sum)" in md and "| min | 1.6 | fast |" in md
    assert (tmp_path / "traces.png").read_bytes()[:4] == b"\x89PNG"
    written = tmp_path / "scenarios" / f"{rows[0].values['variant']}.yaml"
    # the written file is a scenario `rob1a run --scenario` accepts: the same run again
    again = run_once(load_scene("p3dx_arena"), written, 1, stack_settings("lab", sonars=P3DX.sonar_names))
    assert again.tasks[2]["metrics"]["loop_closure_m"] == rows[0].values["loop_closure_m"]


def test_compare_cli_rejects_a_bad_method_in_one_line(capsys):
    from rob1a_bringup.cli import main

    assert main(["compare", "--methods", "max", "-o", "/tmp/never"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "unknown method 'max'" in err
    assert main(["compare", "--scene", "nowhere", "-o", "/tmp/never"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("rob1a compare: error: unknown scene 'nowhere'")


def test_ground_truth_loop_without_pose_fails_with_a_reason():
    task = WallFollow(P3DX, side="left", set_point=0.23,
                      until=WallEnd(back_at_start=BackAtStart(radius=0.07, using="ground_truth")))
    assert task.needs_ground_truth
    step = task.step(Observation(time=0.0, sonars={}, heading=None, ticks_left=0, ticks_right=0))
    assert step.result is TaskResult.FAILED and "carry no pose" in step.reason


def test_runner_asks_for_ground_truth_only_when_a_task_needs_it():
    from rob1a_control import ScenarioRunner

    data = loop_scenario(LoopVariant("min", 1.3, 1))
    assert ScenarioRunner(parse_scenario(data), P3DX).needs_ground_truth
    data["tasks"][2]["wall_follow"]["until"]["back_at_start"]["using"] = "odometry"
    assert not ScenarioRunner(parse_scenario(data), P3DX).needs_ground_truth


@pytest.mark.parametrize("text, where, message", [
    ("max_collisions: -1\ntasks: [stop]", "max_collisions", "must be >= 0, got -1"),
    ("max_collisions: many\ntasks: [stop]", "max_collisions", "must be an integer, got 'many'"),
    ("tasks:\n  - wall_follow: {side: left, set_point: 0.2, until: {back_at_start: {using: gps}}}",
     "tasks[0].wall_follow.until.back_at_start.using", "must be one of odometry, ground_truth; got 'gps'"),
    ("tasks:\n  - wall_follow: {side: left, set_point: 0.2, speed_sonars: [s0], until: {distance: 1}}",
     "tasks[0].wall_follow.speed_sonars", "give speed_gain too"),
    ("tasks:\n  - wall_follow: {side: left, set_point: 0.2, speed_gain: 0, until: {distance: 1}}",
     "tasks[0].wall_follow.speed_gain", "must be > 0, got 0"),
])
def test_new_scenario_fields_fail_with_located_errors(tmp_path, text, where, message):
    from rob1a_control import load_scenario

    path = tmp_path / "bad.yaml"
    path.write_text(text)
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    assert str(info.value) == f"{path}: {where}: {message}" or (
        str(info.value).startswith(f"{path}: {where}: ") and message in str(info.value))


def test_unknown_speed_sonar_is_named_with_the_robot():
    from rob1a_control import build_tasks

    data = {"tasks": [{"wall_follow": {"side": "left", "set_point": 0.2, "speed_gain": 1.0,
                                       "speed_sonars": ["s0", "s99"], "until": {"distance": 1.0}}}]}
    with pytest.raises(ScenarioError, match=r"tasks\[0\]\.wall_follow\.speed_sonars\[1\]: robot 'p3dx' has no sonar 's99'"):
        build_tasks(parse_scenario(data, source="x.yaml"), P3DX)


def test_scene_robot_field_is_read_and_checked():
    base = {"name": "s", "walls": [{"points": [[0, 0], [1, 0]]}], "start": {"x": 0.5, "y": 0.5}}
    assert parse_scene(dict(base)).robot is None
    assert parse_scene({**base, "robot": "p3dx"}).robot == "p3dx"
    with pytest.raises(ConfigError, match=r"^x\.yaml: robot: must be a robot name or a path, got 3$"):
        parse_scene({**base, "robot": 3}, "x.yaml")


def test_a_run_that_hit_walls_does_not_say_plain_succeeded():
    ok = TaskResult.SUCCEEDED
    assert judge_collisions(ok, "all 3 tasks succeeded", 0, 0) == (ok, "all 3 tasks succeeded")
    failed = judge_collisions(ok, "all 3 tasks succeeded", 3, 0)
    assert failed.result is TaskResult.FAILED and "3 collisions with the walls (limit 0)" in failed.reason
    assert judge_collisions(ok, "done", 2, 2).result is ok
    unlimited = judge_collisions(ok, "done", 1, None)
    assert unlimited.result is ok and unlimited.reason == "done, with 1 collision with the walls"
    already = judge_collisions(TaskResult.FAILED, "timeout", 5, 0)
    assert already.result is TaskResult.FAILED and "timeout" in already.reason


def test_shipped_loop_scenarios_name_the_p3dx_and_the_collision_limit():
    from rob1a_control import load_scenario

    for name in ("p3dx_loop_min", "p3dx_loop_weighted"):
        scenario = load_scenario(resolve_config("scenarios", name))
        assert scenario.robot == "p3dx" and scenario.max_collisions == 0
