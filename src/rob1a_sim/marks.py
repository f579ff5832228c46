"""Waypoint marks, computed in the simulator so that every controller is marked the same way.

The mark law (lab handout, figure 2.1): with ``d`` the distance from the robot's reference
point to a waypoint's centre,

    mark(d) = 1                                   if d <= green_radius
            = (red_radius - d) / (red_radius - green_radius)   in between (linear)
            = 0                                   if d >= red_radius

A ``pass`` waypoint keeps the best mark of the run (its closest approach); a ``stop``
waypoint (the finish) is marked where the robot is at the end of the run. A robot that
stands still for more than ``still_limit`` (5 s in the lab) loses every mark gained so far:
the waypoints turn red again and can be earned anew, by entering them anew: a waypoint the
robot stands in at the reset is won again only after the robot has left its red circle.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

__all__ = ["MarkEvent", "WaypointMarks", "mark_at"]

STILL_SPEED = 0.002      # m/s: slower than this counts as standing still ...
STILL_TURN_RATE = 0.01   # rad/s: ... unless the robot turns on the spot faster than this


def mark_at(distance: float, green_radius: float, red_radius: float) -> float:
    """The mark law: 1 inside the green disk, 0 outside the red circle, linear in between."""
    if distance <= green_radius:
        return 1.0
    if distance >= red_radius:
        return 0.0
    return (red_radius - distance) / (red_radius - green_radius)


@dataclass(frozen=True)
class MarkEvent:
    """Something the run log reports: a waypoint reached or improved, or marks lost."""

    time: float
    kind: str        # "entered", "improved", "reset", "final"
    waypoint: int    # 1-based; 0 for a reset
    mark: float
    text: str


class WaypointMarks:
    """Tracks the marks of one run from the robot's true positions, tick by tick."""

    def __init__(self, waypoints: Sequence, points: float = 0.0, still_limit: float = 5.0) -> None:
        self.waypoints = tuple(waypoints)
        self.points = points
        self.still_limit = still_limit
        self.marks = [0.0] * len(self.waypoints)
        self.events: list[MarkEvent] = []
        self._still_since: float | None = None
        self._last: tuple[float, float, float, float] | None = None
        self._reset_done_for_stillness = False
        self._left_to_rewin: set[int] = set()  # waypoints the robot stood in at a reset
        self.finalized = False
        # (index, x, y, green, red) of the waypoints marked on the way ("pass"), read every tick
        self._passes = tuple((i, wp.x, wp.y, wp.green_radius, wp.red_radius)
                             for i, wp in enumerate(self.waypoints) if getattr(wp, "kind", "pass") == "pass")

    @property
    def total(self) -> float:
        """Sum of the waypoint marks (each in [0, 1])."""
        return sum(self.marks)

    @property
    def score(self) -> float:
        """The challenge score: ``points`` x the mean waypoint mark."""
        if not self.waypoints or not self.points:
            return 0.0
        return self.points * self.total / len(self.waypoints)

    def update(self, time: float, x: float, y: float, yaw: float) -> list[MarkEvent]:
        """Account for the robot at (x, y, yaw) at ``time``; returns the new events."""
        if self.finalized:
            return []
        new: list[MarkEvent] = []
        if self._last is not None:
            t0, x0, y0, yaw0 = self._last
            dt = time - t0
            if dt > 0:
                speed = math.hypot(x - x0, y - y0) / dt
                turn = abs(math.remainder(yaw - yaw0, math.tau)) / dt
                if speed < STILL_SPEED and turn < STILL_TURN_RATE:
                    if self._still_since is None:
                        self._still_since = t0
                    elif (time - self._still_since > self.still_limit + 1e-9
                          and not self._reset_done_for_stillness):
                        self._reset_done_for_stillness = True
                        if any(self.marks):
                            lost = self.total
                            self.marks = [0.0] * len(self.waypoints)
                            # Standing inside a waypoint does not win it back at once.
                            self._left_to_rewin = {i for i, wx, wy, green, red in self._passes
                                                   if mark_at(math.hypot(x - wx, y - wy), green, red) > 0.0}
                            new.append(MarkEvent(time, "reset", 0, 0.0,
                                                 f"stood still more than {self.still_limit:g} s: "
                                                 f"marks lost ({lost:.2f}), waypoints red again"))
                else:
                    self._still_since = None
                    self._reset_done_for_stillness = False
        self._last = (time, x, y, yaw)
        marks = self.marks
        for i, wx, wy, green, red in self._passes:
            if marks[i] >= 1.0:
                continue  # full already: nothing to improve
            mark = mark_at(math.hypot(x - wx, y - wy), green, red)
            if i in self._left_to_rewin:
                if mark > 0.0:
                    continue  # still inside the red circle it stood in at the reset
                self._left_to_rewin.discard(i)
            if mark > self.marks[i] + 1e-12:
                kind = "entered" if self.marks[i] == 0.0 else "improved"
                self.marks[i] = mark
                if kind == "entered" or mark == 1.0:
                    new.append(MarkEvent(time, kind, i + 1, mark, f"{kind} waypoint {i + 1}, mark {mark:.2f}"))
        self.events.extend(new)
        return new

    def finalize(self, time: float, x: float, y: float) -> list[MarkEvent]:
        """End of the run: mark the stop waypoints where the robot stands now; freeze."""
        if self.finalized:
            return []
        new: list[MarkEvent] = []
        for i, wp in enumerate(self.waypoints):
            if getattr(wp, "kind", "pass") == "stop":
                self.marks[i] = mark_at(math.hypot(x - wp.x, y - wp.y), wp.green_radius, wp.red_radius)
                new.append(MarkEvent(time, "final", i + 1, self.marks[i],
                                     f"stopped at {math.hypot(x - wp.x, y - wp.y):.3f} m from waypoint {i + 1}, "
                                     f"mark {self.marks[i]:.2f}"))
        self.finalized = True
        self.events.extend(new)
        return new
