"""rob1a.run, the Python API of one run: the same run as ``rob1a run``, typed outcome, one error type."""

from __future__ import annotations

import csv
import json

import pytest

import rob1a
from rob1a_bringup.cli import main as rob1a_cli

pytestmark = pytest.mark.ros


def test_the_api_run_is_the_cli_run_same_marks_and_trajectory(tmp_path, capsys):
    outcome = rob1a.run(scene="lite1", scenario="lite", seed=3)
    assert rob1a_cli(["run", "--quiet", "--scene", "lite1", "--scenario", "lite", "--seed", "3",
                      "-o", str(tmp_path / "cli")]) == 0
    capsys.readouterr()
    summary = json.loads((tmp_path / "cli" / "summary.json").read_text())
    with open(tmp_path / "cli" / "trajectory.csv", newline="") as handle:
        rows = list(csv.DictReader(handle))
    assert outcome.result == summary["result"] == "succeeded" and outcome.succeeded
    assert outcome.marks.per_waypoint == summary["marks"] and outcome.marks.score == summary["score"] == 8.0
    assert outcome.marks.points == 8.0 and outcome.marks.final
    assert [wp.mark for wp in outcome.waypoints] == list(summary["marks"].values())
    assert outcome.waypoint("finish").kind == "stop"
    # The trajectory is trajectory.csv's, row for row, tick for tick.
    assert len(outcome.trajectory) == len(rows) > 1000
    assert all(p == rob1a.Pose(float(r["t"]), float(r["x"]), float(r["y"]), float(r["yaw"]))
               for p, r in zip(outcome.trajectory, rows))
    assert outcome.collisions == summary["collisions"] == 0
    assert outcome.sim_time_s == summary["sim_time_s"] and outcome.distance_m == summary["distance_m"]
    assert any("entered waypoint 1" in e for e in outcome.events)
    assert outcome.log[-1].t <= outcome.sim_time_s + 0.1
    # Not recorded: the temporary run folder is gone.
    assert outcome.folder is None and outcome.bag is None


def test_a_recorded_api_run_leaves_the_run_folder_of_the_cli(tmp_path):
    outcome = rob1a.run(scene="basic", scenario="square", seed=1, output=tmp_path / "run",
                        params={"control.period": 0.1})
    assert outcome.folder == tmp_path / "run" and outcome.bag == tmp_path / "run" / "bag"
    for name in ("run.log", "summary.json", "trajectory.csv", "plot.png", "bag/metadata.yaml"):
        assert (tmp_path / "run" / name).is_file(), name
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert summary == outcome.summary and summary["control_loop"]["period_s"] == pytest.approx(0.1)


@pytest.mark.parametrize("kwargs, message", [
    ({"scene": "atlantis"}, "unknown scene 'atlantis' (looked in "),
    ({"scenario": "dance"}, "unknown scenario 'dance'"),
    ({"rtf": 0}, "--rtf must be a number in (0, 1000], got 0.0"),
    ({"seed": -1}, "--seed must be an integer in [0, 2147483647], got -1"),
    ({"mode": "warp"}, "--mode must be one of fast, realtime, got 'warp'"),
    ({"params": ["control.period"]}, "override must look like node.parameter=value, got 'control.period'"),
    ({"params": {"nobody.x": 1}}, "override for unknown node 'nobody'"),
    ({"program": "missing.py"}, "--program missing.py: no such file"),
    ({"scenario": "lite", "program": "x.py"}, "give one controller, a scenario, a program, a Lua script or a "
                                              "node (got "
                                              "scenario 'lite' and program 'x.py')"),
    ({"node": "no_such_module_here:Node"}, "no_such_module_here"),
    ({"node": "docs/examples/lite_node.py:LiteNode", "processes": True}, "node= runs your node in this process"),
    ({"node": "docs/examples/lite_node.py:LiteNode", "mode": "warp"}, "--mode must be one of fast, realtime, got 'warp'"),
    ({"node": "docs/examples/lite_node.py:LiteNode", "seed": 2**31}, "--seed must be an integer in [0, 2147483647]"),
])
def test_bad_arguments_raise_run_error_with_the_cli_message(tmp_path, kwargs, message):
    with pytest.raises(rob1a.RunError) as caught:
        rob1a.run(output=tmp_path / "x", **kwargs)
    assert message in str(caught.value) and "\n" not in str(caught.value)
    assert isinstance(caught.value, rob1a.Rob1aError)
    assert not (tmp_path / "x").exists()   # refused before anything was made


def test_processes_true_is_the_same_run_in_separate_processes():
    one = rob1a.run(scene="qualify1", scenario="qualify1", seed=3)
    many = rob1a.run(scene="qualify1", scenario="qualify1", seed=3, processes=True)
    assert many.summary["layout"] == "processes" and one.summary["layout"] == "one process"
    assert one.result == many.result == "succeeded"
    assert one.marks == many.marks and one.trajectory == many.trajectory


def test_a_learners_node_through_the_api_is_the_cli_run_with_node(tmp_path, capsys):
    """``rob1a.run(node=...)`` is ``rob1a run --node``: the documented lite node, 8/8 on lite1."""
    from pathlib import Path

    node = str(Path(__file__).resolve().parents[3] / "docs" / "examples" / "lite_node.py")
    outcome = rob1a.run(scene="lite1", node=node, seed=1)
    assert rob1a_cli(["run", "--quiet", "--scene", "lite1", "--node", node, "--seed", "1",
                      "-o", str(tmp_path / "cli")]) == 0
    capsys.readouterr()
    summary = json.loads((tmp_path / "cli" / "summary.json").read_text())
    assert outcome.marks.score == summary["score"] == 8.0 and outcome.summary["lockstep"] is True
    with open(tmp_path / "cli" / "trajectory.csv", newline="") as handle:
        rows = list(csv.DictReader(handle))
    assert [(p.t, p.x, p.y) for p in outcome.trajectory] == [(float(r["t"]), float(r["x"]), float(r["y"]))
                                                             for r in rows]


def test_a_quiet_run_leaves_the_processs_own_info_lines_alone():
    """A run without verbose shows only its warnings; the process that ran it keeps its own
    logger level (rclpy's --log-level would set the process's default for good)."""
    import rclpy.logging

    before = rclpy.logging.get_logger_effective_level("after_the_run")
    outcome = rob1a.run(scene="basic", scenario="square", seed=1, max_time=5.0)
    assert outcome.sim_time_s > 0
    assert rclpy.logging.get_logger_effective_level("after_the_run") == before
