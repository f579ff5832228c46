"""rob1a run: whole runs in one process and across processes, the run folder, bad input
(refused in this process: ``rob1a_bringup.cli.main``; Ctrl-C of a real ``rob1a run``)."""

from __future__ import annotations

import collections
import json
import re
import signal
import subprocess
import time
from pathlib import Path

import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from rob1a_bringup.cli import main as rob1a
from ros_helpers import cli_main, start_cli

pytestmark = pytest.mark.ros


def read_bag(bag: Path):
    """(topic, log_time, decoded message) of every message, with the independent mcap reader."""
    mcap_file = next(bag.glob("*.mcap"))
    with open(mcap_file, "rb") as handle:
        reader = make_reader(handle, decoder_factories=[DecoderFactory()])
        return [(c.topic, m.log_time, d) for _, c, m, d in reader.iter_decoded_messages(log_time_order=False)]


def trajectory(messages):
    """Ground truth by stamp (a re-sent tick repeats a stamp with the same pose)."""
    poses = {}
    for topic, _, msg in messages:
        if topic == "/ground_truth":
            stamp = msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec
            poses[stamp] = (msg.pose.position.x, msg.pose.position.y, msg.pose.orientation.z, msg.pose.orientation.w)
    return poses


def run(tmp_path: Path, *args: str, name: str = "run") -> tuple[int, Path]:
    out = tmp_path / name
    code = rob1a(["run", "--quiet", "-o", str(out), *args])
    return code, out


def test_in_process_run_succeeds_and_its_bag_holds_every_message_published(tmp_path, capsys):
    code, out = run(tmp_path, "--scene", "qualify1", "--scenario", "qualify1", "--seed", "3")
    printed = capsys.readouterr().out
    assert code == 0
    assert "result                  succeeded" in printed and "marks                   2.00 / 2" in printed
    for name in ("run.log", "summary.json", "trajectory.csv", "plot.png", "bag/metadata.yaml"):
        assert (out / name).is_file(), name
    summary = json.loads((out / "summary.json").read_text())
    assert summary["result"] == "succeeded" and summary["score"] == 2.0 and summary["collisions"] == 0
    assert summary["navigation_error_m"] < 0.1
    messages = read_bag(out / "bag")
    counts = collections.Counter(topic for topic, _, _ in messages)
    # What was published, from the publishers' own records in the bag: every tick's
    # manifest lists the topics published with it; every ack counts the cmd_vel sent.
    expected = collections.Counter()
    last_ack = {}
    runs = set()
    for topic, _, msg in messages:
        if topic in ("/lockstep/tick", "/filters/tick"):
            run_id, _index, *published = msg.frame_id.split()
            expected.update(published)
            runs.add(run_id)
        elif topic == "/lockstep/ack":
            run_id, name, sent = msg.frame_id.split()
            last_ack[name] = int(sent)
            runs.add(run_id)
    assert len(runs) == 1                       # one run identity in every tick and ack
    for topic, n in expected.items():
        assert counts[topic] == n, topic
    assert counts["/lockstep/tick"] == counts["/clock"]
    assert counts["/cmd_vel"] == last_ack["control"]
    assert {"/sonar/front", "/filtered/sonar/front", "/heading", "/filtered/heading", "/odom", "/ground_truth",
            "/control/state", "/control/result", "/sim/marks", "/sim/events"} <= set(counts)
    log = (out / "run.log").read_text()
    assert "control: 1 move" in log and "marks: t=" in log and "mark 1.00" in log


def test_same_seed_same_trajectory_in_one_process_and_in_processes(tmp_path):
    code_a, a = run(tmp_path, "--scene", "basic", "--scenario", "square", "--seed", "5", name="one")
    code_b, b = run(tmp_path, "--scene", "basic", "--scenario", "square", "--seed", "5", "--processes", name="many")
    assert code_a == code_b == 0
    ta, tb = trajectory(read_bag(a / "bag")), trajectory(read_bag(b / "bag"))
    common = sorted(set(ta) & set(tb))
    assert len(common) > 500 and common[0] == 0
    assert all(ta[t] == tb[t] for t in common)  # bit for bit
    assert json.loads((b / "summary.json").read_text())["layout"] == "processes"


def test_realtime_pacing_keeps_the_lockstep_run(tmp_path, capsys):
    # Realtime runs each control iteration at its moment on the wall clock, but still on
    # its own tick's data: the same seed gives the same trajectory as a fast run.
    code_a, a = run(tmp_path, "--scene", "basic", "--scenario", "square", "--seed", "3", name="fast")
    code_b, b = run(tmp_path, "--scene", "basic", "--scenario", "square", "--seed", "3", "--mode", "realtime",
                    "--rtf", "8", name="realtime")
    assert code_a == code_b == 0
    ta, tb = trajectory(read_bag(a / "bag")), trajectory(read_bag(b / "bag"))
    assert len(ta) > 500 and sorted(ta) == sorted(tb)
    assert all(ta[t] == tb[t] for t in ta)
    summary = json.loads((b / "summary.json").read_text())
    assert summary["mode"] == "realtime"
    loop = summary["control_loop"]
    assert loop["iterations"] > 500 and "realtime_late" in loop
    # The realtime run's table says how regular the loop ran on the wall clock.
    assert re.search(r"\ncontrol period error +p50 [0-9.]+ ms, p99 [0-9.]+ ms", capsys.readouterr().out)


def test_sigint_stops_a_run_with_its_node_processes_and_keeps_a_complete_bag(tmp_path):
    out = tmp_path / "interrupted"
    proc = start_cli("run", "--scene", "basic", "--scenario", "wall_follow_basic", "--processes", "--mode", "realtime",
                     "--quiet", "-o", out)
    # Wait until the run is well under way: the recorder has flushed a few chunks.
    deadline = time.monotonic() + 90
    while time.monotonic() < deadline and sum(f.stat().st_size for f in (out / "bag").glob("*.mcap")) < 40_000:
        time.sleep(0.2)
    proc.send_signal(signal.SIGINT)
    _, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 130
    # (a loaded machine may add the realtime loop's overrun warnings before it)
    said = [line for line in stderr.splitlines() if line.strip() and not line.startswith("[WARN]")]
    assert said[0].startswith("interrupted at t = ") and "bag closed" in said[0], stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["result"] == "interrupted"
    assert (out / "bag" / "metadata.yaml").is_file()
    messages = read_bag(out / "bag")  # complete: the summary-based reader works
    assert sum(1 for t, _, _ in messages if t == "/clock") > 20
    # No node process is left behind.
    left = subprocess.run(["pgrep", "-f", f"--params-file {out}"], capture_output=True, text=True)
    assert left.stdout.strip() == ""


@pytest.mark.parametrize(
    "args, message",
    [
        (["--scene", "atlantis"], "rob1a run: error: unknown scene 'atlantis' (looked in "),
        (["--robot", "r2d2"], "rob1a run: error: unknown robot 'r2d2'"),
        (["--scenario", "dance"], "rob1a run: error: unknown scenario 'dance'"),
        (["-p", "control.period"], "rob1a run: error: override must look like node.parameter=value, got 'control.period'"),
        (["-p", "nobody.x=1"], "rob1a run: error: override for unknown node 'nobody'"),
        (["--rtf", "0"], "rob1a run: error: --rtf must be a number in (0, 1000], got 0.0"),
        (["--seed", "-1"], "rob1a run: error: --seed must be an integer in [0, 2147483647], got -1"),
        (["--mode", "warp"], "rob1a run: error: argument --mode: invalid choice: 'warp'"),
    ],
)
def test_bad_input_gives_one_line_and_exit_code_2(tmp_path, capfd, args, message):
    proc = cli_main(capfd, "run", "-o", tmp_path / "x", *args)
    assert proc.code == 2, proc.stderr
    assert message in proc.stderr
    assert "Traceback" not in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1


def test_malformed_scene_file_names_file_key_and_value(tmp_path, capfd):
    scene = tmp_path / "broken.yaml"
    scene.write_text("name: broken\nwalls: [{points: [[0, 0], [1, 0]], thickness: -2}]\nstart: {x: 0, y: 0}\n")
    proc = cli_main(capfd, "run", "--scene", scene, "-o", tmp_path / "x")
    assert proc.code == 2
    assert proc.stderr.strip() == f"rob1a run: error: {scene}: walls[0].thickness: must be > 0, got -2"


def test_a_node_refusing_its_parameter_is_reported_as_bad_input(tmp_path, capfd):
    proc = cli_main(capfd, "run", "-p", "filters.sonar_chain=['iir:1.5']", "-o", tmp_path / "x")
    assert proc.code == 2
    assert "sonar_chain" in proc.stderr and "1.5" in proc.stderr
    assert "Traceback" not in proc.stderr


def test_a_scenario_longer_than_max_time_ends_as_a_timeout_at_once(tmp_path):
    code, out = run(tmp_path, "--scenario", "wall_follow_basic", "--max-time", "5")
    assert code == 1
    summary = json.loads((out / "summary.json").read_text())
    # Ended by the sim's time limit, not by the wall-clock safety limit ("no result within
    # 70 wall seconds"): the reason says which, at any machine speed.
    assert summary["result"] == "timeout" and summary["reason"] == "no result within the run's sim time limit (5 s)"
