"""The receive rate of a topic, as ``ros2 topic hz`` measures and prints it. Pure: no rclpy.

Periods between arrivals are kept in a window of the last N; the statistics are their mean
(as a rate), minimum, maximum and population standard deviation.
"""

from __future__ import annotations

import math
from collections import deque
from typing import NamedTuple

__all__ = ["DEFAULT_WINDOW", "RateStats", "RateWindow"]

DEFAULT_WINDOW = 10000
"""Periods kept by default (ros2's default window)."""


class RateStats(NamedTuple):
    """Rate (Hz) and period statistics (seconds) over ``window`` periods."""

    rate: float
    min: float
    max: float
    std_dev: float
    window: int

    def text(self) -> str:
        """The two lines ``ros2 topic hz`` prints."""
        return (f"average rate: {self.rate:.3f}\n"
                f"\tmin: {self.min:.3f}s max: {self.max:.3f}s std dev: {self.std_dev:.5f}s window: {self.window}")


class RateWindow:
    """Arrival times in, statistics out: ``add(t_ns)`` per message, ``stats()`` once a second."""

    def __init__(self, size: int = DEFAULT_WINDOW) -> None:
        if size < 1:
            raise ValueError(f"window must be >= 1, got {size}")
        self._periods: deque[int] = deque(maxlen=size)
        self._last: int | None = None
        self._count = 0

    def add(self, t_ns: int) -> None:
        """One arrival at ``t_ns`` (nanoseconds, any monotonic clock)."""
        if self._last is not None:
            if t_ns < self._last:  # the clock went back: start again
                self._periods.clear()
            else:
                self._periods.append(t_ns - self._last)
        self._last = t_ns
        self._count += 1

    @property
    def count(self) -> int:
        """Messages seen so far."""
        return self._count

    def stats(self) -> RateStats | None:
        """The statistics, or None before two arrivals."""
        n = len(self._periods)
        if n == 0:
            return None
        mean = sum(self._periods) / n
        std = math.sqrt(sum((p - mean) ** 2 for p in self._periods) / n)
        return RateStats(1e9 / mean if mean > 0 else 0.0, min(self._periods) * 1e-9, max(self._periods) * 1e-9,
                         std * 1e-9, n)
