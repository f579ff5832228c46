"""Sim time for a program: ``time.time``/``monotonic``/``perf_counter`` (and ``_ns``) and
``time.sleep`` follow the simulator's clock in the program's process.

- ``sleep(d)`` steps the simulation until the first tick at or after now + d (the sim steps
  while the program sleeps, never while it computes); ``sleep(0)`` is a poll; a negative
  ``d`` raises ``ValueError('sleep length must be non-negative')`` exactly like Python.
- ``time()`` = :data:`EPOCH` + sim time; ``monotonic()`` and ``perf_counter()`` = sim time.
- A busy loop that polls the clock (or buffered sensors) without sleeping still advances:
  after :data:`rob1a_vrep.client.CLIENT_POLL_BUDGET` (200) consecutive polls with no sleep
  or step in between, the simulation steps one tick. Deterministic: the same program and
  seed give the same run.
- When the run is over, the next sleep ends the program cleanly (exit code 0).
"""

from __future__ import annotations

import time
from typing import Callable

from rob1a_vrep.client import Session, get_session

__all__ = ["EPOCH", "SimClock", "install", "uninstall"]

EPOCH = 1_767_225_600.0
"""time.time() at sim time 0: 2026-01-01T00:00:00Z (fixed, so runs are reproducible)."""

_NAMES = ("time", "time_ns", "monotonic", "monotonic_ns", "perf_counter", "perf_counter_ns", "sleep")
_originals: dict[str, Callable[..., object]] = {}


class SimClock:
    """The clock functions of one session, ready to replace those of :mod:`time`."""

    def __init__(self, session: Session) -> None:
        self.session = session

    def now(self) -> float:
        """Sim time in seconds (a poll)."""
        return self.session.time()

    def time(self) -> float:
        return EPOCH + self.now()

    def time_ns(self) -> int:
        return int(round(EPOCH * 1e9)) + int(round(self.now() * 1e9))

    def monotonic(self) -> float:
        return self.now()

    def monotonic_ns(self) -> int:
        return int(round(self.now() * 1e9))

    def sleep(self, seconds: float) -> None:
        if not isinstance(seconds, (int, float)):
            raise TypeError(f"'{type(seconds).__name__}' object cannot be interpreted as an integer")
        if seconds < 0:
            raise ValueError("sleep length must be non-negative")
        self.session.sleep(float(seconds))


def install(session: Session | None = None) -> SimClock:
    """Replace the clock functions of :mod:`time` by the sim clock of ``session``."""
    clock = SimClock(session or get_session())
    clock.session.sim_time = True
    for name in _NAMES:
        _originals.setdefault(name, getattr(time, name))
    time.time = clock.time
    time.time_ns = clock.time_ns
    time.monotonic = clock.monotonic
    time.monotonic_ns = clock.monotonic_ns
    time.perf_counter = clock.monotonic
    time.perf_counter_ns = clock.monotonic_ns
    time.sleep = clock.sleep
    return clock


def uninstall() -> None:
    """Put the real clock functions back."""
    for name, fn in _originals.items():
        setattr(time, name, fn)
    _originals.clear()
