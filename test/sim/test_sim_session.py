"""SimSession, the sim's run rules (pure): what the sim's terminal says at the end of a run,
and that no control/result text, however odd, breaks it."""

from __future__ import annotations

import json
import math

import pytest

from rob1a_interfaces.robot import load_robot
from rob1a_sim.engine import Simulation
from rob1a_sim.scene import load_scene
from rob1a_sim.session import SimSession, result_summary


def session(scene: str = "qualify1", *, stop_on_result: bool = True) -> SimSession:
    return SimSession(Simulation(load_robot("rob1a"), load_scene(scene), 1), stop_on_result=stop_on_result)


def test_the_result_and_the_final_marks_are_two_lines_and_the_run_stops():
    s = session()
    for _ in range(20):
        s.advance()
    assert s.result_arrived(json.dumps({"result": "succeeded", "reason": "all 3 tasks succeeded"}))
    assert s.finish_marks()
    notes = s.take_notes()
    assert [n.level for n in notes] == ["info", "info"]
    assert notes[0].text == ("run over at t = 1.00 s: control result succeeded (all 3 tasks succeeded); "
                             "stopped stepping (restart the sim for another run)")
    assert notes[1].text == "final marks at t = 1.00 s: 0.00 / 1 (wp1 0.00), score 0.00 / 2"
    assert s.finished and s.advance() is None


def test_a_failed_result_is_a_warning_and_a_realtime_sim_goes_on():
    s = session(stop_on_result=False)
    assert not s.result_arrived(json.dumps({"result": "failed", "reason": "safety stop"}))
    (note,) = s.take_notes()
    assert note.level == "warning" and note.text == "run over at t = 0.00 s: control result failed (safety stop)"
    assert not s.finished and s.advance() is not None


@pytest.mark.parametrize("text, result, reason", [
    ("not json {", "not json {", ""),
    ("[1, 2]", "[1, 2]", ""),
    ('{"reason": null}', "?", ""),
    ("", "?", ""),
    ("done", "done", ""),
])
def test_any_result_text_is_read_without_raising(text, result, reason):
    assert result_summary(text) == (result, reason)
    s = session()
    s.result_arrived(text)
    assert s.take_notes()[0].text.startswith(f"run over at t = 0.00 s: control result {result}")


def test_only_the_first_result_counts():
    s = session(stop_on_result=False)
    s.result_arrived('{"result": "succeeded"}')
    s.result_arrived('{"result": "failed"}')   # a second copy, or a second publisher
    assert len(s.take_notes()) == 1


def test_no_marks_line_on_a_scene_without_waypoints_and_a_flood_of_bad_commands_is_one_kind():
    s = session("basic")
    assert s.finish_marks() and s.take_notes() == []
    for value in (math.nan, math.inf, -math.inf):
        assert not s.command(value, 0.0)
    notes = s.take_notes()
    assert len({n.key for n in notes}) == 1 and notes[0].key   # the node throttles them as one kind
