"""``rob1a topic|node|param`` against a real realtime Rob1A sim in its own process (the
three-terminal setup): what the user reads on the terminal and the exit codes.

The commands run in-process (``rob1a_bringup.cli.main``, each with its own fresh Context)
except ``topic hz``, which runs until Ctrl-C and so gets a process and a SIGINT.
"""

from __future__ import annotations

import select
import signal
import subprocess
import sys
import time

import pytest
import yaml

from rob1a_bringup.cli import main

pytestmark = pytest.mark.ros


@pytest.fixture(scope="module")
def sim(tmp_path_factory):
    """``rob1a-sim`` in realtime mode (seed 3, scene basic), started as a learner would."""
    log = tmp_path_factory.mktemp("sim") / "sim.log"
    with open(log, "w") as out:
        proc = subprocess.Popen([sys.executable, "-m", "rob1a_sim.node", "--ros-args", "-p", "mode:=realtime",
                                 "-p", "seed:=3", "-p", "scene:=basic"], stdout=out, stderr=subprocess.STDOUT)
    try:
        deadline = time.monotonic() + 60
        while "mode realtime" not in log.read_text():
            assert proc.poll() is None and time.monotonic() < deadline, log.read_text()
            time.sleep(0.1)
        yield proc
    finally:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


def run(capsys, *argv: str) -> tuple[int, str, str]:
    """``rob1a ARGV`` in this process: (exit code, stdout, stderr)."""
    try:
        code = main(list(argv))
    except SystemExit as exc:  # argparse usage errors
        code = exc.code
    out, err = capsys.readouterr()
    return code, out, err


def test_topic_list_shows_the_sim_topics_and_types(sim, capsys):
    code, out, err = run(capsys, "topic", "list")
    assert code == 0, err
    lines = out.splitlines()
    for name in ("/sonar/front", "/sonar/back", "/wheel_ticks", "/ground_truth", "/cmd_vel", "/clock"):
        assert name in lines
    code, out, _ = run(capsys, "topic", "list", "-t")
    assert code == 0 and "/sonar/front [sensor_msgs/msg/Range]" in out.splitlines()
    assert "/cmd_vel [geometry_msgs/msg/Twist]" in out.splitlines()


def test_topic_info_counts_publishers_and_subscribers(sim, capsys):
    code, out, err = run(capsys, "topic", "info", "sonar/front")
    assert code == 0, err
    assert out == "Type: sensor_msgs/msg/Range\nPublisher count: 1\nSubscription count: 0\n"
    code, out, _ = run(capsys, "topic", "info", "/cmd_vel")
    assert code == 0 and out.startswith("Type: geometry_msgs/msg/Twist\nPublisher count: 0\nSubscription count: 1")


def test_topic_echo_once_prints_a_range_as_yaml(sim, capsys):
    code, out, err = run(capsys, "topic", "echo", "sonar/front", "--once", "--timeout", "30")
    assert code == 0, err
    assert out.endswith("\n---\n") and out.count("---\n") == 1
    assert "\nradiation_type: 0\n" in out
    msg = yaml.safe_load(out.removesuffix("---\n"))
    assert msg["header"]["frame_id"] == "sonar_front" and msg["max_range"] == 1.5
    assert list(msg) == ["header", "radiation_type", "field_of_view", "min_range", "max_range", "range", "variance"]
    code, out, _ = run(capsys, "topic", "echo", "wheel_ticks", "--once", "--field", "name", "--timeout", "30")
    assert code == 0 and out == "- left_wheel\n- right_wheel\n---\n"


def test_topic_echo_waits_for_a_publisher_and_says_so(sim, capsys):
    code, out, err = run(capsys, "topic", "echo", "nobody/here", "--timeout", "1")
    assert code == 1 and out == ""
    assert err == "rob1a topic echo: no publisher on /nobody/here within 1 s\n"


def test_topic_hz_of_wheel_ticks_is_about_20_hz_and_ctrl_c_is_quiet(sim):
    proc = subprocess.Popen([sys.executable, "-m", "rob1a_bringup.cli", "topic", "hz", "wheel_ticks"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    lines: list[str] = []
    try:
        deadline = time.monotonic() + 40
        while sum(line.startswith("average rate: ") for line in lines) < 3:
            left = deadline - time.monotonic()
            assert left > 0 and select.select([proc.stdout], [], [], left)[0], f"no rate printed: {lines}"
            line = proc.stdout.readline()
            assert line, proc.stderr.read()
            lines.append(line)
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=20)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0 and err == ""
    rates = [float(line.split()[-1]) for line in lines if line.startswith("average rate: ")]
    assert len(rates) == 3 and 15.0 <= rates[-1] <= 25.0, lines
    stats = lines[lines.index(next(line for line in lines if line.startswith("average rate: "))) + 1]
    assert stats.startswith("\tmin: ") and " max: " in stats and " std dev: " in stats and " window: " in stats


def truth_x(capsys) -> float:
    code, out, err = run(capsys, "topic", "echo", "ground_truth", "--once", "--field", "pose.position.x",
                          "--timeout", "30")
    assert code == 0, err
    return float(out.removesuffix("---\n"))


def test_topic_pub_cmd_vel_drives_the_robot(sim, capsys):
    x0 = truth_x(capsys)
    code, out, err = run(capsys, "topic", "pub", "cmd_vel", "geometry_msgs/msg/Twist", "{linear: {x: 0.2}}",
                         "--times", "15", "-r", "10")
    assert code == 0, err
    assert out.startswith("publisher: beginning loop\npublishing #1: geometry_msgs.msg.Twist("
                          "linear=geometry_msgs.msg.Vector3(x=0.2, y=0.0, z=0.0)")
    assert "publishing #15: " in out and "publishing #16: " not in out
    x1 = truth_x(capsys)
    assert x1 > x0 + 0.1, (x0, x1)


def test_node_list_and_the_sim_parameters(sim, capsys):
    code, out, err = run(capsys, "node", "list")
    assert code == 0 and "/sim" in out.splitlines(), err
    assert not any(line.startswith("/_") for line in out.splitlines())  # the tools' own nodes are hidden
    code, out, err = run(capsys, "param", "list", "sim")
    assert code == 0, err
    names = out.splitlines()
    assert "  seed" in names and "  mode" in names and names == sorted(names)
    code, out, err = run(capsys, "param", "get", "sim", "seed")
    assert (code, out) == (0, "Integer value is: 3\n"), err
    code, out, err = run(capsys, "param", "get", "/sim", "lockstep_participants")
    assert (code, out) == (0, "String values are: ['control']\n"), err
    code, out, err = run(capsys, "param", "describe", "sim", "seed")
    assert code == 0, err
    assert out == ("Parameter name: seed\n  Type: integer\n"
                   "  Description: Seed of every random draw (battery, compass bias, sensor noise)\n"
                   "  Constraints:\n    Read only: true\n    Min value: 0\n    Max value: 2147483647\n    Step: 1\n"
                   "    Additional constraints: an integer in [0, 2147483647]\n")


@pytest.mark.parametrize("argv, message", [
    (["topic", "pub", "cmd_vel", "geometry_msgs/msg/Twst", "{}"],
     "rob1a topic pub: error: unknown message type 'geometry_msgs/msg/Twst' (no Twst in the installed "
     "geometry_msgs package)"),
    (["topic", "pub", "cmd_vel", "geometry_msgs/msg/Twist", "{linear: {x: 0.1}"],
     "rob1a topic pub: error: malformed YAML at line 1, column 18: expected ',' or '}', but got '<stream end>'"),
    (["topic", "pub", "cmd_vel", "geometry_msgs/msg/Twist", "{linear: {speed: 0.1}}"],
     "rob1a topic pub: error: field 'linear' (geometry_msgs/msg/Vector3) has no field 'speed' (fields: x, y, z)"),
    (["topic", "pub", "cmd_vel", "std_msgs/msg/String", "{data: hi}", "--once"],
     "rob1a topic pub: error: topic /cmd_vel has type geometry_msgs/msg/Twist, not std_msgs/msg/String"),
    (["topic", "echo", "sonar//front"], "rob1a topic echo: error: invalid topic name 'sonar//front'"),
    (["topic", "echo", "sonar/front", "--once", "--field", "header.frame"],
     "rob1a topic echo: error: --field 'header.frame': header has no field 'frame' (fields: stamp, frame_id)"),
    (["topic", "info", "no/such/topic"], "rob1a topic info: error: unknown topic /no/such/topic"),
    (["param", "get", "no_such_node", "seed"], "rob1a param get: error: node /no_such_node not found (nodes: "),
    (["param", "get", "sim", "no_such_param"], "rob1a param get: error: node /sim has no parameter 'no_such_param'"),
    (["param", "describe", "sim", "seed", "nope"], "rob1a param describe: error: node /sim has no parameter 'nope'"),
    (["topic", "hz", "wheel_ticks", "--window", "0"], "rob1a topic hz: error: argument -w/--window: must be a "
     "positive integer, got '0'"),
])
def test_bad_input_is_one_line_and_exit_code_2(sim, capsys, argv, message):
    code, out, err = run(capsys, *argv)
    assert code == 2 and out == ""
    assert err.startswith(message) and len(err.splitlines()) == 1 and "Traceback" not in err, err


def test_a_domain_id_dds_cannot_use_is_one_line(monkeypatch, capsys):
    monkeypatch.setenv("ROS_DOMAIN_ID", "999")
    assert run(capsys, "node", "list") == (2, "", "rob1a node list: error: ROS_DOMAIN_ID must be an integer in "
                                                  "[0, 232], got '999'\n")


def test_bad_input_through_the_console_script_has_no_traceback():
    proc = subprocess.run([sys.executable, "-m", "rob1a_bringup.cli", "topic", "pub", "cmd_vel",
                           "geometry_msgs/msg/Twist", "linear: [1"], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2 and proc.stdout == ""
    assert proc.stderr.startswith("rob1a topic pub: error: malformed YAML at line 1") and \
        len(proc.stderr.splitlines()) == 1
