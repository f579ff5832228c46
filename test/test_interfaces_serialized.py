"""Serialized per-tick messages: every byte checked against rclpy's own serializer."""

from __future__ import annotations

import math

import pytest
from geometry_msgs.msg import Twist
from nav_msgs.msg import Odometry
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import Imu, JointState, Range
from std_msgs.msg import Header

from rob1a_interfaces.ros.serialized import (
    LearnedLayout,
    MessageLayout,
    MessageTemplate,
    decode_header,
    encode_header,
    header_stamp_ns,
)


@pytest.mark.parametrize("frame_id", ["", "a", "ab", "abc", "abcd", "12 /sonar/front /heading /wheel_ticks"])
def test_header_bytes_are_rclpys(frame_id):
    stamp_ns = 78_650_000_000 + len(frame_id)
    msg = Header(frame_id=frame_id)
    msg.stamp.sec, msg.stamp.nanosec = divmod(stamp_ns, 10**9)
    assert encode_header(stamp_ns, frame_id) == serialize_message(msg)
    assert decode_header(serialize_message(msg)) == (stamp_ns, frame_id)


def test_odometry_template_writes_what_rclpy_reads():
    odom = Odometry()
    odom.header.frame_id, odom.child_frame_id = "odom", "base_link"
    odom.pose.covariance[0] = 1e-4
    fields = ["header.stamp.sec", "header.stamp.nanosec", "pose.pose.position.x", "pose.pose.position.y",
              "pose.pose.orientation.z", "pose.pose.orientation.w", "twist.twist.linear.x", "twist.twist.angular.z"]
    template = MessageTemplate(odom, fields)
    values = (12, 345_000_000, 1.25, -0.5, math.sin(0.3), math.cos(0.3), 0.15, -0.4)
    data = template.encode(values)
    back = deserialize_message(data, Odometry)
    assert (back.header.stamp.sec, back.header.stamp.nanosec) == (12, 345_000_000)
    assert (back.pose.pose.position.x, back.pose.pose.position.y) == (1.25, -0.5)
    assert (back.pose.pose.orientation.z, back.pose.pose.orientation.w) == (math.sin(0.3), math.cos(0.3))
    assert (back.twist.twist.linear.x, back.twist.twist.angular.z) == (0.15, -0.4)
    assert (back.header.frame_id, back.child_frame_id, back.pose.covariance[0]) == ("odom", "base_link", 1e-4)
    assert template.decode(data) == values
    # The same values set on a typed message serialize to the same bytes.
    odom.header.stamp.sec, odom.header.stamp.nanosec = 12, 345_000_000
    odom.pose.pose.position.x, odom.pose.pose.position.y = 1.25, -0.5
    odom.pose.pose.orientation.z, odom.pose.pose.orientation.w = math.sin(0.3), math.cos(0.3)
    odom.twist.twist.linear.x, odom.twist.twist.angular.z = 0.15, -0.4
    assert data == serialize_message(odom)


def test_sequences_and_arrays_by_index():
    ticks = JointState(name=["left_wheel", "right_wheel"], position=[0.0, 0.0], velocity=[0.0, 0.0])
    template = MessageTemplate(ticks, ["position[0]", "position[1]", "velocity[0]", "velocity[1]"])
    back = deserialize_message(template.encode((-3.0, 200.0, 0.5, 0.25)), JointState)
    assert list(back.position) == [-3.0, 200.0] and list(back.velocity) == [0.5, 0.25]
    assert list(back.name) == ["left_wheel", "right_wheel"]
    imu = Imu()
    cov = MessageTemplate(imu, ["orientation_covariance[0]", "orientation_covariance[8]"])
    back = deserialize_message(cov.encode((-1.0, 0.003)), Imu)
    assert back.orientation_covariance[0] == -1.0 and back.orientation_covariance[8] == 0.003


@pytest.mark.parametrize("frame_id", ["", "s", "sonar_front", "sonar_left", "a_much_longer_frame_name_x"])
def test_range_layout_reads_and_rewrites_any_frame_id(frame_id):
    msg = Range(radiation_type=Range.ULTRASOUND, field_of_view=0.3, min_range=0.02, max_range=1.5, range=0.75)
    msg.header.frame_id = frame_id
    msg.header.stamp.sec, msg.header.stamp.nanosec = 3, 100_000_000
    data = serialize_message(msg)
    layout = MessageLayout(Range, ["range"])
    template = layout.template_for(data)
    assert layout.decode(data) == (pytest.approx(0.75),)
    assert header_stamp_ns(data) == 3_100_000_000
    back = deserialize_message(template.patch(data, (math.inf,)), Range)
    assert back.range == math.inf and back.header.frame_id == frame_id and back.max_range == pytest.approx(1.5)


def test_imu_layout_patches_the_orientation_only():
    imu = Imu()
    imu.header.frame_id = "base_link"
    imu.orientation.z, imu.orientation.w = 0.6, 0.8
    imu.orientation_covariance[8] = 0.01
    imu.angular_velocity_covariance[0] = -1.0
    data = serialize_message(imu)
    layout = MessageLayout(Imu, ["orientation.x", "orientation.y", "orientation.z", "orientation.w"])
    assert layout.decode(data) == (0.0, 0.0, 0.6, 0.8)
    back = deserialize_message(layout.template_for(data).patch(data, (0.0, 0.0, 0.0, 1.0)), Imu)
    assert (back.orientation.z, back.orientation.w) == (0.0, 1.0)
    assert back.orientation_covariance[8] == 0.01 and back.angular_velocity_covariance[0] == -1.0


def test_the_leading_stamp_in_either_byte_order():
    from rosgraph_msgs.msg import Clock

    clock = Clock()
    clock.clock.sec, clock.clock.nanosec = 7, 250_000_000
    little = serialize_message(clock)
    assert header_stamp_ns(little) == 7_250_000_000
    big = b"\x00\x00\x00\x00" + (7).to_bytes(4, "big") + (250_000_000).to_bytes(4, "big")  # CDR_BE
    assert header_stamp_ns(big) == 7_250_000_000


def test_twist_without_header():
    template = MessageTemplate(Twist(), ["linear.x", "angular.z"])
    msg = Twist()
    msg.linear.x, msg.angular.z = 0.2, float("nan")
    vx, wz = template.decode(serialize_message(msg))
    assert vx == 0.2 and math.isnan(wz)


def test_fields_that_are_not_numbers_are_refused():
    with pytest.raises(TypeError, match=r"Range.header.frame_id: type string is not a plain number"):
        MessageTemplate(Range(), ["header.frame_id"])
    with pytest.raises(TypeError, match=r"Imu.orientation_covariance: give an index for an array"):
        MessageTemplate(Imu(), ["orientation_covariance"])
    with pytest.raises(TypeError, match="Twist has no header"):
        MessageLayout(Twist, ["linear.x"])


def test_a_message_of_another_layout_is_refused():
    layout = MessageLayout(Range, ["range"])
    data = serialize_message(Imu())  # a header with an empty frame_id, then something else
    with pytest.raises(ValueError, match="a Range of .* bytes does not have the layout"):
        layout.decode(data)


def _joint_state(names, positions, velocities=(), frame_id="base_link", stamp_ns=0):
    msg = JointState()
    msg.header.frame_id = frame_id
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp_ns, 10**9)
    msg.name = list(names)
    msg.position = [float(p) for p in positions]
    msg.velocity = [float(v) for v in velocities]
    return serialize_message(msg)


def _by_name(msg):
    names = list(msg.name)
    if "right" not in names:
        return f"no right among {names}"
    return [f"position[{names.index('right')}]"]


def _numbers(msg):
    return [f"{a}[{i}]" for a in ("position", "velocity", "effort") for i in range(len(getattr(msg, a)))]


def test_learned_layout_reads_joint_positions_by_name_from_the_bytes():
    layout = LearnedLayout(JointState, _by_name, varying=_numbers)
    first = _joint_state(["left", "right"], [10, -20], [0.5, 0.25], stamp_ns=50_000_000)
    assert layout.decode(first) == (-20.0,)
    # Same names, new numbers and stamp: read from the learnt layout, no new one learnt.
    for k in range(1, 40):
        data = _joint_state(["left", "right"], [10 + k, -20 - 3 * k], [k / 7, -k / 3], stamp_ns=k * 50_000_000)
        assert layout.decode(data) == (-20.0 - 3 * k,)
    assert layout.learnt == 1


@pytest.mark.parametrize("names, positions, expected", [
    (["right", "left"], [7, 8], (7.0,)),          # other order: same length, other bytes
    (["left", "middle", "right"], [1, 2, 3], (3.0,)),
    (["lefty", "right"], [4, 5], (5.0,)),         # a longer name shifts everything after it
])
def test_learned_layout_tells_other_layouts_apart(names, positions, expected):
    layout = LearnedLayout(JointState, _by_name, varying=_numbers)
    assert layout.decode(_joint_state(["left", "right"], [1, 2])) == (2.0,)
    assert layout.decode(_joint_state(names, positions)) == expected
    assert layout.decode(_joint_state(["left", "right"], [1, 9])) == (9.0,)


def test_learned_layout_gives_the_reason_for_a_message_without_the_fields():
    layout = LearnedLayout(JointState, _by_name, varying=_numbers)
    assert layout.decode(_joint_state(["left", "middle"], [1, 2])) == "no right among ['left', 'middle']"
    # Remembered as that layout: the same answer without deserializing again.
    assert layout.decode(_joint_state(["left", "middle"], [5, 6], stamp_ns=10**9)) == "no right among ['left', 'middle']"
    assert layout.learnt == 1


def test_learned_layout_keeps_a_bounded_number_of_layouts():
    layout = LearnedLayout(JointState, _by_name, varying=_numbers, max_layouts=3)
    for n in range(10):
        names = ["x" * (n + 1), "right"]
        assert layout.decode(_joint_state(names, [0, n])) == (float(n),)
    assert layout.learnt == 3


def test_learned_layout_refuses_bytes_that_are_not_the_type():
    layout = LearnedLayout(JointState, _by_name, varying=_numbers)
    answer = layout.decode(b"\x00\x01\x00\x00\x05")
    assert isinstance(answer, str) and "not a JointState" in answer and layout.learnt == 0
