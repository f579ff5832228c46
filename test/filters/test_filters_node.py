"""FilterNode in-process with real rclpy: a fake simulator that follows the sim's contract.

The fake sim publishes raw ``sonar/<name>`` (Range) and ``heading`` (Imu) stamped with the
tick time T, then ``lockstep/tick`` (stamp T, manifest of the resolved topics it published),
and listens to the filtered topics and ``filters/tick``.
"""

from __future__ import annotations

import math
import os
import random
import signal
import statistics
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

pytestmark = pytest.mark.ros

rclpy = pytest.importorskip("rclpy")

from builtin_interfaces.msg import Time  # noqa: E402
from geometry_msgs.msg import Quaternion  # noqa: E402
from rclpy.node import Node  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from sensor_msgs.msg import Imu, Range  # noqa: E402
from std_msgs.msg import Header  # noqa: E402

from ros_helpers import RosoutLines, spin_for, spin_until  # noqa: E402

from rob1a_filters import compass_from_yaw, quaternion_from_yaw, wrap_degrees_signed, yaw_from_compass, yaw_from_quaternion  # noqa: E402
from rob1a_interfaces.ros.params import ParameterError  # noqa: E402
from rob1a_filters.node import FilterNode  # noqa: E402
from rob1a_interfaces import topics  # noqa: E402
from rob1a_interfaces.ros import qos  # noqa: E402
from rob1a_interfaces.lockstep import format_manifest, parse_manifest  # noqa: E402

RUN = "testrun"

REPO = Path(__file__).resolve().parents[2]
TICK_NS = 100_000_000  # 10 Hz
SONARS = ["front", "left"]


def stamp_of(t_ns: int) -> Time:
    return Time(sec=t_ns // 1_000_000_000, nanosec=t_ns % 1_000_000_000)


def ns_of(stamp: Time) -> int:
    return stamp.sec * 1_000_000_000 + stamp.nanosec


class FakeSim(Node):
    """Publishes raw sensors and ticks like rob1a_sim; records what the filter node sends."""

    def __init__(self, context, sonars=SONARS):
        super().__init__("fake_sim", context=context)
        self.sonar_pubs = {n: self.create_publisher(Range, topics.sonar(n), qos.SENSOR) for n in sonars}
        self.heading_pub = self.create_publisher(Imu, topics.HEADING, qos.SENSOR)
        self.tick_pub = self.create_publisher(Header, topics.LOCKSTEP_TICK, qos.LOCKSTEP)
        self.filtered: dict[str, list] = {}
        self.ticks: list[Header] = []
        self._subs = []
        for raw in [topics.sonar(n) for n in sonars]:
            self._listen(Range, topics.filtered(raw))
        self._listen(Imu, topics.filtered(topics.HEADING))
        self._subs.append(self.create_subscription(Header, topics.FILTERS_TICK, self.ticks.append, qos.LOCKSTEP))

    def _listen(self, msg_type, topic):
        sub = self.create_subscription(msg_type, topic, lambda m, t=topic: self.filtered[t].append(m), qos.SENSOR)
        self.filtered[topic] = []
        self._subs.append(sub)

    def connected(self) -> bool:
        pubs = [*self.sonar_pubs.values(), self.heading_pub, self.tick_pub]
        return all(p.get_subscription_count() >= 1 for p in pubs) and all(
            s.get_publisher_count() >= 1 for s in self._subs
        )

    def send_data(self, t_ns: int, sonars: dict[str, float], heading_deg: float | None) -> list[str]:
        sent = []
        for name, value in sonars.items():
            msg = Range(header=Header(stamp=stamp_of(t_ns), frame_id=f"sonar_{name}"))
            msg.radiation_type = Range.ULTRASOUND
            msg.field_of_view, msg.min_range, msg.max_range, msg.range = 0.35, 0.02, 1.5, value
            self.sonar_pubs[name].publish(msg)
            sent.append(self.sonar_pubs[name].topic_name)
        if heading_deg is not None:
            msg = Imu(header=Header(stamp=stamp_of(t_ns), frame_id="base_link"))
            x, y, z, w = quaternion_from_yaw(yaw_from_compass(heading_deg))
            msg.orientation = Quaternion(x=x, y=y, z=z, w=w)
            msg.orientation_covariance[0] = 4.0
            msg.angular_velocity_covariance[0] = -1.0
            msg.linear_acceleration_covariance[0] = -1.0
            self.heading_pub.publish(msg)
            sent.append(self.heading_pub.topic_name)
        return sent

    def send_tick(self, index: int, t_ns: int, sent: list[str]) -> None:
        self.tick_pub.publish(Header(stamp=stamp_of(t_ns), frame_id=format_manifest(RUN, index, sent)))


@pytest.fixture
def ros(ros_context):
    """An EventsExecutor bound to the test's context, plus a list of nodes to tear down."""
    from rclpy.experimental import EventsExecutor

    executor = EventsExecutor(context=ros_context)
    nodes: list[Node] = []

    def add(node: Node) -> Node:
        nodes.append(node)
        executor.add_node(node)
        return node

    try:
        yield ros_context, executor, add
    finally:
        for node in nodes:
            executor.remove_node(node)
            node.destroy_node()
        executor.shutdown()


def start(ros, node_name: str = "filters", **params):
    context, executor, add = ros
    overrides = [Parameter("sonars", value=SONARS)] + [Parameter(k, value=v) for k, v in params.items()]
    node = add(FilterNode(node_name, context=context, parameter_overrides=overrides))
    sim = add(FakeSim(context))
    assert spin_until(executor, sim.connected, timeout=15.0), "discovery failed"
    return node, sim, executor


def run_tick(sim, executor, index, sonars, heading, *, expect_tick=True):
    t_ns = (index + 1) * TICK_NS
    sent = sim.send_data(t_ns, sonars, heading)
    sim.send_tick(index, t_ns, sent)
    if expect_tick:
        assert spin_until(executor, lambda: any(ns_of(h.stamp) == t_ns for h in sim.ticks), timeout=30.0)
        expected = {topics.filtered(t.lstrip("/")) for t in sent}
        assert spin_until(
            executor,
            lambda: all(any(ns_of(m.header.stamp) == t_ns for m in sim.filtered[t]) for t in expected),
            timeout=30.0,
        )
    return t_ns


def heading_of(msg: Imu) -> float:
    q = msg.orientation
    return compass_from_yaw(yaw_from_quaternion(q.x, q.y, q.z, q.w))


def circular_variance_deg(values, centre):
    return statistics.pvariance([wrap_degrees_signed(v - centre) for v in values])


def test_stationary_robot_noise_is_reduced_and_ticks_follow_the_protocol(ros):
    node, sim, executor = start(ros)
    rng = random.Random(12)
    raw = {"front": [], "left": [], "heading": []}
    no_detection_ticks = {20, 21, 40}
    for i in range(70):
        front = math.inf if i in no_detection_ticks else 0.80 + rng.gauss(0.0, 0.03)
        left = 0.45 + rng.gauss(0.0, 0.03)
        heading = (3.0 + rng.gauss(0.0, 2.0)) % 360.0  # around North: wraps 359 <-> 1
        raw["front"].append(front)
        raw["left"].append(left)
        raw["heading"].append(heading)
        run_tick(sim, executor, i, {"front": front, "left": left}, heading)

    # filters/tick: one per tick, stamp T, manifest = index + resolved filtered topics of T
    assert len(sim.ticks) == 70
    expected_topics = {"/filtered/sonar/front", "/filtered/sonar/left", "/filtered/heading"}
    for i, tick in enumerate(sim.ticks):
        manifest = parse_manifest(tick.frame_id)
        assert manifest.index == i
        assert ns_of(tick.stamp) == (i + 1) * TICK_NS
        assert set(manifest.topics) == expected_topics and len(manifest.topics) == 3

    front = sim.filtered["filtered/sonar/front"]
    left = sim.filtered["filtered/sonar/left"]
    heading = sim.filtered["filtered/heading"]
    assert len(front) == len(left) == len(heading) == 70
    assert [ns_of(m.header.stamp) for m in front] == [(i + 1) * TICK_NS for i in range(70)]
    assert {m.header.frame_id for m in front} == {"sonar_front"}
    assert {m.header.frame_id for m in left} == {"sonar_left"}
    assert all(m.radiation_type == Range.ULTRASOUND and m.max_range == pytest.approx(1.5) for m in front)
    # no detection stays +inf, at the same ticks
    assert [i for i, m in enumerate(front) if math.isinf(m.range)] == sorted(no_detection_ticks)
    assert all(m.range > 0 for m in front)

    # measurable variance drop (median:3 + iir:0.6 keeps about a quarter of it)
    raw_left, filt_left = raw["left"][5:], [m.range for m in left][5:]
    assert statistics.pvariance(filt_left) < 0.5 * statistics.pvariance(raw_left)
    assert statistics.fmean(filt_left) == pytest.approx(0.45, abs=0.01)
    raw_front = [x for x in raw["front"][5:] if math.isfinite(x)]
    filt_front = [m.range for m in front[5:] if math.isfinite(m.range)]
    assert statistics.pvariance(filt_front) < 0.6 * statistics.pvariance(raw_front)

    raw_var = circular_variance_deg(raw["heading"][5:], 3.0)
    filt_headings = [heading_of(m) for m in heading][5:]
    assert circular_variance_deg(filt_headings, 3.0) < 0.6 * raw_var
    assert all(abs(wrap_degrees_signed(h - 3.0)) < 8.0 for h in filt_headings)  # never near 183
    assert heading[0].orientation_covariance[0] == pytest.approx(4.0)
    assert heading[0].angular_velocity_covariance[0] == -1.0
    # one chain per sonar
    assert node.sonar_filters["front"].chain is not node.sonar_filters["left"].chain


def test_duplicates_late_data_and_replay_of_a_completed_tick(ros):
    node, sim, executor = start(ros)
    t0 = run_tick(sim, executor, 0, {"front": 0.8, "left": 0.5}, 90.0)
    first = {t: [m.range for m in msgs] for t, msgs in sim.filtered.items() if "sonar" in t}

    # the sim re-sends tick 0 and its data (here with other values): the data is ignored,
    # the stored outputs and filters/tick of tick 0 are published again
    sent = sim.send_data(t0, {"front": 0.1, "left": 0.1}, 10.0)
    sim.send_tick(0, t0, sent)
    assert spin_until(executor, lambda: len(sim.ticks) == 2 and len(sim.filtered["filtered/sonar/front"]) == 2)
    assert sim.ticks[1].frame_id == sim.ticks[0].frame_id and sim.ticks[1].stamp == sim.ticks[0].stamp
    assert [m.range for m in sim.filtered["filtered/sonar/front"]] == [first["filtered/sonar/front"][0]] * 2
    assert node.sonar_filters["front"].chain.stages[0].update(0.8) == pytest.approx(0.8)  # saw 0.8 only

    # tick 1 announces only the heading (the sonars run at half the rate)
    run_tick(sim, executor, 1, {}, 91.0)
    assert parse_manifest(sim.ticks[-1].frame_id).topics == ("/filtered/heading",)

    # tick 2: the tick arrives before its data; nothing is published until the data is in
    t2 = 3 * TICK_NS
    sim.send_tick(2, t2, ["/sonar/front", "/heading"])
    spin_for(executor, 0.3)
    assert len(sim.ticks) == 3
    sim.send_data(t2, {"front": 0.8}, None)
    spin_for(executor, 0.2)
    assert len(sim.ticks) == 3  # still waiting for the heading
    sim.send_data(t2, {}, 92.0)
    assert spin_until(executor, lambda: len(sim.ticks) == 4)
    tick = sim.ticks[-1]
    assert ns_of(tick.stamp) == t2
    assert parse_manifest(tick.frame_id) == parse_manifest(format_manifest(RUN, 2, ["/filtered/heading", "/filtered/sonar/front"]))

    # a tick with nothing for the filters completes at once, with an empty manifest
    run_tick(sim, executor, 3, {}, None)
    assert parse_manifest(sim.ticks[-1].frame_id).topics == ()


def test_runtime_reconfiguration_rebuilds_the_chains(ros):
    node, sim, executor = start(ros)
    rng = random.Random(3)
    values = [0.6 + rng.gauss(0.0, 0.05) for _ in range(20)]
    for i, v in enumerate(values[:10]):
        run_tick(sim, executor, i, {"front": v, "left": v}, 45.0)
    smoothed = [m.range for m in sim.filtered["filtered/sonar/front"]]
    assert max(abs(a - b) for a, b in zip(smoothed[1:], values[1:10])) > 0.005  # filtered

    old_filter = node.sonar_filters["front"]
    result = node.set_parameters([Parameter("sonar_chain", value=["ma:0"])])[0]
    assert result.successful, result.reason
    assert node.get_parameter("sonar_chain").value == ["ma:0"]
    assert node.sonar_filters["front"] is not old_filter
    for i, v in enumerate(values[10:], start=10):
        run_tick(sim, executor, i, {"front": v, "left": v}, 45.0)
    passed = [m.range for m in sim.filtered["filtered/sonar/front"]][10:]
    raw32 = [float(np.float32(v)) for v in values[10:]]  # float32 as on the wire
    assert passed == raw32  # ma:0 passes readings through, exactly

    # an invalid spec is refused with a reason naming the parameter and the bad part; nothing changes
    result = node.set_parameters([Parameter("sonar_chain", value=["median:4"])])[0]
    assert not result.successful
    assert "parameter 'sonar_chain'" in result.reason and "median window=4: must be odd" in result.reason
    assert node.get_parameter("sonar_chain").value == ["ma:0"]
    # the compass chain: estimate the bias against the known heading (45), then correct it
    result = node.set_parameters([Parameter("heading_chain", value=["bias:3:45", "iir:0.5"])])[0]
    assert result.successful, result.reason
    assert node.heading_filter.spec.items == ["bias:3:45", "iir:0.5"] and node.heading_filter.spec.angular
    for i in range(20, 26):
        run_tick(sim, executor, i, {"front": 0.6, "left": 0.6}, 50.0)
    assert node.heading_filter.chain.bias_estimators[0].bias == pytest.approx(5.0, abs=1e-6)
    assert heading_of(sim.filtered["filtered/heading"][-1]) == pytest.approx(45.0, abs=1e-3)
    assert not node.set_parameters([Parameter("sonars", value=["front"])])[0].successful  # read only
    assert not node.set_parameters([Parameter("sonar_reset_gap", value=0)])[0].successful


def test_a_flood_of_bad_and_good_readings_and_ticks_never_stops_the_node(ros):
    """4000 sonar readings as fast as they go, no-detections and garbage mixed in, with
    malformed and foreign ticks among them, while a bias stage reports (an info line) and
    the relay refuses ticks (warnings): the node goes on filtering and says what it refused."""
    node, sim, executor = start(ros, node_name="filters_flood", sonar_chain=["bias:20:1.0", "median:3"])
    rosout = RosoutLines(sim)
    run_tick(sim, executor, 0, {"front": 1.0, "left": 1.0}, 90.0)   # the run this relay follows
    bad = [math.nan, -math.inf, 0.0, -1.0, math.inf]
    for i in range(4000):
        t_ns = (i + 2) * TICK_NS
        value = bad[i % 5] if i % 4 == 0 else 1.05
        sim.send_data(t_ns, {"front": value, "left": 1.05}, 90.0)
        if i % 7 == 0:
            sim.tick_pub.publish(Header(stamp=stamp_of(t_ns), frame_id="not a manifest"))
        if i % 11 == 0:
            sim.tick_pub.publish(Header(stamp=stamp_of(t_ns), frame_id=format_manifest("otherrun", i + 1, [])))
        if i % 25 == 0:
            executor.spin_once(timeout_sec=0.0)
    assert spin_until(executor, lambda: rosout.has("filters_flood", "bias", "info"), timeout=60.0)
    assert spin_until(executor, lambda: rosout.has("filters_flood", "ignored a malformed lockstep tick", "warning")
                      and rosout.has("filters_flood", "of another run ('otherrun')", "warning"), timeout=60.0)
    # Still filtering in step: a tick after the flood completes, with its filtered readings.
    run_tick(sim, executor, 5000, {"front": 1.05, "left": 1.05}, 90.0)
    assert math.isfinite(sim.filtered["filtered/sonar/left"][-1].range)
    assert len(rosout.of("filters_flood", "warning")) < 20   # a flood is a few lines, not one per message


def test_without_lockstep_outputs_are_published_at_once(ros):
    context, executor, add = ros
    add(FilterNode(context=context, parameter_overrides=[
        Parameter("sonars", value=["front"]), Parameter("lockstep", value=False),
        Parameter("sonar_chain", value=["iir:0.5"]),
    ]))
    sim = add(FakeSim(context, sonars=["front"]))
    assert spin_until(executor, lambda: sim.sonar_pubs["front"].get_subscription_count() >= 1
                      and sim._subs[0].get_publisher_count() >= 1, timeout=60.0)
    for i, v in enumerate([1.0, 0.0, 1.0]):  # 0.0: no detection (handout convention)
        sim.send_data((i + 1) * TICK_NS, {"front": v}, None)
    assert spin_until(executor, lambda: len(sim.filtered["filtered/sonar/front"]) == 3)
    assert [m.range for m in sim.filtered["filtered/sonar/front"]] == [1.0, math.inf, 1.0]
    spin_for(executor, 0.1)
    assert sim.ticks == []


@pytest.mark.parametrize(
    ("name", "value", "message"),
    [
        ("heading_chain", ["kalman:1"], "parameter 'heading_chain': chain spec ['kalman:1'] item 'kalman:1': unknown filter kind 'kalman'"),
        ("sonar_chain", ["median:3", "iir:0"], "parameter 'sonar_chain': chain spec ['median:3', 'iir:0'] item 'iir:0': first-order IIR b0=0.0: must be in ]0, 1]"),
        ("sonar_chain", 5, "parameter 'sonar_chain': must be a list, got 5"),
        ("sonars", ["front", "front"], "parameter 'sonars': sonar names ['front', 'front']: front listed twice"),
        ("sonars", ["front/left"], "parameter 'sonars': sonar name 'front/left': must start with a letter"),
        ("sonar_reset_gap", 0, "parameter 'sonar_reset_gap': must be an integer in [1, 1000000], got 0"),
        ("lockstep", "yes", "parameter 'lockstep': must be true or false, got 'yes'"),
    ],
)
def test_bad_initial_parameter_in_process(ros_context, name, value, message):
    with pytest.raises(ParameterError) as caught:
        FilterNode(context=ros_context, parameter_overrides=[Parameter(name, value=value)])
    assert str(caught.value).startswith(message)
    assert "\n" not in str(caught.value)


def _run_node(*ros_args, timeout=60):
    return subprocess.run(
        [sys.executable, "-m", "rob1a_filters.node", "--ros-args", *ros_args],
        capture_output=True, text=True, timeout=timeout, cwd=REPO,
    )


def test_main_bad_parameter_one_clear_line():
    result = _run_node("-p", "sonar_chain:=['iir:1.5']")
    assert result.returncode == 2
    assert result.stderr.strip().splitlines() == [
        "rob1a-filters: error: parameter 'sonar_chain': chain spec ['iir:1.5'] item 'iir:1.5': "
        "first-order IIR b0=1.5: must be in ]0, 1]"
    ]
    assert "Traceback" not in result.stderr + result.stdout


def test_main_with_the_example_params_file_and_ctrl_c():
    proc = subprocess.Popen(
        [sys.executable, "-m", "rob1a_filters.node", "--ros-args",
         "--params-file", str(REPO / "src/rob1a_config/params/filters.yaml"), "-p", "heading_chain:=['bias:40:90.0','iir:0.22']"],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, cwd=REPO,
        env={**os.environ, "RCUTILS_LOGGING_BUFFERED_STREAM": "0"},
    )
    watchdog = threading.Timer(40.0, proc.kill)  # never hang the suite
    watchdog.start()
    try:
        line = ""
        while "filtering sonars" not in line:  # skip DDS chatter before the start-up log line
            line = proc.stdout.readline()
            assert line, "the node exited before its start-up line"
        assert "filtering sonars ['front', 'back', 'left', 'right'] with ['median:3', 'iir:0.6']" in line
        assert "heading with ['bias:40:90.0', 'iir:0.22']; lockstep on" in line
        time.sleep(0.3)
        proc.send_signal(signal.SIGINT)
        out, _ = proc.communicate(timeout=20)
    finally:
        watchdog.cancel()
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 0
    assert "Traceback" not in out


P3DX_SONARS = [f"s{i}" for i in range(16)]


@pytest.mark.parametrize("chain", [["median:3", "iir:0.6"], ["bias:5:0.5", "median:3"]])
def test_every_filtered_sonar_is_the_raw_message_with_the_chains_range(ros, chain):
    """16 sonars (a P3-DX tick): each filtered message equals the raw one built field by
    field with only its range replaced by a reference chain's output, for every sonar and
    tick, no detections and bias stages included."""
    import struct

    from rclpy.serialization import deserialize_message, serialize_message

    from rob1a_filters.chain_spec import parse_chain_spec
    from rob1a_filters.sensor_filters import SensorFilter

    context, executor, add = ros
    node = add(FilterNode("filters16", context=context, parameter_overrides=[
        Parameter("sonars", value=P3DX_SONARS), Parameter("sonar_chain", value=chain)]))
    sim = add(FakeSim(context, sonars=P3DX_SONARS))
    assert spin_until(executor, sim.connected, timeout=15.0), "discovery failed"
    reference = {n: SensorFilter.for_range(parse_chain_spec(chain)) for n in P3DX_SONARS}
    rng = random.Random(26)
    expected: dict[str, list[Range]] = {n: [] for n in P3DX_SONARS}
    for i in range(30):
        values = {n: math.inf if rng.random() < 0.1 else rng.uniform(0.05, 1.4) for n in P3DX_SONARS}
        t_ns = run_tick(sim, executor, i, values, None)
        for name, value in values.items():
            msg = Range(header=Header(stamp=stamp_of(t_ns), frame_id=f"sonar_{name}"))
            msg.radiation_type = Range.ULTRASOUND
            msg.field_of_view, msg.min_range, msg.max_range = 0.35, 0.02, 1.5
            carried = struct.unpack("<f", struct.pack("<f", value))[0]  # the float32 the raw message carries
            msg.range = float(reference[name].update(carried))
            expected[name].append(deserialize_message(serialize_message(msg), Range))  # float32 fields as sent
    for name in P3DX_SONARS:
        assert sim.filtered[topics.filtered(topics.sonar(name))] == expected[name], name
    assert node.sonar_filters["s0"].chain is not node.sonar_filters["s15"].chain
