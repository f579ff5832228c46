"""Spinning an executor in wall-clock slices that a callback can end early.

A run loop has to look up from the executor now and then (its result, Ctrl-C, the wall
limit, a program waiting for a tick). Doing that after every ``spin_once`` makes the
executor return to Python once per callback; ``spin_until_future_complete`` with a
timeout keeps it in its own loop for the whole slice. Measured here with rclpy 7.1.6's
EventsExecutor on a two-node raw ping-pong (``bench/stack.py``'s delivery chain): 36.7 us a
delivery with one ``spin_once`` per callback, 26.9 us in slices, 27 % less; a lab run
delivers about 29 messages a tick. :class:`SpinSlices` ends a slice as soon as a callback
calls :meth:`SpinSlices.wake`, so nothing waits for the slice to run out.
"""

from __future__ import annotations

from typing import Any

from rclpy.task import Future

__all__ = ["SpinSlices"]


class SpinSlices:
    """Spins ``executor`` for up to ``timeout_sec`` a call, or until :meth:`wake`.

    Give :meth:`wake` to whatever changes what the loop waits for (a result came, a tick
    is held for a program): the slice it is called in ends after that callback."""

    def __init__(self, executor: Any) -> None:
        self.executor = executor
        self._future: Future = Future()

    def wake(self) -> None:
        """End the current slice (or the next one, if none runs) after this callback."""
        if not self._future.done():
            self._future.set_result(None)

    def spin(self, timeout_sec: float) -> None:
        """Run callbacks for up to ``timeout_sec`` wall seconds, less if woken."""
        if not self._future.done():
            self.executor.spin_until_future_complete(self._future, timeout_sec=timeout_sec)
        if self._future.done():
            self._future = Future()
