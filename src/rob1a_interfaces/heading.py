"""Compass heading <-> ROS yaw: the one place where the two conventions meet.

Compass (the lab's ``get_heading()``): degrees in [0, 360), 0 = North, 90 = East, clockwise.
ROS (REP 103): yaw in radians, 0 = East (+x), counter-clockwise, wrapped to (-pi, pi].
The world frame is ENU: +x East, +y North. Hence ``yaw = radians(90 - heading)``.
The simulator, the filter node and the control node all convert with these functions.
"""

from __future__ import annotations

import math

__all__ = [
    "compass_to_yaw",
    "quaternion_to_compass",
    "quaternion_to_yaw",
    "wrap_degrees",
    "wrap_degrees_signed",
    "wrap_pi",
    "yaw_to_compass",
    "yaw_to_quaternion",
]


def wrap_degrees(deg: float) -> float:
    """Wrap to [0, 360)."""
    value = math.fmod(deg, 360.0)
    if value < 0.0:
        value += 360.0
    if value >= 360.0:  # -1e-17 + 360 rounds to 360
        value = 0.0
    return value + 0.0  # no -0.0


def wrap_degrees_signed(deg: float) -> float:
    """Wrap to [-180, 180)."""
    return wrap_degrees(deg + 180.0) - 180.0


def wrap_pi(rad: float) -> float:
    """Wrap to (-pi, pi]."""
    value = math.remainder(rad, math.tau)
    return math.pi if value == -math.pi else value


def compass_to_yaw(heading_deg: float) -> float:
    """Compass degrees (0 = North, clockwise) to ROS yaw radians (0 = East, CCW)."""
    return wrap_pi(math.radians(90.0 - heading_deg))


def yaw_to_compass(yaw: float) -> float:
    """ROS yaw radians (0 = East, CCW) to compass degrees in [0, 360)."""
    return wrap_degrees(90.0 - math.degrees(yaw))


def yaw_to_quaternion(yaw: float) -> tuple[float, float, float, float]:
    """(x, y, z, w) of a rotation by ``yaw`` about +z."""
    return 0.0, 0.0, math.sin(yaw / 2.0), math.cos(yaw / 2.0)


def quaternion_to_yaw(x: float, y: float, z: float, w: float) -> float:
    """Yaw (rotation about +z) of a quaternion."""
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def quaternion_to_compass(x: float, y: float, z: float, w: float) -> float:
    """Compass heading of an ENU orientation quaternion (e.g. the ``heading`` Imu's)."""
    return yaw_to_compass(quaternion_to_yaw(x, y, z, w))
