"""Report 003's Table II at its own scale: the p3dx_table2 arena (an 88.5 m loop with the
report's three corner kinds), ``rob1a compare`` printing Table II beside the report's
figures, and the report's orderings (weighted faster than min at both settings; min's
error grows with its speed, the weighted follower's does not)."""

from __future__ import annotations

import contextlib
import csv
import io
import math

import pytest

from rob1a_bringup.labs.compare import REPORT_TABLE_II
from rob1a_control import Observation, ScenarioError, build_tasks, parse_scenario
from rob1a_control.controllers import make_controller
from rob1a_control.tasks import SpeedLaw, WallEnd, WallFollow, WallSensing
from rob1a_sim import check_start_clear, load_robot, load_scene

P3DX = load_robot("p3dx")


@pytest.fixture(scope="module")
def arena():
    return load_scene("p3dx_table2")


def test_arena_loads_for_the_p3dx_and_the_robot_starts_clear(arena):
    assert arena.robot == "p3dx"
    check_start_clear(arena, P3DX)     # raises StartBlockedError naming the wall otherwise
    nearest = min(_point_segment(arena.start.x, arena.start.y, w.a, w.b) for w in arena.walls)
    assert nearest > 2.0               # in the open middle, as the report's runs started


def _point_segment(x, y, a, b) -> float:
    (ax, ay), (bx, by) = a, b
    dx, dy = bx - ax, by - ay
    t = max(0.0, min(1.0, ((x - ax) * dx + (y - ay) * dy) / (dx * dx + dy * dy)))
    return math.hypot(x - ax - t * dx, y - ay - t * dy)


def test_arena_has_the_reports_three_corner_kinds(arena):
    """Free wall ends are 180 deg outside corners; the room's reflex vertex is the 90 deg
    outside corner; its other vertices and the T's junctions are 90 deg inside corners."""
    ends = [p for w in arena.walls for p in (w.a, w.b)]
    touching = [p for p in ends if sum(_point_segment(*p, w.a, w.b) < 1e-6 for w in arena.walls) == 1]
    free = [p for p in touching if ends.count(p) == 1]
    assert len(free) == 2                                   # the two ends of the T's bar
    room = [w.a for w in arena.walls if w.thickness and ends.count(w.a) == 2][:6]
    turns = []
    for i, (x1, y1) in enumerate(room):
        x0, y0 = room[i - 1]
        x2, y2 = room[(i + 1) % len(room)]
        turns.append((x1 - x0) * (y2 - y1) - (y1 - y0) * (x2 - x1))
    assert sum(t < 0 for t in turns) == 1 and sum(t > 0 for t in turns) == 5   # one outside, five inside


@pytest.fixture(scope="module")
def cli_table(tmp_path_factory):
    """``rob1a compare`` with its defaults (p3dx_table2, Table II's four rows, seed 1, cw)."""
    from rob1a_bringup.cli import main

    out = tmp_path_factory.mktemp("table2")
    stdout = io.StringIO()
    with contextlib.redirect_stdout(stdout):
        code = main(["compare", "--jobs", "2", "-o", str(out)])
    with open(out / "table.csv") as f:
        rows = {(r["method"], r["setting"]): r for r in csv.DictReader(f)}
    return code, stdout.getvalue(), rows


def test_compare_prints_table_ii_beside_the_reports_figures(cli_table):
    code, printed, rows = cli_table
    assert code == 0, printed
    assert "Table II (report 003) beside rob1a" in printed
    for (method, setting), report in REPORT_TABLE_II.items():
        label = f"{'multiple' if method == 'weighted' else method} ({setting})"
        line = next(line for line in printed.splitlines() if line.startswith(f"| {label} |"))
        ours = rows[(method, setting)]
        expected_time = f"{report['time_s']:g} / {float(ours['loop_time_s']):.4g} / " \
                        f"{float(ours['loop_time_s']) / report['time_s']:.2f}"
        assert expected_time in line
        assert f"{report['error']:g} / " in line and f"{report['speed_m_s']:g} / " in line


@pytest.mark.parametrize("key", list(REPORT_TABLE_II))
def test_each_loop_is_the_reports_length_and_closes_without_collisions(cli_table, key):
    row = cli_table[2][key]
    assert row["result"] == "succeeded", row["reason"]
    assert int(row["collisions"]) == 0 and float(row["loop_closure_m"]) <= 0.07
    assert float(row["distance_m"]) == pytest.approx(REPORT_TABLE_II[key]["distance_m"], rel=0.05)
    assert float(row["navigation_error"]) == pytest.approx(REPORT_TABLE_II[key]["error"], rel=0.25)


def test_report_orderings_hold(cli_table):
    rows = cli_table[2]

    def value(method, setting, column):
        return float(rows[(method, setting)][column])

    for setting in ("slow", "fast"):       # multiple (weighted) is faster than min in both categories
        assert value("weighted", setting, "loop_time_s") < value("min", setting, "loop_time_s")
    for method in ("min", "weighted"):      # fast is faster
        assert value(method, "fast", "loop_time_s") < value(method, "slow", "loop_time_s")
    # min fast swings wide of the outside corners: about twice min slow's error (report: 1.99x) ...
    assert 1.5 < value("min", "fast", "navigation_error") / value("min", "slow", "navigation_error") < 3.0
    # ... while the weighted follower's error hardly grows and stays below min fast's
    assert value("weighted", "fast", "navigation_error") < 1.25 * value("weighted", "slow", "navigation_error")
    assert value("weighted", "fast", "navigation_error") < value("min", "fast", "navigation_error")


def test_sqrt_controller_is_report_003s_steering():
    steer = make_controller({"type": "sqrt", "kp": 100.0 / 1.2})
    assert steer.update(0.04, 0.05) == pytest.approx(100.0 / 1.2 * 0.2)     # sqrt(0.04 m) = 0.2 m/s
    assert steer.update(-0.01, 0.05) == pytest.approx(-100.0 / 1.2 * 0.1)   # the sign is the error's


def _open_field_step(clip_wheels: bool = False):
    """One wall-follow tick with every sonar at its 1 m range (a wall that just ended)."""
    task = WallFollow(P3DX, side="left", set_point=0.23, speed=100.0, sensing=WallSensing("min", ["s0", "s1"]),
                      speed_law=SpeedLaw(1.6, ["s0", "s1"], clip_wheels=clip_wheels),
                      controller={"type": "sqrt", "kp": 100.0 / 1.2}, until=WallEnd(duration=10.0))
    sonars = {s.name: 1.0 for s in P3DX.sonars}
    return task.step(Observation(time=0.0, sonars=sonars, heading=None, ticks_left=0, ticks_right=0)).command


def test_clip_wheels_clips_each_wheel_as_the_report_capped_its_motors():
    # 1.6 x 1 m = 1.6 m/s (133 %) and sqrt(0.77 m) of steering toward the wall on the left
    steer = 100.0 / 1.2 * math.sqrt(0.77)
    law = 100.0 * 1.6 * 1.0 / P3DX.wheels.max_linear_speed
    clipped = _open_field_step(clip_wheels=True)
    assert clipped.right == pytest.approx(100.0)             # the outer wheel at the top speed
    assert clipped.left == pytest.approx(law - steer)        # the inner keeps its speed: a wide arc
    scaled = _open_field_step()
    assert scaled.left / scaled.right == pytest.approx((100.0 - steer) / (100.0 + steer))   # same curvature


def test_weighted_speed_figure_with_min_steering():
    data = {"tasks": [{"wall_follow": {"side": "left", "set_point": 0.23, "speed": 100.0, "speed_gain": 1.0,
                                       "speed_figure": "weighted",
                                       "speed_sonars": {"s0": 0.5, "s1": 0.5}, "sensing": {"mode": "min"},
                                       "until": {"distance": 1.0}}}]}
    task = build_tasks(parse_scenario(data, source="x.yaml"), P3DX)[0]
    top = P3DX.wheels.max_linear_speed
    assert task.forward_speed({"s0": 0.2, "s1": 0.4}) == pytest.approx(100.0 * 0.3 / top)     # 0.5 x 0.2 + 0.5 x 0.4
    data["tasks"][0]["wall_follow"]["speed_figure"] = "min"
    task = build_tasks(parse_scenario(data, source="x.yaml"), P3DX)[0]
    assert task.forward_speed({"s0": 0.2, "s1": 0.4}) == pytest.approx(100.0 * 0.2 / top)     # the nearest


@pytest.mark.parametrize("fields, where, message", [
    ("speed_figure: max", "speed_figure", "got 'max'"),
    ("speed_figure: weighted", "speed_figure", "give speed_gain too"),
    ("speed_gain: 1.3, clip_wheels: maybe", "clip_wheels", "'maybe'"),
    ("controller: {type: sqrt}", "controller.kp", "missing"),
])
def test_new_fields_fail_with_located_errors(tmp_path, fields, where, message):
    from rob1a_control import load_scenario

    path = tmp_path / "bad.yaml"
    path.write_text(f"tasks:\n  - wall_follow: {{side: left, set_point: 0.2, {fields}, until: {{distance: 1}}}}\n")
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    assert str(info.value).startswith(f"{path}: tasks[0].wall_follow.{where}: ") and message in str(info.value)


@pytest.mark.parametrize("method, gain", [("min", 1.6), ("weighted", 7.5)])
def test_shipped_loop_scenarios_are_compares_followers(method, gain):
    """p3dx_loop_min / p3dx_loop_weighted are what compare runs (seed 1, cw, fast), so
    ``rob1a run --scene p3dx_table2 --scenario p3dx_loop_weighted`` is Table II's row."""
    import yaml

    from rob1a_bringup.labs.compare import LoopVariant, loop_scenario
    from rob1a_interfaces.config import resolve_config

    shipped = yaml.safe_load(open(resolve_config("scenarios", f"p3dx_loop_{method}")))
    made = loop_scenario(LoopVariant(method, gain, seed=1, direction="cw"))
    assert shipped["tasks"] == made["tasks"]
