"""The run loop's end checks: what ends a run, and with which result.

No rclpy here: the monitor node, the stop requests, the program and the node processes
come from the runner, and :meth:`RunWatch.end` is asked between executor batches.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable, Sequence

from rob1a_bringup.run.interrupts import StopRequests
from rob1a_bringup.run.processes import NodeProcess, last_line

__all__ = ["RunEnd", "RunWatch"]


@dataclass(frozen=True)
class RunEnd:
    """Why a run ended: ``result`` (succeeded | failed | interrupted | crashed | timeout | void
    | finished | time limit) and its reason in one line."""

    result: str
    reason: str


class RunWatch:
    """Decides when a run is over, checking in this order: the controller's result, a stop
    request (Ctrl-C, SIGTERM), the end of an outside controller (a program, a learner's
    node: each of ``controllers`` is ``(thing, on_end)``, ``thing.check()`` returns its end
    or None, ``on_end(end)`` is told it before it is returned), foreign traffic (at most every
    ``foreign_check_period`` s), the wall-time limit, the sim's own time limit without a
    result after it, and a node process that died.

    ``find_foreign()`` returns a reason when the run's domain carries foreign traffic, else
    None or "".
    """

    def __init__(self, *, monitor: Any, stop: StopRequests, started: float, max_wall: float,
                 find_foreign: Callable[[], str | None], foreign_check_period: float = 1.0,
                 controllers: Sequence[tuple[Any, Callable[[Any], None]]] = (),
                 children: Sequence[NodeProcess] = ()) -> None:
        self._monitor = monitor
        self._stop = stop
        self._started = started
        self._max_wall = max_wall
        self._find_foreign = find_foreign
        self._foreign_period = foreign_check_period
        self._next_foreign = started + foreign_check_period
        self._controllers = controllers
        self._children = children

    def end(self, now: float) -> RunEnd | None:
        """The run's end at monotonic time ``now``, or None while it goes on."""
        monitor = self._monitor
        if monitor.result is not None:
            return RunEnd(str(monitor.result.get("result", "failed")), str(monitor.result.get("reason", "")))
        if self._stop.requested:
            return RunEnd("interrupted", f"stopped by the user ({self._stop.names[0]})")
        for controller, on_end in self._controllers:
            if (own_end := controller.check()) is not None:
                on_end(own_end)
                return RunEnd(own_end.result, own_end.reason)
        if now >= self._next_foreign:
            self._next_foreign = now + self._foreign_period
            foreign = self._find_foreign()
            if foreign:
                return RunEnd("void", foreign)
        if now - self._started > self._max_wall:
            return RunEnd("timeout", f"no result within {self._max_wall:g} wall seconds")
        if monitor.sim_finished_at is not None and now - monitor.sim_finished_at > 1.0:
            # The sim stopped at its duration (--max-time) and no result came after it.
            return RunEnd("timeout", f"no result within the run's sim time limit ({monitor.sim_time:g} s)")
        for name, proc, log in self._children:
            if proc.poll() is not None:
                return RunEnd("crashed", f"node {name} exited with code {proc.returncode}: {last_line(log)}")
        return None
