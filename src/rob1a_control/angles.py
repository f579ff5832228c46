"""Compass angle arithmetic (degrees, 0 = North, clockwise) and the compass <-> ROS yaw conversion."""

from __future__ import annotations

import math
from typing import Iterable

__all__ = [
    "circular_mean_deg",
    "compass_from_quaternion",
    "compass_from_yaw",
    "heading_error_deg",
    "wrap_180",
    "wrap_360",
    "yaw_from_compass",
    "yaw_from_quaternion",
]


def wrap_360(angle_deg: float) -> float:
    """Angle in [0, 360)."""
    value = angle_deg % 360.0
    return 0.0 if value >= 360.0 else value


def wrap_180(angle_deg: float) -> float:
    """Angle in [-180, 180)."""
    return (angle_deg + 180.0) % 360.0 - 180.0


def heading_error_deg(target_deg: float, current_deg: float) -> float:
    """Shortest signed turn from ``current`` to ``target``, degrees, positive = clockwise (right)."""
    return wrap_180(target_deg - current_deg)


def circular_mean_deg(angles_deg: Iterable[float]) -> float:
    """Mean direction of angles in degrees (handles the 359 -> 0 wrap), in [0, 360)."""
    s = c = 0.0
    count = 0
    for a in angles_deg:
        r = math.radians(a)
        s += math.sin(r)
        c += math.cos(r)
        count += 1
    if count == 0:
        raise ValueError("circular mean of no angles")
    return wrap_360(math.degrees(math.atan2(s, c)))


def compass_from_yaw(yaw_rad: float) -> float:
    """ROS yaw (0 = East, counter-clockwise, radians) -> compass degrees (0 = North, clockwise)."""
    return wrap_360(90.0 - math.degrees(yaw_rad))


def yaw_from_compass(compass_deg: float) -> float:
    """Compass degrees (0 = North, clockwise) -> ROS yaw in radians, in [-pi, pi)."""
    return math.radians(wrap_180(90.0 - compass_deg))


def yaw_from_quaternion(x: float, y: float, z: float, w: float) -> float:
    """Yaw (rotation about z, radians, counter-clockwise) of a quaternion."""
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def compass_from_quaternion(x: float, y: float, z: float, w: float) -> float:
    """Compass heading (degrees, 0 = North, clockwise) of an ENU orientation quaternion,
    e.g. the ``orientation`` of the ``heading`` ``sensor_msgs/Imu``."""
    return compass_from_yaw(yaw_from_quaternion(x, y, z, w))
