"""Spinning an executor in wall-clock slices that a callback can end early.

A run loop has to look up from the executor now and then (its result, Ctrl-C, the wall
limit, a program waiting for a tick). Doing that after every ``spin_once`` makes the
executor return to Python once per callback; ``spin_until_future_complete`` keeps it in
its own loop for the whole slice. Measured here with rclpy 7.1.6's EventsExecutor on a
two-node raw ping-pong (``bench/stack.py``'s delivery chain): 36.7 us a delivery with one
``spin_once`` per callback, 26.9 us in slices, 27 % less; a lab run delivers about 29
messages a tick.

That executor looks at its timeout only while it has nothing to do, so a busy run (a fast
lockstep chain never idles) would never come back from a slice by its timeout: a
steady-clock timer on one of the executor's nodes ends each slice instead (timers take
their turn among the messages). :meth:`SpinSlices.wake` ends a slice at once, so nothing
waits for the slice to run out.
"""

from __future__ import annotations

from typing import Any

from rclpy.clock import Clock, ClockType
from rclpy.task import Future

__all__ = ["SpinSlices"]


class SpinSlices:
    """Spins ``executor`` in slices of at most ``period`` wall seconds, or until :meth:`wake`.

    ``node`` (one of the executor's nodes) carries the timer that ends each slice. Give
    :meth:`wake` to whatever changes what the loop waits for (a result came, a tick is held
    for a program): the slice it is called in ends after that callback."""

    def __init__(self, executor: Any, node: Any, period: float) -> None:
        self.executor = executor
        self.period = float(period)
        self._future: Future = Future()
        self._timer = node.create_timer(self.period, self.wake, clock=Clock(clock_type=ClockType.STEADY_TIME))

    def wake(self) -> None:
        """End the current slice (or the next one, if none runs) after this callback."""
        if not self._future.done():
            self._future.set_result(None)

    def spin(self, timeout_sec: float | None = None) -> None:
        """Run callbacks until the slice ends: woken, the slice timer, or ``timeout_sec``
        (default: the period) of wall time while idle."""
        if not self._future.done():
            self.executor.spin_until_future_complete(
                self._future, timeout_sec=self.period if timeout_sec is None else timeout_sec)
        if self._future.done():
            self._future = Future()
