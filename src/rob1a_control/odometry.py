"""Dead reckoning from cumulative wheel ticks, relative to where tracking started."""

from __future__ import annotations

import math

from rob1a_control.kinematics import DiffDrive

__all__ = ["OdometryTracker"]


class OdometryTracker:
    """Integrates tick deltas into a pose relative to the first update.

    The start pose is (0, 0) facing +x. ``heading_change_deg`` is positive clockwise,
    like the compass (a right turn increases it). ``path_length`` sums the absolute
    distance of the axle centre; ``displacement`` is the signed forward distance.
    """

    def __init__(self, drive: DiffDrive) -> None:
        self._drive = drive
        self._last: tuple[int, int] | None = None
        self._start: tuple[int, int] | None = None
        self.x = 0.0
        self.y = 0.0
        self._yaw = 0.0
        self.path_length = 0.0
        self.displacement = 0.0

    @property
    def started(self) -> bool:
        return self._last is not None

    def reset(self, ticks_left: int, ticks_right: int) -> None:
        """Start tracking from these tick counts."""
        self._last = self._start = (int(ticks_left), int(ticks_right))
        self.x = self.y = self._yaw = 0.0
        self.path_length = self.displacement = 0.0

    def update(self, ticks_left: int, ticks_right: int) -> None:
        """Add the motion since the previous update (the first call only sets the start)."""
        if self._last is None:
            self.reset(ticks_left, ticks_right)
            return
        dl, dr = int(ticks_left) - self._last[0], int(ticks_right) - self._last[1]
        self._last = (int(ticks_left), int(ticks_right))
        if dl == 0 and dr == 0:
            return
        distance, dyaw = self._drive.tick_motion(dl, dr)
        mid = self._yaw + dyaw / 2.0
        self.x += distance * math.cos(mid)
        self.y += distance * math.sin(mid)
        self._yaw += dyaw
        self.path_length += abs(distance)
        self.displacement += distance

    @property
    def ticks_since_start(self) -> tuple[int, int]:
        """(left, right) ticks counted since the start."""
        if self._last is None or self._start is None:
            return 0, 0
        return self._last[0] - self._start[0], self._last[1] - self._start[1]

    @property
    def heading_change_deg(self) -> float:
        """Total heading change since the start, degrees, positive clockwise (not wrapped)."""
        return -math.degrees(self._yaw)

    @property
    def distance_from_start(self) -> float:
        """Straight-line distance from the start point (m)."""
        return math.hypot(self.x, self.y)
