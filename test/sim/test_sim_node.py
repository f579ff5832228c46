"""SimNode in-process with real rclpy and DDS: topics, commands, watchdog, lockstep, errors."""

from __future__ import annotations

import math
import subprocess
import sys

import pytest
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter

import ros_helpers
from ros_helpers import LockstepDriver, RosoutLines, spin_for, spin_until
from rob1a_interfaces.ros import qos
from rob1a_interfaces.ros.params import ParameterError
from rob1a_sim.node import SimNode

pytestmark = pytest.mark.ros


def params(**values):
    return [Parameter(k, value=v) for k, v in values.items()]


def make_sim(ctx, **values):
    return SimNode(context=ctx, parameter_overrides=params(**values))


def run_lockstep(ctx, command, ticks, **values):
    """Run the sim in fast lockstep with a LockstepDriver for ``ticks`` ticks."""
    values.setdefault("mode", "fast")
    values.setdefault("lockstep", True)
    sim = make_sim(ctx, **values)
    driver = LockstepDriver(ctx, command)
    executor = SingleThreadedExecutor(context=ctx)
    executor.add_node(sim)
    executor.add_node(driver.node)
    try:
        assert spin_until(executor, lambda: sim.sim.readings.tick >= ticks, timeout=30.0)
        spin_until(executor, lambda: len(driver.truth) > ticks, timeout=30.0)   # a deadline, not a delay
        return sim, driver
    finally:
        executor.remove_node(sim)
        executor.remove_node(driver.node)
        executor.shutdown()
        driver.node.destroy_node()   # no node lingers into later tests (their graph, their rosout)
        sim.destroy_node()


def test_every_topic_appears_with_its_type_and_frame(ros_context):
    from geometry_msgs.msg import PoseStamped
    from nav_msgs.msg import Odometry
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import Imu, JointState, Range
    from std_msgs.msg import Header

    sim = make_sim(ros_context, mode="fast", duration=2.0)
    probe = Node("probe", context=ros_context)
    got: dict[str, object] = {}
    expected = {
        "/sonar/front": Range, "/sonar/back": Range, "/sonar/left": Range, "/sonar/right": Range,
        "/heading": Imu, "/wheel_ticks": JointState, "/odom": Odometry, "/ground_truth": PoseStamped,
        "/clock": Clock, "/lockstep/tick": Header,
    }
    for topic, kind in expected.items():
        probe.create_subscription(kind, topic, lambda m, t=topic: got.setdefault(t, m), qos.SENSOR)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(sim)
    executor.add_node(probe)
    try:
        assert spin_until(executor, lambda: len(got) == len(expected), timeout=60.0), sorted(set(expected) - set(got))
        types = dict(probe.get_topic_names_and_types())
    finally:
        executor.shutdown()
        probe.destroy_node()
        sim.destroy_node()
    type_names = {
        Range: "sensor_msgs/msg/Range", Imu: "sensor_msgs/msg/Imu", JointState: "sensor_msgs/msg/JointState",
        Odometry: "nav_msgs/msg/Odometry", PoseStamped: "geometry_msgs/msg/PoseStamped",
        Clock: "rosgraph_msgs/msg/Clock", Header: "std_msgs/msg/Header",
    }
    for topic, kind in expected.items():
        assert types[topic] == [type_names[kind]], topic
    assert "/cmd_vel" in types and types["/cmd_vel"] == ["geometry_msgs/msg/Twist"]
    front = got["/sonar/front"]
    assert front.header.frame_id == "sonar_front"
    assert front.radiation_type == Range.ULTRASOUND
    assert front.max_range == pytest.approx(1.5) and front.min_range == pytest.approx(0.02)
    assert front.field_of_view == pytest.approx(0.35)
    assert got["/sonar/left"].header.frame_id == "sonar_left"
    imu = got["/heading"]
    assert imu.header.frame_id == "base_link"
    assert imu.angular_velocity_covariance[0] == -1.0 and imu.linear_acceleration_covariance[0] == -1.0
    assert imu.orientation_covariance[8] == pytest.approx(math.radians(2.0) ** 2)
    odom = got["/odom"]
    assert (odom.header.frame_id, odom.child_frame_id) == ("odom", "base_link")
    assert got["/ground_truth"].header.frame_id == "map"
    assert list(got["/wheel_ticks"].name) == ["left_wheel", "right_wheel"]


def test_cmd_vel_moves_the_robot_in_lockstep(ros_context):
    sim, driver = run_lockstep(ros_context, lambda i: (0.2, 0.0), 40, seed=3)
    battery = sim.sim.battery
    # 40 ticks of 50 ms at 0.2 m/s x battery; the basic scene starts at (0, 0) facing East.
    x, y = driver.truth[40 * 50_000_000]
    assert x == pytest.approx(0.2 * battery * 2.0, rel=1e-6)
    assert abs(y) < 1e-9
    assert driver.ticks[:41] == list(range(41))


def test_nan_command_is_ignored(ros_context):
    def command(i):
        return (0.2, 0.0) if i < 20 else (math.nan, 0.3)

    sim, driver = run_lockstep(ros_context, command, 40, seed=3)
    x, y = driver.truth[40 * 50_000_000]
    # The NaN commands changed nothing: the robot went on straight at 0.2 m/s.
    assert x == pytest.approx(0.2 * sim.sim.battery * 2.0, rel=1e-6)
    assert abs(y) < 1e-9


def test_a_flood_of_bad_and_good_commands_never_stops_the_sim(ros_context):
    """The fault probe's flood: the watchdog's warning, then non-finite commands mixed into
    4000 valid ones as fast as they can be sent (its 'cmd_vel is back' is an info line from
    the same place as the warnings: rclpy refuses that from one call site)."""
    from geometry_msgs.msg import Twist

    sim = SimNode(node_name="sim_flood", context=ros_context, parameter_overrides=params(mode="fast", cmd_timeout=0.2,
                                                                                       seed=3))
    probe = Node("flooder", context=ros_context)
    rosout = RosoutLines(probe)
    pub = probe.create_publisher(Twist, "cmd_vel", qos.COMMAND)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(sim)
    executor.add_node(probe)

    def twist(linear, angular):
        msg = Twist()
        msg.linear.x, msg.angular.z = linear, angular
        return msg

    bad = [twist(math.nan, 0.0), twist(math.inf, 0.0), twist(0.0, -math.inf)]
    try:
        # Sent until it arrives (the match may take a while), then never again: the watchdog stops it.
        assert spin_until(executor, lambda: pub.publish(twist(0.2, 0.0)) or sim.sim.wheel_command != (0.0, 0.0),
                          timeout=60.0)
        assert spin_until(executor, lambda: sim.session.watchdog_tripped, timeout=60.0)
        for i in range(4000):
            pub.publish(bad[i % 3] if i < 30 or i % 10 == 0 else twist(0.1, 0.0))
            if i % 25 == 0:
                executor.spin_once(timeout_sec=0.0)
        assert spin_until(executor, lambda: rosout.has("sim_flood", "cmd_vel is back", "info"), timeout=60.0)
        assert rosout.has("sim_flood", "ignored cmd_vel with non-finite values (linear.x=", "warning")
        # Still stepping, still driven: a command after the flood turns the robot.
        tick = sim.sim.readings.tick
        assert spin_until(executor, lambda: sim.sim.readings.tick > tick + 20, timeout=60.0)
        pub.publish(twist(0.0, 0.5))
        assert spin_until(executor, lambda: sim.sim.wheel_command[0] < 0 < sim.sim.wheel_command[1], timeout=60.0)
    finally:
        executor.shutdown()
        probe.destroy_node()
        sim.destroy_node()
    # A flood is a few lines, not one per message.
    assert len(rosout.of("sim_flood", "warning")) < 20


def test_watchdog_stops_the_robot_when_commands_stop(ros_context):
    # Commands for ticks 0..9 (0.5 s), then acks without commands; cmd_timeout 1 s.
    sim, driver = run_lockstep(ros_context, lambda i: (0.2, 0.0) if i < 10 else None, 80, seed=3)
    speed = 0.2 * sim.sim.battery
    x_end = driver.truth[80 * 50_000_000][0]
    x_stop = driver.truth[40 * 50_000_000][0]
    # Moving from t = 0 until the last command (t = 0.45 s) + timeout (1 s) + one tick.
    assert x_end == pytest.approx(speed * (0.45 + 1.0 + 0.05), abs=speed * 0.051)
    assert x_stop == x_end  # long stopped by t = 2 s


def test_same_seed_same_trajectory_in_lockstep(ros_context):
    def command(i):
        return (0.25, 0.8 * math.sin(i / 10.0))

    _, a = run_lockstep(ros_context, command, 60, seed=9, scene="basic")
    _, b = run_lockstep(ros_context, command, 60, seed=9, scene="basic")
    assert a.truth == b.truth and a.wheel_ticks == b.wheel_ticks


def test_lockstep_waits_for_the_participant(ros_context):
    sim = make_sim(ros_context, mode="fast", lockstep=True, lockstep_resend=0.05)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(sim)
    driver = None
    try:
        spin_until(executor, lambda: False, timeout=0.5)
        assert sim.sim.readings.tick == 0  # nobody acked: time stands still
        driver = LockstepDriver(ros_context, lambda i: (0.1, 0.0))  # joins late
        executor.add_node(driver.node)
        assert spin_until(executor, lambda: sim.sim.readings.tick >= 10, timeout=30.0)
        assert driver.ticks[:10] == list(range(10))  # the re-sent tick 0 reached it
    finally:
        executor.shutdown()
        if driver is not None:
            driver.node.destroy_node()
        sim.destroy_node()


def test_bad_parameter_raises_a_clear_error(ros_context):
    with pytest.raises(ParameterError, match=r"parameter 'real_time_factor': must be a number in \(0, 1000\], got 0\.0"):
        make_sim(ros_context, real_time_factor=0.0)
    with pytest.raises(ParameterError, match=r"parameter 'mode': must be one of realtime, fast, got 'warp'"):
        make_sim(ros_context, mode="warp")


def test_runtime_parameter_change_is_validated(ros_context):
    sim = make_sim(ros_context, mode="fast", lockstep=True)
    result = sim.set_parameters([Parameter("lockstep_resend", value=-1.0)])[0]
    assert not result.successful and "lockstep_resend" in result.reason
    result = sim.set_parameters([Parameter("seed", value=4)])[0]
    assert not result.successful  # read-only: structural


@pytest.mark.parametrize(
    "ros_args, message",
    [
        (["-p", "seed:=-3"], "rob1a-sim: error: parameter 'seed': must be an integer in [0, 2147483647], got -3"),
        (["-p", "scene:=atlantis"], "rob1a-sim: error: unknown scene 'atlantis'"),
        (["-p", "mode:=warp"], "rob1a-sim: error: parameter 'mode': must be one of realtime, fast, got 'warp'"),
        (["-p", "tick_period:=0.07"], "must be a whole multiple of physics_step"),
    ],
)
def test_bad_parameter_on_the_command_line_exits_2_without_traceback(ros_args, message):
    proc = subprocess.run([sys.executable, "-m", "rob1a_sim.node", "--ros-args", *ros_args],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2
    assert message in proc.stderr
    assert "Traceback" not in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1


def test_acks_of_another_run_never_step_the_sim(ros_context):
    """Two runs on one ROS domain: the sim steps only on acks that carry its own run id."""
    from std_msgs.msg import Header

    from rob1a_interfaces import topics as names
    from rob1a_interfaces.lockstep import format_ack, parse_manifest

    sim = make_sim(ros_context, mode="fast", lockstep=True, run_id="runa", lockstep_resend=0.05)
    probe = Node("stranger", context=ros_context)
    ack_pub = probe.create_publisher(Header, names.LOCKSTEP_ACK, qos.LOCKSTEP)
    seen: list[str] = []
    probe.create_subscription(Header, names.LOCKSTEP_TICK, lambda m: seen.append(m.frame_id), qos.LOCKSTEP)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(sim)
    executor.add_node(probe)
    try:
        assert spin_until(executor, lambda: bool(seen), timeout=60.0)
        assert parse_manifest(seen[-1]).run == "runa"
        ack_pub.publish(Header(frame_id=format_ack("runb", "control", 0)))   # stamp 0, another run
        spin_for(executor, 0.5)
        assert sim.sim.readings.tick == 0                                   # not stepped
        ack_pub.publish(Header(frame_id=format_ack("runa", "control", 0)))
        assert spin_until(executor, lambda: sim.sim.readings.tick >= 1, timeout=30.0)
    finally:
        executor.shutdown()
        probe.destroy_node()
        sim.destroy_node()


@pytest.fixture
def own_domain():
    """The by-hand tests read latched topics: a ROS domain of their own (ros_helpers.own_domain)."""
    with ros_helpers.own_domain() as claimed:
        yield claimed


def test_a_run_by_hand_ends_with_its_marks_in_the_terminal_latched_and_the_sim_holding_still(own_domain):
    """sim + filters + control as in the README's three terminals (fast lockstep, in one
    process): the run ends at full marks; the sim's log says so; a later
    ``rob1a topic echo sim/marks --once`` prints those final marks, not the first ones of
    the run; and the sim steps no more (/clock stands still) while the echo runs."""
    from rosgraph_msgs.msg import Clock

    import os

    from rob1a_control.node import ControlNode
    from rob1a_filters.node import FilterNode

    claim, ros_context = own_domain
    sim = SimNode(node_name="sim_by_hand", context=ros_context,
                  parameter_overrides=params(scene="qualify1", seed=1, mode="fast", lockstep=True))
    filters = FilterNode(context=ros_context, parameter_overrides=params(use_sim_time=True))
    control = ControlNode(context=ros_context, parameter_overrides=params(use_sim_time=True, scenario="qualify1"))
    probe = Node("probe", context=ros_context)
    rosout = RosoutLines(probe)
    clocks: list[int] = []
    probe.create_subscription(Clock, "/clock", lambda m: clocks.append(m.clock.sec * 10**9 + m.clock.nanosec),
                              qos.CLOCK)
    executor = SingleThreadedExecutor(context=ros_context)
    for node in (sim, filters, control, probe):
        executor.add_node(node)
    try:
        assert spin_until(executor, lambda: rosout.has("sim_by_hand", "final marks"), timeout=120.0), rosout.of("sim_by_hand")
        assert "succeeded" in control.result_json
        assert rosout.has("sim_by_hand", "run over at t = ", "info") and rosout.has("sim_by_hand", "control result succeeded")
        assert rosout.has("sim_by_hand", "final marks at t = ") and rosout.has("sim_by_hand", "1.00 / 1 (wp1 1.00), score 2.00 / 2")
        ended_at, seen = sim.sim.time_ns, len(clocks)
        echo = subprocess.Popen([sys.executable, "-m", "rob1a_bringup.cli", "topic", "echo", "sim/marks", "--once",
                                 "--timeout", "60"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                env=claim.pass_to(dict(os.environ)))
        try:
            while echo.poll() is None:   # the nodes go on spinning while the echo joins
                executor.spin_once(timeout_sec=0.05)
            out, err = echo.communicate(timeout=10)
        finally:
            if echo.poll() is None:
                echo.kill()
        assert echo.returncode == 0, err
        assert "message: final" in out
        assert "key: wp1\n  value: '1.0000'" in out and "key: total\n  value: '1.0000'" in out, out
        assert sim.sim.time_ns == ended_at                           # held still: no step after the result
        assert set(clocks[seen:]) <= {ended_at}                       # and no /clock ahead of it
    finally:
        executor.shutdown()
        for node in (probe, control, filters, sim):
            node.destroy_node()


@pytest.mark.slow
def test_three_terminals_by_hand_the_sims_terminal_tells_the_end_and_the_echo_reads_the_final_marks(tmp_path,
                                                                                                    own_domain):
    """The README's three terminals (qualify 1, fast lockstep), as processes: the sim's own
    terminal prints the result and the final marks at its default log level; then
    ``rob1a topic echo sim/marks --once`` prints the final marks and ``sim/status`` says
    the sim has finished at the time of the result."""
    import os
    import re
    import signal
    import time

    bin_dir = os.path.dirname(sys.executable)
    env = own_domain[0].pass_to(dict(os.environ))   # three terminals with the same environment
    sim_err = tmp_path / "sim.err"
    started = []
    try:
        for cmd, err in [
            ([f"{bin_dir}/rob1a-sim", "--ros-args", "-p", "scene:=qualify1", "-p", "seed:=1", "-p", "mode:=fast",
              "-p", "lockstep:=true"], sim_err),
            ([f"{bin_dir}/rob1a-filters", "--ros-args", "-p", "use_sim_time:=true"], tmp_path / "filters.err"),
            ([f"{bin_dir}/rob1a-control", "--ros-args", "-p", "use_sim_time:=true", "-p", "scenario:=qualify1"],
             tmp_path / "control.err"),
        ]:
            started.append(subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=open(err, "w"),
                                            stdin=subprocess.DEVNULL, env=env))
        deadline = time.monotonic() + 180
        while "final marks" not in sim_err.read_text() and time.monotonic() < deadline:
            assert all(p.poll() is None for p in started), sim_err.read_text()
            time.sleep(0.1)
        text = sim_err.read_text()
        assert "[INFO]" in text and "[sim]: run over at t = " in text, text
        assert "control result succeeded (all 3 tasks succeeded); stopped stepping" in text
        assert "final marks at t = " in text and "1.00 / 1 (wp1 1.00), score 2.00 / 2" in text
        ended = re.search(r"run over at t = (\d+\.\d+) s", text).group(1)

        def echo(topic: str) -> str:
            proc = subprocess.run([sys.executable, "-m", "rob1a_bringup.cli", "topic", "echo", topic, "--once",
                                   "--timeout", "60"], capture_output=True, text=True, timeout=120, env=env)
            assert proc.returncode == 0, proc.stderr
            return proc.stdout

        marks = echo("sim/marks")
        assert "message: final" in marks and "key: total\n  value: '1.0000'" in marks, marks
        status = echo("sim/status")
        assert "message: finished" in status and f"key: sim_time\n  value: '{ended}0'" in status, status
    finally:
        for proc in reversed(started):
            if proc.poll() is None:
                proc.send_signal(signal.SIGINT)
        for proc in started:
            try:
                proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                proc.kill()
    assert [p.returncode for p in started] == [0, 0, 0]
    assert "Traceback" not in sim_err.read_text()
