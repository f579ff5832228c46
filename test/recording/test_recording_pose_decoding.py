"""The summary's fixed-layout decoding of ground truth, odometry and /clock gives exactly
what ``mcap_ros2``'s decoder gives, on a real recorded bag (complete or cut short) and on
messages of every frame-id length serialized by rclpy."""

from __future__ import annotations

import math
import shutil
import time

import pytest
from geometry_msgs.msg import PoseStamped
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from nav_msgs.msg import Odometry
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.serialization import serialize_message
from rosgraph_msgs.msg import Clock

from ros_helpers import LockstepDriver, spin_until
from rob1a_recording.bag_reader import locate_bag
from rob1a_recording.pose_decoding import CLOCK, ODOMETRY, POSE_STAMPED, SummaryDecoders, decode_fixed, yaw_of
from rob1a_recording.recorder_node import RecorderNode, RecorderOptions
from rob1a_recording.run_summary import load_run, summarize_run

pytestmark = pytest.mark.ros

HOT = {"/ground_truth": POSE_STAMPED, "/odom": ODOMETRY, "/clock": CLOCK}


def reference(type_name: str, msg):
    """The value computed from mcap_ros2's full message, as the summary did before."""
    if type_name == CLOCK:
        return msg.clock.sec + msg.clock.nanosec * 1e-9
    pose = msg.pose if type_name == POSE_STAMPED else msg.pose.pose
    q = pose.orientation
    return (msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9, pose.position.x, pose.position.y,
            math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z)))


def as_tuple(value):
    return value if isinstance(value, float) else (value.t, value.x, value.y, value.yaw)


def record_arc(ros_context, folder, ticks: int = 300):
    """A real bag: the sim driven along an arc (yaw takes every quadrant), recorded."""
    from rob1a_sim.node import SimNode

    sim = SimNode(context=ros_context, parameter_overrides=[Parameter("mode", value="fast"),
                                                            Parameter("lockstep", value=True),
                                                            Parameter("seed", value=3)])
    driver = LockstepDriver(ros_context, lambda i: (0.2, 0.9))
    # Chunks flushed every 10 ms: many of them, so a cut inside one leaves the ones before.
    recorder = RecorderNode(RecorderOptions(output=folder, run_metadata={"scene": "basic", "seed": 3},
                                            flush_period=0.01), context=ros_context)
    executor = SingleThreadedExecutor(context=ros_context)
    for node in (sim, driver.node, recorder):
        executor.add_node(node)
    try:
        started = time.monotonic()
        # At least 0.1 wall s of recording, whatever the machine's speed: several chunks.
        assert spin_until(executor, lambda: sim.sim.readings.tick >= ticks and time.monotonic() - started > 0.1,
                          timeout=60.0)
        recorder.close()
    finally:
        executor.shutdown()
        recorder.destroy_node()
        sim.destroy_node()
        driver.node.destroy_node()


def test_a_recorded_bag_decodes_as_mcap_ros2_decodes_it_complete_and_cut_short(ros_context, tmp_path):
    bag = tmp_path / "arc"
    record_arc(ros_context, bag)
    with open(locate_bag(bag).mcap, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        expected = {t: [] for t in HOT}
        fixed = {t: [] for t in HOT}
        for _, channel, message, decoded in reader.iter_decoded_messages(topics=list(HOT), log_time_order=False):
            expected[channel.topic].append(reference(HOT[channel.topic], decoded))
            fixed[channel.topic].append(decode_fixed(HOT[channel.topic], message.data))
    assert all(len(v) >= 300 for v in expected.values())
    # Every message took the fixed layout, and gave the reference's values bit for bit.
    assert {t: [as_tuple(v) for v in values] for t, values in fixed.items()} == expected
    assert len({round(yaw, 1) for _, _, _, yaw in expected["/ground_truth"]}) > 30  # the arc turned
    run = load_run(bag)
    assert [as_tuple(p) for p in run.truth] == expected["/ground_truth"]
    assert [as_tuple(p) for p in run.odom] == expected["/odom"]
    assert run.clock_end == expected["/clock"][-1]
    assert summarize_run(run) == summarize_run(load_run(bag, fixed_layout=False))
    # Cut short (a killed recorder): the linear scan decodes through the same factories.
    cut = tmp_path / "cut"
    cut.mkdir()
    mcap = locate_bag(bag).mcap
    with open(mcap, "rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None
    chunks = sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset)
    assert len(chunks) >= 2
    middle = chunks[len(chunks) // 2]
    (cut / mcap.name).write_bytes(mcap.read_bytes()[: middle.chunk_start_offset + middle.chunk_length // 2])
    short, short_ref = load_run(cut / mcap.name), load_run(cut / mcap.name, fixed_layout=False)
    assert 0 < len(short.truth) < len(run.truth)
    assert short.truth == short_ref.truth and short.odom == short_ref.odom
    assert short.clock_end == short_ref.clock_end
    shutil.rmtree(cut)


def schemas_of(bag):
    with open(locate_bag(bag).mcap, "rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None
    return {summary.schemas[c.schema_id].name: summary.schemas[c.schema_id] for c in summary.channels.values()}


def messages(frame: str, child: str):
    pose = PoseStamped()
    pose.header.stamp.sec, pose.header.stamp.nanosec, pose.header.frame_id = 123, 456_789_012, frame
    pose.pose.position.x, pose.pose.position.y, pose.pose.position.z = -1.25, 3.5e-7, 9.0
    pose.pose.orientation.z, pose.pose.orientation.w = math.sin(-2.0), math.cos(-2.0)
    odom = Odometry()
    odom.header = pose.header
    odom.child_frame_id = child
    odom.pose.pose = pose.pose
    odom.pose.covariance = [float(i) for i in range(36)]
    odom.twist.twist.linear.x = 0.5
    clock = Clock()
    clock.clock.sec, clock.clock.nanosec = 2**31 - 1, 999_999_999
    return {POSE_STAMPED: serialize_message(pose), ODOMETRY: serialize_message(odom), CLOCK: serialize_message(clock)}


def test_every_frame_id_length_and_bytes_off_the_layout_decode_as_mcap_ros2(ros_context, tmp_path):
    """rclpy's serializer against mcap_ros2's decoder: every string length (the alignment of
    what follows changes with it); bytes of another length fall back to mcap_ros2."""
    bag = tmp_path / "arc"
    record_arc(ros_context, bag, ticks=5)
    schemas = schemas_of(bag)
    ros2 = DecoderFactory()
    fast, slow = SummaryDecoders(), SummaryDecoders(fixed=False)
    for n in range(0, 13):
        for type_name, data in messages("f" * n, "c" * ((n * 5) % 11)).items():
            schema = schemas[type_name]
            want = reference(type_name, ros2.decoder_for("cdr", schema)(data))
            assert as_tuple(decode_fixed(type_name, data)) == want, (type_name, n)
            assert as_tuple(fast.decoder_for("cdr", schema)(data)) == want
            assert as_tuple(slow.decoder_for("cdr", schema)(data)) == want
            padded = data + b"\0" * 8  # not the fixed layout's length: mcap_ros2 decodes it
            assert decode_fixed(type_name, padded) is None
            assert as_tuple(fast.decoder_for("cdr", schema)(padded)) == want
    assert fast.decoder_for("cdr", schemas["std_msgs/msg/String"]) is None  # left to mcap_ros2
    assert yaw_of(0.0, 0.0, math.sin(0.5), math.cos(0.5)) == pytest.approx(1.0)
