"""What a task sees each control tick (:class:`Observation`) and what it commands (:class:`WheelCommand`)."""

from __future__ import annotations

import math
from typing import Iterable, Mapping, NamedTuple

from rob1a_control.kinematics import cap_pair

__all__ = ["STOP", "Observation", "WheelCommand", "nearest_range"]


class Observation(NamedTuple):
    """Sensor data of one control tick.

    Sonar ranges follow REP 117: ``math.inf`` = no detection (nothing within the maximum
    range), ``-math.inf`` = something closer than the minimum range. A sonar that has not
    reported yet is absent from ``sonars``.
    """

    time: float                    # sim seconds
    sonars: Mapping[str, float]    # metres (filtered)
    heading: float | None          # compass degrees 0..360, 0 = North, 90 = East (clockwise); None if no compass
    ticks_left: int                # cumulative wheel ticks (count down backwards)
    ticks_right: int
    pose: tuple[float, float, float] | None = None   # ground truth (x, y, yaw), when a task needs it
    collisions: int | None = None                    # ground truth: the sim's wall contacts so far, with pose


class WheelCommand(NamedTuple):
    """Wheel speeds in % of full speed (-100..100), like Rob1A's ``set_speed(left, right)``."""

    left: float = 0.0
    right: float = 0.0

    @classmethod
    def capped(cls, left: float, right: float) -> "WheelCommand":
        """A command limited to +-100 %, keeping the left/right ratio (same curvature)."""
        capped_left, capped_right = cap_pair(left, right, 100.0)
        return cls(capped_left, capped_right)

    @property
    def is_stop(self) -> bool:
        return self.left == 0.0 and self.right == 0.0


STOP = WheelCommand(0.0, 0.0)
"""Both wheels at zero."""


def nearest_range(sonars: Mapping[str, float], names: Iterable[str]) -> float | None:
    """Smallest range among ``names`` (``-inf`` counts as nearest); None if none has reported.

    NaN readings are ignored.
    """
    best: float | None = None
    for name in names:
        value = sonars.get(name)
        if value is None or math.isnan(value):
            continue
        if best is None or value < best:
            best = value
    return best
