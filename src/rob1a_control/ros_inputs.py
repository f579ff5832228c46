"""The control node's inputs as serialized bytes: what it reads of sonar, compass and wheel ticks.

rclpy's field-by-field conversion of a received message costs more than its delivery
(see :mod:`rob1a_interfaces.ros.serialized`), so the control node reads the few numbers
it needs straight from the CDR bytes. ``wheel_ticks`` (``sensor_msgs/JointState``) has a
variable layout (joint names): its layout is learnt from the first message and every
later one is checked against it.
"""

from __future__ import annotations

from sensor_msgs.msg import Imu, JointState, Range

from rob1a_interfaces.ros.serialized import LearnedLayout, MessageLayout

__all__ = ["InputDecoders", "joint_state_numbers", "typed_wheel_positions", "wheel_position_fields"]


def wheel_position_fields(msg: JointState) -> list[str] | str:
    """The fields of ``wheel_ticks`` holding the left and right wheel's ticks: by joint name,
    or the first two positions of a message without names; else the reason there are none."""
    names = list(msg.name)
    if not names:
        if len(msg.position) < 2:
            return f"no names and {len(msg.position)} position(s); need left and right"
        return ["position[0]", "position[1]"]
    try:
        indices = [names.index("left_wheel"), names.index("right_wheel")]
    except ValueError:
        return f"no left_wheel/right_wheel among names {names}"
    if max(indices) >= len(msg.position):
        return f"{len(msg.position)} position(s) for names {names}"
    return [f"position[{i}]" for i in indices]


def joint_state_numbers(msg: JointState) -> list[str]:
    """Every number of a JointState that may change from one message to the next."""
    return [f"{array}[{i}]" for array in ("position", "velocity", "effort") for i in range(len(getattr(msg, array)))]


class InputDecoders:
    """Decoders of the three input kinds (one instance per node)."""

    def __init__(self) -> None:
        self.range = MessageLayout(Range, ["range"])
        self.orientation = MessageLayout(Imu, ["orientation.x", "orientation.y", "orientation.z", "orientation.w"])
        self.wheels = LearnedLayout(JointState, wheel_position_fields, varying=joint_state_numbers)


def typed_wheel_positions(msg: JointState) -> tuple[float, float] | str:
    """The left and right wheel ticks of a typed ``JointState`` (the public-API path of the
    speed layer "learned_ticks"), or the reason there are none."""
    fields = wheel_position_fields(msg)
    if isinstance(fields, str):
        return fields
    left, right = (int(f[len("position["):-1]) for f in fields)
    return float(msg.position[left]), float(msg.position[right])
