"""The task registry: one declaration per task field drives validation, building and the docs."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from rob1a_control.errors import ScenarioError
from rob1a_control.observation import Observation
from rob1a_control.scenario import build_tasks, load_scenario, parse_scenario
from rob1a_control.tasks import TASKS, Task, TaskStep, WallFollow
from rob1a_control.tasks.docs_table import refresh_task_tables, render_task_table
from rob1a_control.tasks.registry import register_task
from rob1a_control.tasks.schema import Number, Param
from rob1a_interfaces.robot import load_robot

DOCS = Path(__file__).resolve().parents[2] / "docs" / "control.md"
REGENERATE = ('.venv/bin/python -c "from pathlib import Path; from rob1a_control.tasks.docs_table import '
              "refresh_task_tables as r; p = Path('docs/control.md'); p.write_text(r(p.read_text()))\"")


def test_the_docs_task_tables_are_the_registry_s():
    text = DOCS.read_text()
    assert refresh_task_tables(text) == text, f"docs/control.md's task tables are stale; regenerate: {REGENERATE}"
    blocks = re.findall(r"<!-- generated: task-fields (\w+) -->", text)
    assert sorted(blocks) == sorted(TASKS), "every task has its fields table in docs/control.md, once"
    assert "<!-- generated: task-overview -->" in text


def test_a_field_table_shows_type_range_default_and_doc():
    table = render_task_table("turn_side")
    assert "| `angle_deg` | number | (0, 180] | 90 | size of the turn |" in table       # default from __init__
    assert "| `prefer` | word | `left`, `right` | `right` |" in table
    assert "| `timeout` | number | > 0 | 40 |" in table                                 # the class's default
    wall = render_task_table("wall_follow")
    assert "| `until.back_at_start.radius` | number | > 0 | 0.15 |" in wall            # a group field's default
    assert "| `side` | word | `left`, `right`, `auto` | (required) |" in wall


class _Creep(Task):
    """Drive both wheels at ``speed`` % (a task made up for this test)."""

    kind = "creep_for_test"
    params = (Param("speed", Number(above=0.0, maximum=100.0), "wheel %"),)

    def __init__(self, robot, *, speed: float = 20.0, timeout=None, name=None) -> None:
        super().__init__(robot, timeout=timeout, name=name)
        self.speed = speed

    def update(self, obs: Observation) -> TaskStep:
        from rob1a_control.observation import WheelCommand

        return self.running(WheelCommand(self.speed, self.speed), "creeping")


def test_a_new_task_parameter_is_one_declaration(tmp_path):
    """Declared once in the class, a field is validated with its place, built, and documented."""
    register_task(_Creep)
    try:
        path = tmp_path / "creep.yaml"
        path.write_text("tasks: [{creep_for_test: {speed: 130}}]\n")
        with pytest.raises(ScenarioError) as info:
            load_scenario(path)
        assert str(info.value) == f"{path}: tasks[0].creep_for_test.speed: must be <= 100, got 130"
        robot = load_robot("rob1a")
        task = build_tasks(parse_scenario({"tasks": [{"creep_for_test": {"speed": 35}}]}), robot)[0]
        assert isinstance(task, _Creep) and task.speed == 35.0
        assert build_tasks(parse_scenario({"tasks": ["creep_for_test"]}), robot)[0].speed == 20.0
        assert "| `speed` | number | (0, 100] | 20 | wheel % |" in render_task_table("creep_for_test")
    finally:
        TASKS.pop(_Creep.kind, None)


def test_a_param_that_feeds_no_constructor_keyword_is_refused_at_import():
    class Broken(_Creep):
        kind = "broken_for_test"
        params = (Param("sped", Number(), "a typo"),)

    with pytest.raises(TypeError, match="param 'sped' feeds 'sped', not a keyword of __init__"):
        register_task(Broken)
    assert "broken_for_test" not in TASKS
    with pytest.raises(TypeError, match="registered twice"):
        register_task(WallFollow)


def test_wall_follow_fields_arrive_in_their_groups(config_dir):
    scenario = load_scenario(config_dir / "scenarios" / "advanced.yaml")
    task = build_tasks(scenario, load_robot(scenario.robot_path() or "rob1a"))[0]
    assert isinstance(task, WallFollow)
    assert (task.side, task.set_point, task.speed) == ("left", 0.43, 50.0)
    assert (task.corner_turn, task.corner_clear, task.turn_speed) == (0.4, 0.75, 30.0)
    assert (task.far_limit, task.lost_hold, task.front_hold, task.dead_end_spin) == (0.6, 0.15, 0.3, 120.0)


@pytest.mark.parametrize("field", ["turn_speed: 20", "corner_pivot: true"])
def test_corner_fields_without_corner_turn_are_errors_not_ignored(tmp_path, field):
    path = tmp_path / "bad.yaml"
    path.write_text(f"tasks:\n  - wall_follow: {{side: left, set_point: 0.3, {field}, until: {{distance: 1}}}}\n")
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    key = field.split(":")[0]
    assert str(info.value) == f"{path}: tasks[0].wall_follow.{key}: goes with corner_turn: give corner_turn too"
