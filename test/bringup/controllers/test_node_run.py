"""rob1a run --node / --node-cmd: a learner's own rclpy node as the controller, in lockstep
(with LockstepController) or in realtime without it, recorded and marked."""

from __future__ import annotations

import json
import sys
import textwrap
from pathlib import Path

import pytest

from rob1a_bringup.cli import main as rob1a
from rob1a_bringup.controllers.node import node_run_argv
from rob1a_bringup.controllers.node_spec import NodeSpecError, find_node_entry, parse_node_spec
from ros_helpers import run_cli, session_env

REPO = Path(__file__).resolve().parents[3]
LITE_NODE = REPO / "docs" / "examples" / "lite_node.py"

# A plain rclpy node as a learner writes it from any ROS 2 tutorial: no helper, no lockstep,
# a no-argument constructor, a timer on the node's clock, default QoS (depth 10).
PLAIN_NODE = '''
import math

from geometry_msgs.msg import Twist, Vector3
from rclpy.node import Node
from sensor_msgs.msg import Range


class PlainDriver(Node):
    def __init__(self):
        super().__init__("plain_driver")
        self.speed = self.declare_parameter("speed", 0.2).value
        self.pub = self.create_publisher(Twist, "cmd_vel", 10)
        self.front = math.inf
        self.create_subscription(Range, "sonar/front", self.on_front, 10)
        self.create_timer(0.05, self.tick)

    def on_front(self, msg):
        self.front = msg.range

    def tick(self):
        self.pub.publish(Twist(linear=Vector3(x=self.speed if self.front > 0.4 else 0.0)))
'''

# The same kind of node in its own process, ending the run itself after 1 s of sim time
# with a result published on a plain (volatile) publisher.
PLAIN_SCRIPT = '''
import json
import rclpy
from geometry_msgs.msg import Twist, Vector3
from rclpy.node import Node
from std_msgs.msg import String


class OneSecond(Node):
    def __init__(self):
        super().__init__("one_second")
        self.cmd = self.create_publisher(Twist, "cmd_vel", 10)
        self.result = self.create_publisher(String, "control/result", 10)
        self.create_timer(0.05, self.tick)

    def tick(self):
        now = self.get_clock().now().nanoseconds / 1e9
        self.cmd.publish(Twist(linear=Vector3(x=0.2)))
        if now >= 1.0:
            self.result.publish(String(data=json.dumps({"result": "succeeded", "reason": f"1 s driven at {now:.2f}"})))


rclpy.init()
node = OneSecond()
try:
    rclpy.spin(node)
except KeyboardInterrupt:
    pass
'''


def run_node(tmp_path: Path, *args: str, name: str = "run") -> tuple[int, Path, dict]:
    out = tmp_path / name
    code = rob1a(["run", "--quiet", "-o", str(out), *args])
    summary = json.loads((out / "summary.json").read_text()) if (out / "summary.json").is_file() else {}
    return code, out, summary


def write(folder: Path, name: str, text: str) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / name
    path.write_text(textwrap.dedent(text).lstrip())
    return path


@pytest.mark.ros
def test_the_documented_node_gets_full_marks_in_one_process_and_in_its_own(tmp_path, monkeypatch):
    # The node of docs/own_controller.md, by module name from its folder (the current one).
    monkeypatch.chdir(LITE_NODE.parent)
    code, out, one = run_node(tmp_path, "--scene", "lite1", "--seed", "1", "--max-time", "200",
                              "--node", "lite_node:LiteNode", name="in_process")
    assert code == 0, one.get("reason")
    assert one["result"] == "succeeded" and one["score"] == 8.0 and one["points"] == 8.0
    assert one["marks"] == {f"wp{i}": 1.0 for i in range(1, 6)} and one["marks_final"]
    assert one["lockstep"] is True and one["mode"] == "fast" and one["collisions"] == 0
    assert one["node"]["names"] == ["lite_controller"] and one["node"]["participant"] == "control"
    assert "lockstep participant 'control'" in (out / "run.log").read_text()
    for name in ("bag/metadata.yaml", "run.log", "trajectory.csv", "summary.json", "plot.png"):
        assert (out / name).is_file(), name

    code, out, own = run_node(tmp_path, "--scene", "lite1", "--seed", "1", "--max-time", "200",
                              "--node-cmd", "python lite_node.py", name="own_process")
    assert code == 0, own.get("reason")
    assert own["result"] == "succeeded" and own["score"] == 8.0 and own["marks_final"]
    assert own["node"]["exit_code"] == 0 and own["node"]["command"][0] == sys.executable
    assert (out / "node.log").is_file()
    # In lockstep it is the same run, bit for bit, in this process or in its own.
    assert own["sim_time_s"] == one["sim_time_s"] and own["bag"]["end"] == one["bag"]["end"]
    print(f"\nlite1 seed 1: 8/8 in {one['sim_time_s']} s sim; real-time factor running "
          f"{one['real_time_factor']} (one process), {own['real_time_factor']} (own process)")


@pytest.mark.ros
def test_a_plain_node_runs_realtime_without_lockstep_until_the_time_limit(tmp_path, monkeypatch, capfd):
    folder = tmp_path / "student"
    write(folder, "plain_node.py", PLAIN_NODE)
    monkeypatch.chdir(folder)
    code, out, summary = run_node(tmp_path, "--scene", "lite1", "--max-time", "3", "--rtf", "10",
                                  "--node", "plain_node:PlainDriver", "-p", "node.speed=0.15")
    err = capfd.readouterr().err
    assert [line for line in err.splitlines() if "lockstep" in line] == [
        "rob1a run: node plain_node:PlainDriver does not take part in the lockstep (it declares no 'participant' "
        "parameter; a LockstepController would): the run is realtime without lockstep at 10x (--rtf)"]
    assert code == 1
    assert summary["result"] == "time limit" and "--max-time" in summary["reason"]
    assert summary["lockstep"] is False and summary["mode"] == "realtime"
    assert summary["run_sim_time_s"] == pytest.approx(3.0) and summary["marks_final"]
    assert summary["points"] == 8.0 and summary["score"] == 0.0
    # it drove, at the speed its -p node.speed gave it (the battery slows it down a little)
    assert 0.3 < summary["distance_m"] < 0.15 * 3.0 + 0.01
    run_log = (out / "run.log").read_text()
    assert "does not take part in the lockstep" in run_log and "end of run: time limit" in run_log


@pytest.mark.ros
def test_a_plain_node_in_its_own_process_ends_the_run_with_a_volatile_result(tmp_path, monkeypatch):
    write(tmp_path / "student", "one_second.py", PLAIN_SCRIPT)
    monkeypatch.chdir(tmp_path / "student")
    code, out, summary = run_node(tmp_path, "--scene", "lite1", "--max-time", "30", "--rtf", "5",
                                  "--node-cmd", "python one_second.py")
    # a result on a plain publisher (reliable, volatile) reaches the sim and the runner
    assert code == 0 and summary["result"] == "succeeded", summary.get("reason")
    assert summary["reason"].startswith("1 s driven at 1.")
    assert summary["lockstep"] is False and summary["node"]["names"] == ["one_second"]
    assert 1.0 <= summary["run_sim_time_s"] < 1.5 and summary["marks_final"]
    assert summary["node"]["exit_code"] == 0   # stopped by SIGINT at the end: rclpy's own handler


@pytest.mark.ros
def test_an_exception_in_the_nodes_callback_ends_the_run_as_crashed_with_its_line(tmp_path, monkeypatch):
    write(tmp_path, "fragile.py", """
        from geometry_msgs.msg import Twist, Vector3
        from rclpy.node import Node


        class Fragile(Node):
            def __init__(self):
                super().__init__("fragile")
                self.pub = self.create_publisher(Twist, "cmd_vel", 10)
                self.create_timer(0.05, self.tick)

            def tick(self):
                self.pub.publish(Twist(linear=Vector3(x=0.1)))
                if self.get_clock().now().nanoseconds >= 500_000_000:
                    raise ZeroDivisionError("a bug at 0.5 s")
        """)
    monkeypatch.chdir(tmp_path)
    code, out, summary = run_node(tmp_path, "--scene", "lite1", "--max-time", "20", "--rtf", "10",
                                  "--node", "fragile:Fragile")
    assert code == 1 and summary["result"] == "crashed"
    assert summary["reason"].startswith("the node raised ZeroDivisionError: a bug at 0.5 s (fragile.py, line 14)")
    # marked when it crashed (a tenth of a wall second later at 10x), not at the time limit
    assert summary["marks_final"] and summary["run_sim_time_s"] < 5.0
    assert "node: ZeroDivisionError: a bug at 0.5 s" in (out / "run.log").read_text()


BAD_MODULE = "import math\nclass Broken(:\n"
NOT_A_NODE = "class Helper:\n    pass\n"
NEEDS_ARGS = ("from rclpy.node import Node\n\n\nclass Driver(Node):\n    def __init__(self, side):\n"
              "        super().__init__('driver')\n")
RAISES = "import math\nLIMIT = 1 / 0\n"


@pytest.mark.parametrize("spec, expected", [
    ("no_such_module:Node1", "--node no_such_module:Node1: no module named 'no_such_module' (looked in "),
    ("broken:Broken", "--node broken:Broken: importing broken failed: SyntaxError: invalid syntax (broken.py, line 2)"),
    ("raises:Foo", "--node raises:Foo: importing raises failed: ZeroDivisionError: division by zero (raises.py, "
                   "line 2)"),
    ("helper:Missing", "--node helper:Missing: module helper has no 'Missing' (its Node classes: none)"),
    ("helper:Helper", "--node helper:Helper: helper.Helper is not an rclpy Node class"),
    ("needs_args:Driver", "--node needs_args:Driver: Driver(side) needs arguments: rob1a constructs it as Driver()"),
    ("./nowhere.py:X", "--node ./nowhere.py:X: no such file ./nowhere.py"),
])
def test_a_node_that_cannot_be_built_is_one_line_and_exit_2_before_anything_starts(tmp_path, spec, expected):
    for name, text in [("broken.py", BAD_MODULE), ("helper.py", NOT_A_NODE), ("needs_args.py", NEEDS_ARGS),
                       ("raises.py", RAISES)]:
        (tmp_path / name).write_text(text)
    out = tmp_path / "run"
    # A process of its own: the learner's modules are imported (and cached) by name.
    proc = run_cli("run", "--scene", "lite1", "--node", spec, "-o", out, cwd=tmp_path,
                   env=dict(session_env(), PYTHONPATH=""))
    assert proc.code == 2, proc.stderr
    assert proc.stderr.count("\n") == 1 and "Traceback" not in proc.stderr
    assert proc.stderr.startswith(f"rob1a run: error: {expected}"), proc.stderr
    assert not out.exists()


@pytest.mark.ros
def test_a_node_whose_constructor_raises_is_one_line_and_exit_2(tmp_path, monkeypatch, capsys):
    write(tmp_path, "bad_param.py", """
        from rclpy.node import Node


        class BadParam(Node):
            def __init__(self):
                super().__init__("bad_param")
                self.gain = self.declare_parameter("gain", 1.0).value
                if self.gain <= 0:
                    raise ValueError(f"gain must be positive, got {self.gain}")
        """)
    monkeypatch.chdir(tmp_path)
    code, out, summary = run_node(tmp_path, "--scene", "lite1", "--node", "bad_param:BadParam", "-p",
                                  "node.gain=-1.0")
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1
    assert err.startswith("rob1a run: error: --node bad_param:BadParam: BadParam() raised ValueError: gain must be "
                          "positive, got -1.0 (bad_param.py, line 9)"), err
    assert summary == {}
    code, out, summary = run_node(tmp_path, "--scene", "lite1", "--node", "bad_param", "-p", "node.gian=2.0",
                                  name="typo")
    err = capsys.readouterr().err
    assert code == 2 and err == ("rob1a run: error: -p node.gian: node bad_param (bad_param:BadParam) has no "
                                 "parameter 'gian' (its parameters: gain, start_type_description_service, "
                                 "use_sim_time)\n")


def test_node_specs_name_a_module_or_a_file_and_a_grader_finds_a_submissions_node(tmp_path):
    assert parse_node_spec("my_node:MyNode").label == "my_node:MyNode"
    folder = tmp_path / "alice"
    write(folder, "filt.py", "def iir(x):\n    return x\n")
    write(folder, "controller.py", "from rclpy.node import Node\nimport filt\n\n\nclass Alice(Node):\n    pass\n")
    spec = parse_node_spec(f"{folder / 'controller.py'}:Alice")
    assert (spec.module, spec.class_name, spec.folder, spec.label) == ("controller", "Alice", folder.resolve(),
                                                                        "controller.py:Alice")
    # the grader: the one Node class of a folder, found without running its code
    found = find_node_entry(folder)
    assert found.cli_args() == ["--node", f"{folder.resolve() / 'controller.py'}:Alice"]
    argv = node_run_argv(found, scene="lite2", seed=3, out=tmp_path / "runs" / "alice-lite2-seed3", max_time=120)
    assert argv[:4] == [sys.executable, "-m", "rob1a_bringup.cli", "run"]
    assert argv[argv.index("--node") + 1] == f"{folder.resolve() / 'controller.py'}:Alice"
    assert argv[argv.index("--max-time") + 1] == "120"
    write(tmp_path / "bob", "a.py", "from rclpy import node\n\n\nclass A(node.Node):\n    pass\n")
    write(tmp_path / "bob", "b.py", "from rclpy.node import Node\n\n\nclass B(Node):\n    pass\n")
    with pytest.raises(NodeSpecError, match=r"bob: expected one rclpy Node class in its \.py files, found a\.py:A, "
                                            r"b\.py:B \(name it: file\.py:ClassName\)"):
        find_node_entry(tmp_path / "bob")
    assert find_node_entry(tmp_path / "bob", "b.py").class_name is None
    with pytest.raises(NodeSpecError, match="is not a class name"):
        parse_node_spec("my_node:My-Node")


@pytest.mark.parametrize("args, message", [
    (["--node", "a:B", "--node-cmd", "python a.py"],
     "--node and --node-cmd: give one (your node in this process, or its command)"),
    (["--node", "a:B", "-p", "control.period=0.1"],
     "-p control.period=0.1: with --node your node is the controller: its parameters are -p node.NAME=VALUE"),
    (["--node", "a:B", "--processes"], "--node runs your node in this process and --node-cmd in its own: "
                                       "drop --processes"),
    (["--node-cmd", "python missing.py"], "--node-cmd 'python missing.py': no such file missing.py"),
    (["--node-cmd", "python 'unclosed"], "--node-cmd \"python 'unclosed\": No closing quotation"),
])
def test_node_options_that_do_not_fit_are_one_line_and_exit_2(tmp_path, monkeypatch, capsys, args, message):
    monkeypatch.chdir(tmp_path)
    code = rob1a(["run", "--scene", "lite1", "-o", str(tmp_path / "run"), *args])
    err = capsys.readouterr().err
    assert code == 2 and err == f"rob1a run: error: {message}\n"
    assert not (tmp_path / "run").exists()


@pytest.mark.ros
def test_a_node_command_that_exits_before_its_node_starts_is_one_line_and_exit_2(tmp_path, capsys):
    code = rob1a(["run", "--scene", "lite1", "-o", str(tmp_path / "run"), "--node-cmd",
                  "python -c \"import sys; print('no ROS here'); sys.exit(1)\""])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1
    assert err.startswith("rob1a run: error: --node-cmd ") and err.endswith(
        ": exited with code 1 before its node started: no ROS here\n")
    assert (tmp_path / "run" / "node.log").read_text() == "no ROS here\n"


@pytest.mark.ros
def test_a_node_that_declares_the_participant_but_never_acks_ends_the_run_with_that_reason(tmp_path, monkeypatch):
    import rob1a_bringup.controllers.learner as learner_node

    write(tmp_path, "silent.py", """
        from rclpy.node import Node


        class Silent(Node):
            def __init__(self):
                super().__init__("silent")
                self.declare_parameter("participant", "control")   # but no LockstepController
        """)
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(learner_node, "NO_TICK_TIMEOUT_S", 3.0)
    code, out, summary = run_node(tmp_path, "--scene", "lite1", "--node", "silent:Silent")
    assert code == 1 and summary["result"] == "crashed" and summary["lockstep"] is True
    assert summary["reason"] == ("the node declares the lockstep participant 'control' but acknowledged no tick "
                                 "within 3 s (does its LockstepController get spun?)")
    assert summary["run_sim_time_s"] == 0.0
