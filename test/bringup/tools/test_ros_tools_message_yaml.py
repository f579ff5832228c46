"""Messages to YAML (as ``ros2 topic echo`` prints them) and YAML to messages (as ``ros2 topic
pub`` reads them), on real message types, both ways; refused input is one located line."""

from __future__ import annotations

import math

import numpy
import pytest
from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
from geometry_msgs.msg import Twist
from sensor_msgs.msg import Imu, JointState, Range
from shape_msgs.msg import SolidPrimitive
from std_msgs.msg import Header
from type_description_interfaces.msg import FieldType

from rob1a_bringup.tools.message_yaml import (
    MessageYamlError, field_value, message_from_yaml, message_to_yaml, message_type, message_type_name,
    value_to_yaml,
)


def sonar_reading() -> Range:
    msg = Range()
    msg.header.stamp.sec, msg.header.stamp.nanosec = 12, 500_000_000
    msg.header.frame_id = "sonar_front"
    msg.radiation_type = Range.ULTRASOUND
    msg.field_of_view = 0.25
    msg.min_range, msg.max_range = 0.0, 1.5
    msg.range = math.inf
    msg.variance = 0.0
    return msg


def test_twist_from_the_readme_yaml_and_back():
    msg = message_from_yaml(message_type("geometry_msgs/msg/Twist"), "{linear: {x: 0.1}}")
    assert isinstance(msg, Twist) and msg.linear.x == 0.1 and msg.angular.z == 0.0
    assert message_to_yaml(msg) == ("linear:\n  x: 0.1\n  y: 0.0\n  z: 0.0\n"
                                    "angular:\n  x: 0.0\n  y: 0.0\n  z: 0.0\n")
    assert message_from_yaml(Twist, message_to_yaml(msg)) == msg


def test_range_prints_like_ros2_topic_echo():
    assert message_to_yaml(sonar_reading()) == (
        "header:\n  stamp:\n    sec: 12\n    nanosec: 500000000\n  frame_id: sonar_front\n"
        "radiation_type: 0\nfield_of_view: 0.25\nmin_range: 0.0\nmax_range: 1.5\nrange: .inf\nvariance: 0.0\n")
    assert message_from_yaml(Range, message_to_yaml(sonar_reading())) == sonar_reading()


def test_imu_fixed_arrays_are_numpy_and_print_as_block_lists():
    imu = Imu()
    imu.orientation.z, imu.orientation.w = math.sin(0.25), math.cos(0.25)
    imu.orientation_covariance = [1e-9, 0.0, 0.0, 0.0, 1e-9, 0.0, 0.0, 0.0, 0.0012]
    imu.angular_velocity_covariance[0] = -1.0
    assert isinstance(imu.orientation_covariance, numpy.ndarray)
    text = message_to_yaml(imu)
    assert "orientation_covariance:\n- 1.0e-09\n- 0.0\n" in text and "- 0.0012\n" in text
    assert "angular_velocity_covariance:\n- -1.0\n" in text
    back = message_from_yaml(Imu, text)
    assert back == imu


def test_joint_state_sequences_both_ways_and_long_ones_cut_like_ros2():
    msg = message_from_yaml(JointState, "{name: [left_wheel, right_wheel], position: [12, -3.5]}")
    assert list(msg.name) == ["left_wheel", "right_wheel"] and list(msg.position) == [12.0, -3.5]
    assert "name:\n- left_wheel\n- right_wheel\nposition:\n- 12.0\n- -3.5\nvelocity: []\neffort: []\n" \
        in message_to_yaml(msg)
    msg.effort = [float(i) for i in range(200)]
    text = message_to_yaml(msg)
    assert "- 127.0\n- '...'\n" in text and "- 128.0\n" not in text
    assert "- 199.0\n" in message_to_yaml(msg, truncate_length=None)


def test_diagnostic_status_byte_level_and_a_sequence_of_messages():
    msg = message_from_yaml(DiagnosticStatus, "{level: 1, name: rob1a_marks, values: [{key: total, value: '5.0000'}]}")
    assert msg.level == b"\x01" and msg.values == [KeyValue(key="total", value="5.0000")]
    text = message_to_yaml(msg)
    assert text.startswith('level: "\\x01"\nname: rob1a_marks\n')
    assert "values:\n- key: total\n  value: '5.0000'\n" in text
    assert message_from_yaml(DiagnosticStatus, text) == msg


def test_header_nested_time_and_field_paths():
    msg = message_from_yaml(Header, "stamp: {sec: 3, nanosec: 50000000}\nframe_id: map")
    assert (msg.stamp.sec, msg.stamp.nanosec, msg.frame_id) == (3, 50_000_000, "map")
    assert field_value(msg, "stamp.nanosec") == 50_000_000
    assert value_to_yaml(field_value(msg, "frame_id")) == "map\n"
    assert value_to_yaml(field_value(sonar_reading(), "range")) == ".inf\n"
    joints = message_from_yaml(JointState, "{position: [1.5, 2.5]}")
    assert field_value(joints, "position[1]") == 2.5 and field_value(joints, "position.0") == 1.5
    assert message_from_yaml(Header, "") == Header() and message_from_yaml(Header, "{}") == Header()


def test_type_names_both_spellings():
    assert message_type("sensor_msgs/msg/Range") is Range and message_type("sensor_msgs/Range") is Range
    assert message_type_name(Range) == "sensor_msgs/msg/Range" and message_type_name(Twist()) == "geometry_msgs/msg/Twist"


@pytest.mark.parametrize("cls, text, message", [
    (Twist, "{linar: {x: 0.1}}", "geometry_msgs/msg/Twist has no field 'linar' (fields: linear, angular)"),
    (Twist, "{linear: {q: 1}}", "field 'linear' (geometry_msgs/msg/Vector3) has no field 'q' (fields: x, y, z)"),
    (Twist, "{linear: {x: fast}}", "field 'linear.x' (float64) needs a number, got 'fast'"),
    (Twist, "{linear: {x: true}}", "field 'linear.x' (float64) needs a number, got True"),
    (Twist, "{linear: {x: 0.1}", "malformed YAML at line 1, column 18: expected ',' or '}', but got '<stream end>'"),
    (Twist, "[1, 2]", "geometry_msgs/msg/Twist needs a mapping of its fields, got [1, 2]"),
    (Range, "{radiation_type: 300}", "field 'radiation_type' (uint8) needs an integer in [0, 255], got 300"),
    (Range, "{range: 1e39}", "field 'range' (float32) is out of range, got 1e+39"),
    (Header, "{frame_id: 3}", "field 'frame_id' (string) needs a string, got 3 (quote it)"),
    (Header, "{stamp: {nanosec: -1}}", "field 'stamp.nanosec' (uint32) needs an integer in [0, 4294967295], got -1"),
    (Imu, "{orientation_covariance: [1, 2]}", "field 'orientation_covariance' (float64[9]) needs exactly 9 items, got 2"),
    (JointState, "{position: 1.0}", "field 'position' (sequence<float64>) needs a list, got 1.0"),
    (JointState, "{name: [a, 2]}", "field 'name[1]' (string) needs a string, got 2 (quote it)"),
    (SolidPrimitive, "{dimensions: [1, 2, 3, 4]}",
     "field 'dimensions' (sequence<float64, 3>) takes at most 3 items, got 4"),
    (FieldType, "{nested_type_name: " + "x" * 300 + "}",
     "field 'nested_type_name' (string<255>) takes at most 255 characters, got 300"),
    (DiagnosticStatus, "{level: 256}", "field 'level' (byte) needs an integer in [0, 255] or one character, got 256"),
])
def test_refused_yaml_is_one_line_naming_the_field(cls, text, message):
    with pytest.raises(MessageYamlError) as info:
        message_from_yaml(cls, text)
    assert str(info.value) == message


@pytest.mark.parametrize("name, message", [
    ("geometry_msgs/msg/Twst", "unknown message type 'geometry_msgs/msg/Twst' (no Twst in the installed "
     "geometry_msgs package)"),
    ("turtlesim/msg/Pose", "unknown message type 'turtlesim/msg/Pose' (no message package 'turtlesim' installed)"),
    ("Twist", "message type 'Twist': expected package/msg/Name, e.g. geometry_msgs/msg/Twist"),
])
def test_unknown_types_are_refused_in_one_line(name, message):
    with pytest.raises(MessageYamlError, match=f"^{message.replace('(', '[(]').replace(')', '[)]')}$"):
        message_type(name)


def test_bad_field_paths_name_what_is_there():
    with pytest.raises(MessageYamlError, match=r"^--field 'header.frame': header has no field 'frame' "
                       r"\(fields: stamp, frame_id\)$"):
        field_value(sonar_reading(), "header.frame")
    with pytest.raises(MessageYamlError, match=r"index 5 out of range \(position has 2 items\)"):
        field_value(message_from_yaml(JointState, "{position: [1, 2]}"), "position[5]")


def test_numpy_arrays_set_into_sequence_fields_print_as_plain_numbers():
    msg = JointState()
    msg.position = numpy.array([1.5, -2.0])
    msg.velocity = [numpy.float64(0.25)]
    assert "position:\n- 1.5\n- -2.0\nvelocity:\n- 0.25\n" in message_to_yaml(msg)
