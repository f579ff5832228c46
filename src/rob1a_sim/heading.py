"""Compass heading <-> ROS yaw, the one place where the two conventions meet.

Compass (the lab's ``get_heading()``): degrees in [0, 360), 0 = North, 90 = East, clockwise.
ROS (REP 103): yaw in radians, 0 = East (+x), counter-clockwise, here wrapped to (-pi, pi].
The world frame is ENU: +x East, +y North.
"""

from __future__ import annotations

import math

__all__ = ["compass_to_yaw", "wrap_degrees", "wrap_pi", "yaw_to_compass", "yaw_to_quaternion", "quaternion_to_yaw"]


def wrap_degrees(deg: float) -> float:
    """Wrap to [0, 360)."""
    value = math.fmod(deg, 360.0)
    if value < 0.0:
        value += 360.0
    return 0.0 if value == 360.0 else value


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
