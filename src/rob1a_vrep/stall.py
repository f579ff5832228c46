"""A program that holds sim time still: how long it has, and what it is told.

A program runs in sim time (:mod:`rob1a_vrep.sim_time`): the simulator steps while the
program sleeps, steps or reads (a busy loop of reads steps it too, see
:data:`rob1a_vrep.client.CLIENT_POLL_BUDGET`), never while it computes. A program that
only computes (``while True: x += 1``) therefore stops the run's clock: nothing moves, no
time limit in sim seconds can come. :class:`StallWatch` measures, on the wall clock, how
long the sim has waited for the program since it last let sim time advance, and says when
that passes the notice (once) and the limit (the run then ends ``stalled``).

No rclpy here: the runner asks :meth:`StallWatch.observe` between its turns.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["STALL_LIMIT_S", "STALL_NOTICE_S", "StallWatch"]

STALL_NOTICE_S = 10.0
"""Wall seconds of sim time standing still after which the run says why (once)."""
STALL_LIMIT_S = 60.0
"""Wall seconds of sim time standing still after which the run ends ``stalled``: well past
any start-up (imports) of a program on a slow machine, well before the run's wall limit."""


@dataclass(frozen=True)
class StallEvent:
    """What :meth:`StallWatch.observe` has to say: ``kind`` is ``notice`` (the sim has waited
    ``notice_s``), ``limit`` (it has waited ``limit_s``: end the run) or ``resumed`` (sim time
    advances again after a notice); ``text`` says it in one line, in sim terms."""

    kind: str
    text: str


class StallWatch:
    """Measures how long the sim has waited for a program that lets no sim time pass.

    ``observe(now, steps, requests, sim_time, waiting)`` is called often: ``steps`` counts
    what let sim time advance (a sleep, a step, a read past the poll budget), ``requests``
    the requests the program sent, ``waiting`` is true while the sim waits for the program
    (a tick is held and the program runs). The wall time counts from the last step (or the
    moment the sim began to wait); ``notice_s`` above ``limit_s`` is said at the limit."""

    def __init__(self, notice_s: float = STALL_NOTICE_S, limit_s: float = STALL_LIMIT_S) -> None:
        if not (0 < limit_s and 0 < notice_s):
            raise ValueError(f"stall notice and limit must be positive wall seconds, got {notice_s}, {limit_s}")
        self.notice_s = min(notice_s, limit_s)
        self.limit_s = limit_s
        self._since: float | None = None   # wall time since which sim time stands still
        self._steps = -1
        self._requests = 0
        self._told = False

    def observe(self, now: float, *, steps: int, requests: int, sim_time: float, waiting: bool) -> StallEvent | None:
        """What to say (or do) at wall time ``now``, or None."""
        if steps != self._steps or not waiting or self._since is None:
            event = None
            if steps != self._steps and self._told and self._since is not None:
                event = StallEvent("resumed", f"the program let sim time advance again after "
                                   f"{_wall(round(now - self._since, 1))}")
            self._since, self._steps, self._requests, self._told = (now if waiting else None), steps, requests, False
            return event
        still = now - self._since
        asking, self._requests = requests != self._requests, requests
        if still >= self.limit_s:
            return StallEvent("limit", f"the program computed for {_wall(self.limit_s)} without "
                              f"{_what(asking)}, sim time standing still at t = {sim_time:.2f} s: stopped")
        if still >= self.notice_s and not self._told:
            self._told = True
            return StallEvent("notice", f"the program has computed for {_wall(self.notice_s)} without "
                              f"{_what(asking)}: sim time stands still at t = {sim_time:.2f} s while a "
                              f"program computes (the run ends as stalled after {_wall(self.limit_s)})")
        return None


def _what(asking: bool) -> str:
    """What the program did not do. ``asking``: requests still come (since the last look),
    none that steps (e.g. the official client's reads in stepping mode without sim.step)."""
    return "sleeping or stepping (its requests still come, none that steps)" if asking \
        else "sleeping or reading a sensor"


def _wall(seconds: float) -> str:
    return f"{seconds:g} wall second{'' if seconds == 1 else 's'}"
