"""The control node's inputs: what it reads of sonar, compass, wheel ticks and ground truth.

rclpy's field-by-field conversion of a received message costs more than its delivery
(see :mod:`rob1a_interfaces.ros.serialized`), so the control node reads the few numbers
it needs of the fixed-layout messages (Range, Imu, PoseStamped) straight from the CDR
bytes. ``wheel_ticks`` (``sensor_msgs/JointState``, a variable layout: joint names) is a
typed message: reading it from learnt byte layouts measured 2-4 % of a whole-stack tick,
below the 10 % a speed layer must buy (issue 11).
"""

from __future__ import annotations

import math

from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import PoseStamped
from sensor_msgs.msg import Imu, JointState, Range

from rob1a_control.angles import compass_from_quaternion
from rob1a_control.observation import Observation
from rob1a_interfaces.heading import quaternion_to_yaw
from rob1a_interfaces.ros.node_log import NodeLog
from rob1a_interfaces.ros.serialized import MessageLayout, header_stamp_ns

NS_PER_S = 1_000_000_000

__all__ = ["ControlInputs", "InputDecoders", "typed_wheel_positions", "wheel_position_fields"]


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


class InputDecoders:
    """Decoders of the three input kinds (one instance per node)."""

    def __init__(self) -> None:
        self.range = MessageLayout(Range, ["range"])
        self.orientation = MessageLayout(Imu, ["orientation.x", "orientation.y", "orientation.z", "orientation.w"])
        self.pose = MessageLayout(PoseStamped, ["pose.position.x", "pose.position.y", "pose.orientation.x",
                                                "pose.orientation.y", "pose.orientation.z", "pose.orientation.w"])


def typed_wheel_positions(msg: JointState) -> tuple[float, float] | str:
    """The left and right wheel ticks of a ``JointState``, or the reason there are none."""
    fields = wheel_position_fields(msg)
    if isinstance(fields, str):
        return fields
    left, right = (int(f[len("position["):-1]) for f in fields)
    return float(msg.position[left]), float(msg.position[right])


class ControlInputs:
    """The latest of each control input, read from the bytes (or the typed message) as they
    come; only a newer stamp replaces a value. :meth:`observation` is what a task sees."""

    def __init__(self, log: NodeLog) -> None:
        self._log = log
        self._decode = InputDecoders()
        self._stamps: dict[str, int] = {}
        self.sonars: dict[str, float] = {}
        self.heading: float | None = None
        self.ticks: tuple[int, int] | None = None
        self.pose: tuple[float, float, float] | None = None
        self.collisions: int | None = None

    def observation(self, time_s: float) -> Observation | None:
        """The latest data as an Observation, or None before the first wheel ticks."""
        if self.ticks is None:
            return None
        return Observation(time_s, dict(self.sonars), self.heading, self.ticks[0], self.ticks[1], self.pose,
                           self.collisions)

    def _newest(self, key: str, stamp: int) -> bool:
        if stamp < self._stamps.get(key, -1):
            return False
        self._stamps[key] = stamp
        return True

    def on_sonar(self, name: str, data: bytes) -> None:
        if self._newest(name, header_stamp_ns(data)):
            self.sonars[name] = self._decode.range.decode(data)[0]

    def on_heading(self, data: bytes) -> None:
        if self._newest("/heading", header_stamp_ns(data)):
            self.heading = compass_from_quaternion(*self._decode.orientation.decode(data))

    def on_pose(self, data: bytes) -> None:
        x, y, qx, qy, qz, qw = self._decode.pose.decode(data)
        self.pose = (x, y, quaternion_to_yaw(qx, qy, qz, qw))

    def on_status(self, msg: DiagnosticStatus) -> None:
        counts = [kv.value for kv in msg.values if kv.key == "collisions"]
        self.collisions = int(counts[0]) if counts and counts[0].isdigit() else self.collisions

    def on_ticks(self, msg: JointState) -> bool:
        """``wheel_ticks``: the wheels found by joint name; False (not an input) without them."""
        stamp_msg = msg.header.stamp
        positions = typed_wheel_positions(msg)
        stamp = stamp_msg.sec * NS_PER_S + stamp_msg.nanosec
        if isinstance(positions, str):
            self._log.warning(f"ignored wheel_ticks: {positions}", every=5.0, key="wheel_ticks")
            return False
        left, right = positions
        if math.isfinite(left) and math.isfinite(right) and self._newest("/wheel_ticks", stamp):
            self.ticks = (round(left), round(right))
        return True
