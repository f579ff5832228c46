"""Angle helpers: wrapping, and the compass <-> ROS yaw conversion.

The compass reads degrees in [0, 360) with 0 = North and angles growing clockwise
(90 = East). ROS (REP 103) uses yaw in radians with 0 = East (x axis) and angles growing
counter-clockwise. Hence ``yaw = radians(90 - compass)`` and
``compass = (90 - degrees(yaw)) mod 360``.
"""

from __future__ import annotations

import math

__all__ = [
    "wrap_degrees",
    "wrap_degrees_signed",
    "compass_from_yaw",
    "yaw_from_compass",
    "yaw_from_quaternion",
    "quaternion_from_yaw",
]


def wrap_degrees(angle: float) -> float:
    """``angle`` in degrees wrapped to [0, 360)."""
    wrapped = math.fmod(angle, 360.0)
    if wrapped < 0.0:
        wrapped += 360.0
    if wrapped >= 360.0:  # -1e-17 + 360 rounds to 360
        wrapped = 0.0
    return wrapped + 0.0  # no -0.0


def wrap_degrees_signed(angle: float) -> float:
    """``angle`` in degrees wrapped to [-180, 180)."""
    return wrap_degrees(angle + 180.0) - 180.0


def compass_from_yaw(yaw: float) -> float:
    """Compass heading (degrees, 0 = North, clockwise) of a ROS yaw (radians, 0 = East, CCW)."""
    return wrap_degrees(90.0 - math.degrees(yaw))


def yaw_from_compass(compass_deg: float) -> float:
    """ROS yaw (radians in [-pi, pi)) of a compass heading in degrees."""
    return math.radians(wrap_degrees_signed(90.0 - compass_deg))


def yaw_from_quaternion(x: float, y: float, z: float, w: float) -> float:
    """Yaw (rotation about z, radians) of a unit quaternion."""
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def quaternion_from_yaw(yaw: float) -> tuple[float, float, float, float]:
    """Unit quaternion ``(x, y, z, w)`` of a pure rotation by ``yaw`` radians about z."""
    return (0.0, 0.0, math.sin(yaw / 2.0), math.cos(yaw / 2.0))
