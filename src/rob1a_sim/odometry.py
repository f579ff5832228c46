"""Dead reckoning from wheel ticks: what the robot itself believes about its pose."""

from __future__ import annotations

import math

from rob1a_interfaces.robot import WheelSpec

__all__ = ["TickOdometry"]


class TickOdometry:
    """Integrates tick deltas into a pose in the ``odom`` frame (starts at the origin, yaw 0).

    Each update uses the arc through the mid-point heading, exact for constant wheel
    speeds between two updates.
    """

    def __init__(self, wheels: WheelSpec) -> None:
        self._metres_per_tick = math.tau * wheels.radius / wheels.ticks_per_rev
        self._track = wheels.track
        self.x = 0.0
        self.y = 0.0
        self.yaw = 0.0
        self.linear = 0.0
        self.angular = 0.0
        self._last: tuple[int, int] | None = None

    def update(self, ticks: tuple[int, int], dt: float) -> None:
        """Advance with the cumulative ticks after ``dt`` seconds."""
        if self._last is None:
            self._last = ticks
            return
        dl = (ticks[0] - self._last[0]) * self._metres_per_tick
        dr = (ticks[1] - self._last[1]) * self._metres_per_tick
        self._last = ticks
        distance = (dl + dr) / 2.0
        turn = (dr - dl) / self._track
        mid = self.yaw + turn / 2.0
        self.x += distance * math.cos(mid)
        self.y += distance * math.sin(mid)
        self.yaw = math.remainder(self.yaw + turn, math.tau)
        if dt > 0:
            self.linear = distance / dt
            self.angular = turn / dt
