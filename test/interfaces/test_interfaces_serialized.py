"""Serialized per-tick messages: every byte checked against rclpy's own serializer."""

from __future__ import annotations

import math
import struct

import pytest
from geometry_msgs.msg import Twist
from nav_msgs.msg import Odometry
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import Imu, JointState, Range
from std_msgs.msg import Header

from rob1a_interfaces.ros.serialized import (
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


@pytest.mark.parametrize("frame_id", ["", "abc", "sonar_s15"])
def test_patched_bytes_are_rclpys_serialization_of_the_changed_message(frame_id):
    """A patch (one field, one run of fields, fields apart) gives the message with those
    fields changed as rclpy reads it, and leaves every other byte (padding included) alone."""
    rng = Range(radiation_type=Range.ULTRASOUND, field_of_view=0.26, min_range=0.02, max_range=1.0, range=0.5)
    rng.header.frame_id = frame_id
    rng.header.stamp.sec, rng.header.stamp.nanosec = 12, 345
    imu = Imu()
    imu.header.frame_id = frame_id
    imu.orientation.w = 1.0
    imu.orientation_covariance[8] = 0.02
    odom = Odometry()
    odom.header.frame_id = frame_id
    cases = [
        (rng, ["range"], [("range", 0.25)]),
        (imu, ["orientation.x", "orientation.y", "orientation.z", "orientation.w"],
         [("orientation.z", 0.6), ("orientation.w", 0.8)]),
        (odom, ["header.stamp.sec", "pose.pose.position.x", "twist.twist.angular.z"],
         [("header.stamp.sec", 7), ("pose.pose.position.x", -2.5), ("twist.twist.angular.z", 0.125)]),
    ]
    for msg, fields, changes in cases:
        data = serialize_message(msg)
        template = MessageLayout(type(msg), fields).template_for(data)
        for path, value in changes:
            *parents, last = path.split(".")
            obj = msg
            for name in parents:
                obj = getattr(obj, name)
            setattr(obj, last, value)
        values = []
        for path in fields:
            obj = msg
            for name in path.split("."):
                obj = getattr(obj, name)
            values.append(obj)
        patched = template.patch(data, values)
        assert deserialize_message(patched, type(msg)) == deserialize_message(serialize_message(msg), type(msg))
        written = {offset + k for offset, fmt in zip(template.offsets, _formats(msg, fields))
                   for k in range(struct.calcsize("<" + fmt))}
        assert len(patched) == len(data)
        assert all(patched[k] == data[k] for k in range(len(data)) if k not in written), type(msg).__name__


def _formats(msg, fields):
    """The struct format of each field (its type as rclpy declares it)."""
    formats = {"double": "d", "float": "f", "int32": "i", "uint32": "I"}
    out = []
    for path in fields:
        *parents, last = path.split(".")
        obj = msg
        for name in parents:
            obj = getattr(obj, name)
        out.append(formats[obj.get_fields_and_field_types()[last]])
    return out
