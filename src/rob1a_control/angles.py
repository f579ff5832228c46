"""Compass angle arithmetic (degrees, 0 = North, clockwise) and the compass <-> ROS yaw conversion."""

from __future__ import annotations

import math
from typing import Iterable

from rob1a_interfaces import heading as _heading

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


# The wrap and the compass <-> yaw conversion are the stack's one implementation
# (rob1a_interfaces.heading), under this package's names.
wrap_360 = _heading.wrap_degrees
wrap_180 = _heading.wrap_degrees_signed
compass_from_yaw = _heading.yaw_to_compass
yaw_from_compass = _heading.compass_to_yaw
yaw_from_quaternion = _heading.quaternion_to_yaw
compass_from_quaternion = _heading.quaternion_to_compass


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
