"""Angle helpers: wrapping, and the compass <-> ROS yaw conversion.

The compass reads degrees in [0, 360) with 0 = North and angles growing clockwise
(90 = East). ROS (REP 103) uses yaw in radians with 0 = East (x axis) and angles growing
counter-clockwise. Hence ``yaw = radians(90 - compass)`` and
``compass = (90 - degrees(yaw)) mod 360``. The functions are those of
:mod:`rob1a_interfaces.heading`, the stack's one conversion.
"""

from __future__ import annotations

from rob1a_interfaces import heading as _heading

__all__ = [
    "wrap_degrees",
    "wrap_degrees_signed",
    "compass_from_yaw",
    "yaw_from_compass",
    "yaw_from_quaternion",
    "quaternion_from_yaw",
]


# One conversion for the whole stack (rob1a_interfaces.heading), under this package's names.
wrap_degrees = _heading.wrap_degrees
wrap_degrees_signed = _heading.wrap_degrees_signed
compass_from_yaw = _heading.yaw_to_compass
yaw_from_compass = _heading.compass_to_yaw
yaw_from_quaternion = _heading.quaternion_to_yaw
quaternion_from_yaw = _heading.yaw_to_quaternion
