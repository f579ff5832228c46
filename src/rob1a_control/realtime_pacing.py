"""When to run a tick-driven control iteration in realtime mode, so the loop keeps its period.

In realtime lockstep the sim publishes tick *k* on its wall-clock grid (``t0 + k T / rtf``)
and its data reach the controller a few milliseconds later. That latency is not constant:
every other tick of the Rob1A carries four new sonar readings, which pass through the filter
node as well, and arrive 2-3 ms later than a tick without them. Running the iteration the
moment a tick's data are complete would pass that jitter straight into the loop's period.

A real controller runs a timed loop on its own clock and reads whatever data it has (seed
000). :class:`RealtimeSchedule` does that while keeping the lockstep: each iteration runs at
a fixed phase of the sim's tick grid, ``offset`` after the tick's expected arrival, and still
uses exactly that tick's data (so the run stays the same run). The grid is locked on the
first tick after tick 0 (tick 0 is published at start-up and re-sent until every node is
there, off the grid), moved later when data come later than the offset allows (the machine
got slower), and locked again when a tick is off by more than half a period (the sim waited
for an ack and its grid moved by whole ticks).

Times are seconds on one monotonic wall clock (the caller's); stamps are sim seconds.
"""

from __future__ import annotations

__all__ = ["RealtimeSchedule"]


class RealtimeSchedule:
    """Wall-clock moments for tick-driven iterations at a fixed phase of the sim's tick grid.

    ``real_time_factor`` is the sim's (sim seconds per wall second), ``period`` the control
    period in sim seconds, ``offset`` the wall time kept between a tick's expected arrival and
    its iteration (the room the data's latency has; at most a quarter of the wall period).
    """

    def __init__(self, *, real_time_factor: float, period: float, offset: float) -> None:
        if not real_time_factor > 0:
            raise ValueError(f"real_time_factor must be > 0, got {real_time_factor!r}")
        if not period > 0:
            raise ValueError(f"period must be > 0 s, got {period!r}")
        if not offset >= 0:
            raise ValueError(f"offset must be >= 0 s, got {offset!r}")
        self.real_time_factor = float(real_time_factor)
        self.wall_period = period / self.real_time_factor
        self.offset = min(float(offset), self.wall_period / 4)
        self._base: float | None = None  # wall time of the expected arrival of sim time 0
        self.relocks = 0   # the grid was locked again (a stall moved the sim's grid)
        self.late = 0      # data came after their iteration's moment (that period ran late)

    @property
    def locked(self) -> bool:
        """True once the grid is locked on a tick published by the sim's timer."""
        return self._base is not None

    def due(self, stamp: float, now: float) -> float:
        """The wall time at which to run the iteration of the tick stamped ``stamp`` (sim s),
        whose data became complete at ``now``; ``now`` or later."""
        if stamp <= 0.0:
            return now  # tick 0: off the sim's grid, nothing to lock on
        nominal = stamp / self.real_time_factor
        if self._base is None:
            self._base = now - nominal
            return now + self.offset
        lateness = now - (self._base + nominal)
        if abs(lateness) > self.wall_period / 2:
            # The sim's grid moved by whole ticks (it waited for an ack): lock on it again.
            self.relocks += 1
            self._base = now - nominal
            return now + self.offset
        if lateness > self.offset:
            # Later than the room allows: run now, and keep the grid that late from here on.
            self.late += 1
            self._base += lateness - self.offset
            return now
        return self._base + nominal + self.offset
