"""A fixed-period loop iteration timer: measure execution time, wait out the period, count overruns.

The clock and the sleep function are injected: tests use a fake clock, the ROS node uses
wall time while sim time drives the iterations. With ``pace=False`` (lockstep: the tick
data drive each iteration) nothing sleeps; execution time is still measured against the
period and overruns are still counted.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Callable, NamedTuple

__all__ = ["IterationReport", "LoopStats", "TimedLoop"]


class IterationReport(NamedTuple):
    """What one iteration took (seconds)."""

    index: int
    exec_time: float      # measured from begin() to end()
    wait: float           # time slept (never negative)
    overrun: float        # how far past the end of the period the work ran (0 if on time)

    @property
    def overflow(self) -> bool:
        """True when the iteration's work did not fit in the period."""
        return self.overrun > 0.0


@dataclass
class LoopStats:
    """Running totals over all iterations."""

    iterations: int = 0
    overruns: int = 0
    max_overrun: float = 0.0
    total_overrun: float = 0.0
    max_exec_time: float = 0.0
    total_exec_time: float = 0.0
    # |start-to-start interval - period| of every iteration after the first: how regular
    # the loop really ran on the clock it was given (meaningful when paced in real time).
    period_errors: list[float] = field(default_factory=list)

    @property
    def mean_exec_time(self) -> float:
        return self.total_exec_time / self.iterations if self.iterations else 0.0

    def period_error_percentile(self, q: float) -> float:
        """The ``q``-th percentile (0-100) of the period errors, seconds (0 with none)."""
        if not self.period_errors:
            return 0.0
        ordered = sorted(self.period_errors)
        return ordered[min(len(ordered) - 1, round(q / 100.0 * (len(ordered) - 1)))]

    def as_dict(self) -> dict[str, float | int]:
        return {
            "iterations": self.iterations,
            "overruns": self.overruns,
            "max_overrun_s": self.max_overrun,
            "total_overrun_s": self.total_overrun,
            "max_exec_time_s": self.max_exec_time,
            "mean_exec_time_s": self.mean_exec_time,
            "period_error_p50_s": self.period_error_percentile(50),
            "period_error_p99_s": self.period_error_percentile(99),
            "period_error_max_s": max(self.period_errors, default=0.0),
        }


class TimedLoop:
    """Times the iterations of a control loop with a fixed ``period``.

    Call :meth:`begin` at the start of each iteration and :meth:`end` after the work;
    ``end`` sleeps until the end of the period (``pace=True``) and never sleeps a
    negative time. The period boundaries are kept on a fixed grid while the loop keeps
    up, so small sleep errors do not accumulate; after an overrun the grid restarts at
    the end of the late iteration (missed periods are not made up with a burst).
    """

    def __init__(
        self,
        period: float,
        *,
        clock: Callable[[], float] = time.monotonic,
        sleep: Callable[[float], None] = time.sleep,
        pace: bool = True,
        on_overrun: Callable[[IterationReport], None] | None = None,
    ) -> None:
        if not period > 0:
            raise ValueError(f"period must be > 0 s, got {period!r}")
        self.period = float(period)
        self._clock = clock
        self._sleep = sleep
        self.pace = pace
        self._on_overrun = on_overrun
        self.stats = LoopStats()
        self._next_start: float | None = None
        self._nominal_start: float | None = None
        self._actual_start: float | None = None
        self._previous_start: float | None = None
        self.last: IterationReport | None = None

    def restart(self) -> None:
        """Start over after a pause that is not the loop's doing (start-up: the first tick
        waits for every node to join): the next interval is not counted as a period."""
        self._previous_start = None
        self._next_start = None

    def begin(self) -> None:
        """Mark the start of an iteration."""
        now = self._clock()
        if self._previous_start is not None:
            self.stats.period_errors.append(abs(now - self._previous_start - self.period))
        self._previous_start = now
        self._actual_start = now
        if self.pace and self._next_start is not None and self._next_start <= now < self._next_start + self.period:
            self._nominal_start = self._next_start
        else:
            self._nominal_start = now

    def end(self) -> IterationReport:
        """Mark the end of the work: measure, count an overrun, wait for the end of the period."""
        if self._actual_start is None or self._nominal_start is None:
            raise RuntimeError("TimedLoop.end() called without begin()")
        now = self._clock()
        exec_time = max(0.0, now - self._actual_start)
        if self.pace:
            remaining = self._nominal_start + self.period - now
        else:
            remaining = self.period - exec_time
        wait = 0.0
        overrun = 0.0
        if remaining > 0.0:
            if self.pace:
                wait = remaining
                self._sleep(wait)
            self._next_start = self._nominal_start + self.period
        else:
            overrun = -remaining
            self._next_start = now
        report = IterationReport(self.stats.iterations, exec_time, wait, overrun)
        stats = self.stats
        stats.iterations += 1
        stats.total_exec_time += exec_time
        stats.max_exec_time = max(stats.max_exec_time, exec_time)
        if overrun > 0.0:
            stats.overruns += 1
            stats.total_overrun += overrun
            stats.max_overrun = max(stats.max_overrun, overrun)
            if self._on_overrun is not None:
                self._on_overrun(report)
        self._actual_start = self._nominal_start = None
        self.last = report
        return report

    def run(self, body: Callable[[], bool], *, max_iterations: int | None = None) -> LoopStats:
        """Call ``body`` once per period until it returns False (or ``max_iterations``)."""
        count = 0
        while max_iterations is None or count < max_iterations:
            self.begin()
            keep_going = body()
            self.end()
            count += 1
            if not keep_going:
                break
        return self.stats
