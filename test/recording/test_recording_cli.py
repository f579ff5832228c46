"""``rob1a bag info|repair`` and ``rob1a plot`` on a synthetic run with known answers, and
bad input: one line on stderr, exit code 2, no traceback."""

from __future__ import annotations

import json
import math
import shutil
import subprocess
import sys

import pytest
from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseStamped
from rclpy.serialization import serialize_message

from rob1a_recording import BagWriter, load_run, main_bag, main_plot, plot_title, summarize_bag, summarize_run
from rob1a_recording.msgdefs import message_definition
from ros_helpers import run_cli
from synthetic_runs import make_run


@pytest.fixture
def run_bag(tmp_path):
    make_run(tmp_path / "run")
    return tmp_path / "run"


def test_summary_of_a_known_run(run_bag):
    s = summarize_bag(run_bag)
    assert s["complete"] and s["scene"] == "basic" and s["robot"] == "rob1a" and s["seed"] == "7"
    assert s["sim_duration_s"] == pytest.approx(20.0)
    assert s["distance_m"] == pytest.approx(2.0)
    assert s["average_speed_m_s"] == pytest.approx(0.1)
    assert s["collisions"] == 2 and s["collision_times_s"] == [5.5, 15.0]
    assert s["control_result"]["result"] == "succeeded"
    assert s["control_state"] == {"index": 1, "task": "north", "state": "succeeded"}
    assert s["tasks"] == ["0 east", "1 north"]
    assert s["end"]["x"] == pytest.approx(1.0) and s["end"]["y"] == pytest.approx(1.0)
    assert s["end"]["yaw"] == pytest.approx(math.pi / 2)
    assert s["message_counts"]["/ground_truth"] == 201


def test_bag_info_reads_like_ros2_bag_info(run_bag, capsys):
    assert main_bag(["info", str(run_bag)]) == 0
    out = capsys.readouterr().out
    assert "Files:             run_0.mcap" in out
    assert "State:             complete" in out
    assert "Duration:          20.000000000s" in out
    assert "Messages:          " in out
    line = next(x for x in out.splitlines() if "Topic: /ground_truth" in x)
    assert "Type: geometry_msgs/msg/PoseStamped" in line and "Count: 201 " in line
    assert "scene: basic" in out


def test_bag_info_and_repair_of_a_killed_bag(tmp_path, capsys):
    writer = make_run(tmp_path / "run", close=False)
    writer.flush()
    shutil.copytree(tmp_path / "run", tmp_path / "killed")  # what a SIGKILL leaves on disk
    writer.close()
    assert main_bag(["info", str(tmp_path / "killed")]) == 0
    out = capsys.readouterr().out
    assert "INCOMPLETE" in out and "metadata.yaml" in out and "rob1a bag repair" in out
    assert "Count: 201 " in next(x for x in out.splitlines() if "Topic: /ground_truth" in x)
    assert main_bag(["repair", str(tmp_path / "killed")]) == 0
    assert "repaired" in capsys.readouterr().out
    assert main_bag(["info", str(tmp_path / "killed")]) == 0
    assert "State:             complete" in capsys.readouterr().out
    assert summarize_bag(tmp_path / "killed") == {**summarize_bag(tmp_path / "run"), "bag": str(tmp_path / "killed")}


def test_plot_writes_png_csv_and_prints_the_summary(run_bag, tmp_path, capsys):
    png, csv = tmp_path / "out" / "run.png", tmp_path / "out" / "run.csv"
    assert main_plot([str(run_bag), "-o", str(png), "--csv", str(csv), "--json"]) == 0
    captured = capsys.readouterr()
    summary = json.loads(captured.out)
    assert summary["collisions"] == 2 and summary["distance_m"] == pytest.approx(2.0)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 20_000
    rows = csv.read_text().splitlines()
    assert rows[0] == "t,x,y,yaw,odom_x,odom_y,odom_yaw,task_index,task,state"
    assert len(rows) == 202
    assert rows[1].split(",")[7:] == ["0", "east", "moving"]
    assert rows[-1].split(",")[8] == "north"
    # Default outputs go into the bag folder; the text summary names the result.
    assert main_plot([str(run_bag)]) == 0
    out = capsys.readouterr().out
    assert (run_bag / "plot.png").is_file() and (run_bag / "trajectory.csv").is_file()
    assert "collisions       2 (at 5.50, 15.00 s)" in out and "control result   succeeded" in out


def make_marked_run(folder):
    """A lite run whose 5 waypoints all got full marks: 8 of the challenge's 8 points."""
    writer = BagWriter(folder, run_metadata={"scene": "lite1", "robot": "rob1a", "seed": 0})
    ch = {}
    for topic, msgtype in {"/ground_truth": "geometry_msgs/msg/PoseStamped",
                           "/sim/marks": "diagnostic_msgs/msg/DiagnosticStatus"}.items():
        text, digest = message_definition(msgtype)
        ch[topic] = writer.add_topic(topic, msgtype, msgdef=text, type_hash=digest)
    for i in range(11):
        truth = PoseStamped()
        truth.header.stamp.sec = i
        truth.pose.position.x = 0.1 * i
        truth.pose.orientation.w = 1.0
        writer.write(ch["/ground_truth"], i * 10**9, serialize_message(truth))
    marks = DiagnosticStatus(name="rob1a_marks", hardware_id="lite1", message="final")
    marks.values = [KeyValue(key=f"wp{i}", value="1.0000") for i in range(1, 6)] + [
        KeyValue(key="total", value="5.0000"), KeyValue(key="waypoints", value="5"),
        KeyValue(key="points", value="8"), KeyValue(key="score", value="8.0000"),
        KeyValue(key="challenge", value="lite")]
    writer.write(ch["/sim/marks"], 10 * 10**9, serialize_message(marks))
    writer.close()


def test_marks_in_the_plot_title_and_summary_are_the_sims_score_with_two_decimals(tmp_path, capsys):
    make_marked_run(tmp_path / "lite")
    run = load_run(tmp_path / "lite")
    title = plot_title(run, summarize_run(run))
    assert "\nmarks: 8.00 of 8 (waypoints 5.00 of 5)" in title and "5.0000" not in title
    assert main_plot([str(tmp_path / "lite"), "--no-csv"]) == 0
    assert "\n  marks            8.00 of 8 (waypoints 5.00 of 5)" in capsys.readouterr().out


def test_plot_json_is_alone_on_stdout(run_bag):
    proc = run_cli("plot", run_bag, "--json")   # a process: nothing else reaches its stdout
    assert proc.code == 0, proc.stderr
    assert json.loads(proc.stdout)["distance_m"] == pytest.approx(2.0)  # nothing else on stdout
    assert proc.stderr == f"wrote {run_bag / 'plot.png'} and {run_bag / 'trajectory.csv'}\n"


@pytest.mark.parametrize("argv, message", [
    (["bag", "info", "{tmp}/missing"], "rob1a bag info: error: {tmp}/missing: no such bag"),
    (["bag", "info", "{tmp}/folder"], "rob1a bag info: error: {tmp}/folder: not a bag (no metadata.yaml and no "
                                      ".mcap file in it)"),
    (["bag", "info", "{tmp}/notes.txt"], "rob1a bag info: error: {tmp}/notes.txt: not a bag"),
    (["bag", "repair", "{tmp}/junk.mcap"], "rob1a bag repair: error: {tmp}/junk.mcap: not an MCAP file"),
    (["bag", "frobnicate", "x"], "rob1a bag: error: argument action: invalid choice: 'frobnicate'"),
    (["bag", "info"], "rob1a bag info: error: the following arguments are required: bag"),
    (["plot", "{tmp}/missing"], "rob1a plot: error: {tmp}/missing: no such bag"),
    (["plot", "{run}", "--scene", "nowhere"], "rob1a plot: error: unknown scene 'nowhere'"),
    (["plot", "{empty}"], "rob1a plot: error: {empty}: no ground_truth messages"),
    (["plot"], "rob1a plot: error: the following arguments are required: bag"),
    (["frob"], "rob1a: error: expected a command (record, bag, plot), got 'frob'"),
])
def test_bad_input_is_one_line_and_exit_code_2(tmp_path, run_bag, capsys, argv, message):
    from rob1a_recording.cli import main

    (tmp_path / "junk.mcap").write_bytes(b"junk")
    (tmp_path / "notes.txt").write_text("hello")
    (tmp_path / "folder").mkdir()
    BagWriter(tmp_path / "empty").close()
    fill = {"tmp": str(tmp_path), "run": str(run_bag), "empty": str(tmp_path / "empty")}
    try:
        code = main([a.format(**fill) for a in argv])
    except SystemExit as exc:  # argparse usage errors
        code = exc.code
    assert code == 2
    err = capsys.readouterr().err
    assert message.format(**fill) in err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err


@pytest.mark.parametrize("args, message", [
    (["--output", "{run}"], "rob1a record: error: {run}: holds a bag already"),
    (["--meta", "noequals"], "rob1a record: error: argument --meta: expected KEY=VALUE, got 'noequals'"),
    (["--output", "{tmp}/x", "--ros-args", "-p", "flush_period:=7.0"],
     "rob1a record: error: parameter 'flush_period': must be a number in [0.01, 1], got 7.0"),
])
def test_record_bad_input_in_a_process(tmp_path, run_bag, args, message):
    fill = {"tmp": str(tmp_path), "run": str(run_bag)}
    proc = subprocess.run([sys.executable, "-m", "rob1a_recording", "record",
                           *[a.format(**fill) for a in args]], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2, proc.stderr
    assert message.format(**fill) in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1 and "Traceback" not in proc.stderr


def test_the_plot_title_says_when_a_bag_started_after_the_run():
    from pathlib import Path as _Path

    from rob1a_recording.plot import plot_title
    from rob1a_recording.run_summary import Pose, RunData

    summary = {"scene": "basic", "sim_duration_s": 9.0, "distance_m": 1.0, "average_speed_m_s": 0.1,
               "collisions": 0, "control_result": None, "marks": {}}
    late = RunData(bag=_Path("bag"), complete=True, run_metadata={}, counts={}, truth=[Pose(1.0, 0.186, 0.0, 0.0)])
    assert "recording started late: the first true pose is at t = 1.00 s" in plot_title(late, summary)
    on_time = RunData(bag=_Path("bag"), complete=True, run_metadata={}, counts={}, truth=[Pose(0.0, 0.0, 0.0, 0.0)])
    assert "late" not in plot_title(on_time, summary)
