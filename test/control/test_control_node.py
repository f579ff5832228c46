"""ControlNode in process with real rclpy: lockstep protocol, timer mode, parameters, errors,
and the whole stack (SimNode + FilterNode + ControlNode) running a scenario to its result."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import pytest
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter

from ros_helpers import RosoutLines, spin_for, spin_until, spin_until_matched
from rob1a_control.errors import ScenarioError
from rob1a_interfaces.config import ConfigError
from rob1a_interfaces import topics
from rob1a_interfaces.lockstep import format_manifest, parse_ack

from rob1a_interfaces.ros import qos
from rob1a_interfaces.ros.params import ParameterError

pytestmark = pytest.mark.ros

RUN = "testrun"

REPO = Path(__file__).resolve().parents[2]
MPT = 2 * math.pi * 0.03 / 200   # Rob1A metres per tick


def make_control(ctx, node_name: str = "control", **values):
    from rob1a_control.node import ControlNode

    return ControlNode(node_name=node_name, context=ctx,
                       parameter_overrides=[Parameter(k, value=v) for k, v in values.items()])


@pytest.fixture
def short_scenario(tmp_path) -> Path:
    path = tmp_path / "short.yaml"
    path.write_text("robot: rob1a\nperiod: 0.05\ntasks:\n"
                    "  - move: {distance: 0.1, speed: 50, settle_time: 0.0, slow_down: 0.0}\n")
    return path


class FakeSim:
    """A test node that plays the simulator's side of the lockstep protocol by hand."""

    def __init__(self, ctx, *, filtered: bool = False) -> None:
        from geometry_msgs.msg import Twist
        from sensor_msgs.msg import Imu, JointState, Range
        from std_msgs.msg import Header, String

        self.node = Node("fake_sim", context=ctx)
        self.Header, self.Range, self.Imu, self.JointState = Header, Range, Imu, JointState
        pre = topics.FILTERED_PREFIX if filtered else ""
        self.sonar_pubs = {n: self.node.create_publisher(Range, f"{pre}sonar/{n}", qos.SENSOR)
                           for n in ("front", "back", "left", "right")}
        self.heading_pub = self.node.create_publisher(Imu, pre + topics.HEADING, qos.SENSOR)
        self.ticks_pub = self.node.create_publisher(JointState, topics.WHEEL_TICKS, qos.SENSOR)
        self.tick_pub = self.node.create_publisher(Header, topics.LOCKSTEP_TICK, qos.LOCKSTEP)
        self.filters_tick_pub = self.node.create_publisher(Header, topics.FILTERS_TICK, qos.LOCKSTEP)
        self.cmds: list[tuple[float, float]] = []
        self.acks: list[tuple[int, str]] = []
        self.states: list[str] = []
        self.results: list[str] = []
        self.node.create_subscription(Twist, topics.CMD_VEL,
                                      lambda m: self.cmds.append((m.linear.x, m.angular.z)), qos.COMMAND)
        self.node.create_subscription(Header, topics.LOCKSTEP_ACK,
                                      lambda m: self.acks.append((m.stamp.sec * 10**9 + m.stamp.nanosec,
                                                                  m.frame_id)), qos.LOCKSTEP)
        self.node.create_subscription(String, topics.CONTROL_STATE, lambda m: self.states.append(m.data), qos.STATUS)
        self.node.create_subscription(String, topics.CONTROL_RESULT, lambda m: self.results.append(m.data), qos.STATUS)

    def header(self, ns: int, frame: str = ""):
        h = self.Header(frame_id=frame)
        h.stamp.sec, h.stamp.nanosec = divmod(ns, 10**9)
        return h

    def data(self, ns: int, ticks: tuple[int, int], front: float = math.inf, heading: float = 90.0,
             joints: dict[str, float] | None = None) -> list[str]:
        names = []
        for name, pub in self.sonar_pubs.items():
            pub.publish(self.Range(header=self.header(ns), range=front if name == "front" else math.inf))
            names.append(pub.topic_name)
        imu = self.Imu(header=self.header(ns))
        yaw = math.radians(90.0 - heading)
        imu.orientation.z, imu.orientation.w = math.sin(yaw / 2), math.cos(yaw / 2)
        self.heading_pub.publish(imu)
        names.append(self.heading_pub.topic_name)
        if joints is None:
            joints = {"left_wheel": ticks[0], "right_wheel": ticks[1]}
        self.ticks_pub.publish(self.JointState(header=self.header(ns), name=list(joints),
                                               position=[float(v) for v in joints.values()]))
        return names

    def tick(self, ns: int, index: int, announced: list[str], filters: list[str] | None = None) -> None:
        self.tick_pub.publish(self.header(ns, format_manifest(RUN, index, announced)))
        if filters is not None:
            self.filters_tick_pub.publish(self.header(ns, format_manifest(RUN, index, filters)))


def spin_pair(ctx, *nodes):
    executor = SingleThreadedExecutor(context=ctx)
    for n in nodes:
        executor.add_node(n)
    return executor


def test_lockstep_participant_follows_the_protocol(ros_context, short_scenario):
    control = make_control(ros_context, scenario=str(short_scenario), use_filtered=False)
    sim = FakeSim(ros_context)
    executor = spin_pair(ros_context, control, sim.node)
    try:
        assert spin_until(executor, lambda: sim.states == ["0 move waiting"], timeout=5.0)   # latched
        spin_until_matched(executor, [control, sim.node])          # every input and output matched
        # tick 0: data first, then the tick
        announced = sim.data(0, (0, 0)) + [sim.ticks_pub.topic_name]
        sim.tick(0, 0, [t for t in announced if t])
        assert spin_until(executor, lambda: len(sim.acks) == 1)
        assert sim.acks[0] == (0, f"{RUN} control 1")
        assert spin_until(executor, lambda: len(sim.cmds) == 1)
        v, omega = sim.cmds[0]
        assert v == pytest.approx(0.5 * 12.0 * 0.03) and omega == pytest.approx(0.0)   # 50 % forward
        # the sim re-sends tick 0: same ack again, no new command
        sim.tick(0, 0, announced)
        assert spin_until(executor, lambda: len(sim.acks) == 2)
        assert sim.acks[1] == (0, f"{RUN} control 1") and len(sim.cmds) == 1
        # tick 1: the tick before its data (DDS gives no order between topics)
        ns = 50_000_000
        sim.tick(ns, 1, announced)
        spin_for(executor, 0.2)
        assert len(sim.acks) == 2                                   # still waiting for the data
        sim.data(ns, (53, 53))
        assert spin_until(executor, lambda: len(sim.acks) == 3)
        assert sim.acks[2] == (ns, f"{RUN} control 2")
        # tick 2: 0.1 m done -> the scenario ends; the command is zero from now on
        n = round(0.1 / MPT) + 1
        sim.data(2 * ns, (n, n))
        sim.tick(2 * ns, 2, announced)
        assert spin_until(executor, lambda: len(sim.results) == 1 and len(sim.acks) == 4)
        assert sim.cmds[-1] == (0.0, 0.0)
        result = json.loads(sim.results[0])
        assert result["result"] == "succeeded"
        assert result["sim_time_s"] == pytest.approx(0.1)
        assert result["tasks"][0]["kind"] == "move" and result["robot"] == "rob1a"
        assert result["loop"]["iterations"] == 3 and result["loop"]["period_s"] == 0.05
        assert sim.states[-1] == "0 move succeeded"
        sim.data(3 * ns, (n, n))
        sim.tick(3 * ns, 3, announced)
        assert spin_until(executor, lambda: len(sim.acks) == 5)
        assert sim.cmds[-1] == (0.0, 0.0) and len(sim.results) == 1   # result published once
        assert parse_ack(sim.acks[-1][1]).commands_sent == control.commands_sent == 4
    finally:
        executor.shutdown()
        control.destroy_node()


def test_filtered_inputs_wait_for_the_filter_nodes_tick(ros_context, short_scenario):
    control = make_control(ros_context, scenario=str(short_scenario))     # use_filtered defaults to true
    raw = FakeSim(ros_context, filtered=False)
    filt = FakeSim(ros_context, filtered=True)
    executor = spin_pair(ros_context, control, raw.node, filt.node)
    try:
        spin_until_matched(executor, [control, raw.node, filt.node])
        raw_topics = raw.data(0, (0, 0))                 # raw sonars: not this node's inputs
        raw.tick(0, 0, raw_topics + [raw.ticks_pub.topic_name])
        spin_for(executor, 0.2)
        assert raw.acks == []                             # the filters have not spoken yet
        filtered_topics = filt.data(0, (0, 0))
        filt.tick(0, 0, [], filters=filtered_topics)
        assert spin_until(executor, lambda: len(raw.acks) == 1)
        assert control.observation(0.0).sonars["front"] == math.inf
        assert control.observation(0.0).heading == pytest.approx(90.0)
    finally:
        executor.shutdown()
        control.destroy_node()


def test_wheel_ticks_are_read_by_joint_name_and_a_message_without_them_is_ignored(ros_context, short_scenario):
    control = make_control(ros_context, scenario=str(short_scenario), use_filtered=False)
    sim = FakeSim(ros_context)
    executor = spin_pair(ros_context, control, sim.node)
    try:
        spin_until_matched(executor, [control, sim.node])
        announced = sim.data(0, (0, 0)) + [sim.ticks_pub.topic_name]
        sim.tick(0, 0, announced)
        assert spin_until(executor, lambda: len(sim.acks) == 1)
        # Another joint first and the wheels in the other order: still found by name.
        ns = 50_000_000
        sim.data(ns, (0, 0), joints={"caster": 99.0, "right_wheel": 31.0, "left_wheel": 17.0})
        sim.tick(ns, 1, announced)
        assert spin_until(executor, lambda: len(sim.acks) == 2)
        obs = control.observation(0.1)
        assert (obs.ticks_left, obs.ticks_right) == (17, 31)
        # No wheel names: ignored, so tick 2 never completes and its ack never comes.
        sim.data(2 * ns, (0, 0), joints={"a": 5.0, "b": 6.0})
        sim.tick(2 * ns, 2, announced)
        spin_for(executor, 0.3)
        assert len(sim.acks) == 2
        obs = control.observation(0.15)
        assert (obs.ticks_left, obs.ticks_right) == (17, 31)
    finally:
        executor.shutdown()
        control.destroy_node()


def test_control_period_longer_than_the_tick_acks_every_tick_commands_every_other(ros_context, tmp_path):
    path = tmp_path / "slow.yaml"
    path.write_text("period: 0.1\ntasks: [{stop: {duration: 5.0}}]\n")
    control = make_control(ros_context, scenario=str(path), use_filtered=False)
    sim = FakeSim(ros_context)
    executor = spin_pair(ros_context, control, sim.node)
    try:
        spin_until_matched(executor, [control, sim.node])
        for i in range(4):
            ns = i * 50_000_000
            announced = sim.data(ns, (0, 0))
            sim.tick(ns, i, announced + [sim.ticks_pub.topic_name])
            assert spin_until(executor, lambda: len(sim.acks) == i + 1)
        assert [parse_ack(a[1]).commands_sent for a in sim.acks] == [1, 1, 2, 2]
        assert spin_until(executor, lambda: len(sim.cmds) == 2)
    finally:
        executor.shutdown()
        control.destroy_node()


def test_timer_mode_without_lockstep(ros_context, short_scenario):
    control = make_control(ros_context, scenario=str(short_scenario), lockstep=False, use_filtered=False)
    sim = FakeSim(ros_context)
    executor = spin_pair(ros_context, control, sim.node)
    try:
        spin_until_matched(executor, [control, sim.node])
        assert spin_until(executor, lambda: len(sim.cmds) >= 3)
        assert all(c == (0.0, 0.0) for c in sim.cmds)     # no wheel ticks yet: zero commands
        sim.data(0, (0, 0))
        assert spin_until(executor, lambda: any(c[0] > 0 for c in sim.cmds), timeout=5.0)
        assert sim.acks == []
    finally:
        executor.shutdown()
        control.destroy_node()


def test_a_flood_of_bad_and_good_wheel_ticks_never_stops_the_node(ros_context, tmp_path):
    """4000 wheel_ticks as fast as they go, bad ones (no wheel names, NaN) mixed in, while a
    task starts (an info line) and fails at its timeout (an error line from the same place)."""
    path = tmp_path / "stuck.yaml"
    path.write_text("period: 0.05\ntasks:\n  - move: {distance: 5.0, speed: 50, timeout: 0.5}\n")
    control = make_control(ros_context, node_name="control_flood", scenario=str(path), lockstep=False,
                           use_filtered=False)
    sim = FakeSim(ros_context)
    rosout = RosoutLines(sim.node)
    executor = spin_pair(ros_context, control, sim.node)
    try:
        # The first data, sent until it arrives (the match may take a while).
        assert spin_until(executor, lambda: bool(sim.data(0, (0, 0))) and rosout.has("control_flood", "task 0 (move) started",
                                                                                     "info"), timeout=60.0)
        for i in range(4000):
            ns = (i + 1) * 1_000_000
            if i % 10 == 0:
                joints = {"a": 1.0, "b": 2.0} if i % 20 == 0 else {"left_wheel": math.nan, "right_wheel": 0.0}
                sim.ticks_pub.publish(sim.JointState(header=sim.header(ns), name=list(joints),
                                                     position=list(joints.values())))
            else:
                sim.ticks_pub.publish(sim.JointState(header=sim.header(ns), name=["left_wheel", "right_wheel"],
                                                     position=[float(i), float(i)]))
            if i % 25 == 0:
                executor.spin_once(timeout_sec=0.0)
        assert spin_until(executor, lambda: bool(sim.results), timeout=20.0)
        assert json.loads(sim.results[-1])["result"] == "failed"
        assert spin_until(executor, lambda: rosout.has("control_flood", "scenario failed", "error"), timeout=60.0)
        assert spin_until(executor, lambda: rosout.has("control_flood", "ignored wheel_ticks", "warning"),
                          timeout=60.0)
        sent = len(sim.cmds)
        assert spin_until(executor, lambda: len(sim.cmds) > sent + 5, timeout=60.0)  # the loop goes on
        obs = control.observation(0.0)
        assert obs is not None and obs.ticks_left > 0                                  # good ones were taken
    finally:
        executor.shutdown()
        control.destroy_node()
    assert len(rosout.of("control_flood", "warning")) < 20   # a flood is a few lines, not one per message


@pytest.mark.parametrize(
    "values, error, message",
    [
        ({}, ParameterError, "parameter 'scenario': required"),
        ({"scenario": "no_such_scenario"}, ConfigError, "unknown scenario 'no_such_scenario'"),
        ({"scenario": "square", "period": -1.0}, ParameterError, "parameter 'period': must be a number in [0, 1]"),
        ({"scenario": "square", "participant": "two words"}, ParameterError, "parameter 'participant': must be one word"),
        ({"scenario": "square", "robot": "nobot"}, ConfigError, "unknown robot 'nobot'"),
        ({"scenario": "square", "mode": "warp"}, ParameterError,
         "parameter 'mode': must be one of fast, realtime, got 'warp'"),
        ({"scenario": "square", "real_time_factor": 0.0}, ParameterError,
         "parameter 'real_time_factor': must be a number in [0.001, 1000]"),
    ],
)
def test_bad_parameters_are_one_clear_error(ros_context, values, error, message):
    with pytest.raises(error) as info:
        make_control(ros_context, **values)
    assert message in str(info.value)


def test_bad_scenario_file_names_file_task_and_field(ros_context, tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text("tasks: [{turn: {by_deg: 90, speeed: 3}}]\n")
    with pytest.raises(ScenarioError, match=r"bad.yaml: tasks\[0\]\.turn\.speeed: unknown field"):
        make_control(ros_context, scenario=str(path))


def test_params_file_and_ros_args(tmp_path):
    import rclpy
    from rclpy.context import Context

    ctx = Context()
    rclpy.init(args=["prog", "--ros-args", "--params-file", str(REPO / "src" / "rob1a_config" / "params" / "control.yaml"),
                     "-p", "period:=0.1"], context=ctx)
    try:
        control = make_control(ctx)
        assert control.scenario.name == "square"
        assert control.robot.name == "rob1a"
        assert control.period == 0.1 and control.lockstep and control.use_filtered
        control.destroy_node()
    finally:
        rclpy.try_shutdown(context=ctx)


def test_start_up_error_is_one_line_and_exit_code_2():
    proc = subprocess.run(
        [sys.executable, "-m", "rob1a_control.node", "--ros-args", "-p", "scenario:=no_such_scenario"],
        capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert lines[-1].startswith("rob1a-control: error: unknown scenario 'no_such_scenario'")
    assert "Traceback" not in proc.stderr


def test_whole_stack_sim_filters_control_runs_a_scenario_to_its_result(ros_context, tmp_path):
    """SimNode + FilterNode + ControlNode in one process, fast lockstep, filtered inputs."""
    from rob1a_filters.node import FilterNode
    from rob1a_sim.node import SimNode

    path = tmp_path / "stack.yaml"
    path.write_text("robot: rob1a\ntasks:\n"
                    "  - turn: {by_deg: 90, using: compass, samples: 10}\n"
                    "  - move: {distance: 0.5, speed: 70}\n"
                    "  - stop\n")
    sim = SimNode(context=ros_context, parameter_overrides=[
        Parameter("seed", value=3), Parameter("mode", value="fast"), Parameter("lockstep", value=True)])
    filters = FilterNode(context=ros_context, parameter_overrides=[Parameter("use_sim_time", value=True)])
    control = make_control(ros_context, scenario=str(path))
    executor = spin_pair(ros_context, sim, filters, control)
    try:
        assert spin_until(executor, lambda: control.result_json is not None, timeout=60.0)
        result = json.loads(control.result_json)
        assert result["result"] == "succeeded", result["reason"]
        pose = sim.sim.readings.pose
        assert abs(pose.heading_deg - 180.0) < 2.5                  # East + 90 deg clockwise = South
        assert math.hypot(pose.x, pose.y + 0.5) < 0.02              # 0.5 m South of the start
        assert result["loop"]["iterations"] == control.iterations
    finally:
        executor.shutdown()
        for node in (control, filters, sim):
            node.destroy_node()
