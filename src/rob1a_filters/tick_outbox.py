"""Lockstep bookkeeping of the filter node, as pure Python: duplicates and held outputs.

In lockstep the filter node filters each raw message when it arrives but publishes the
results of tick T only once T is complete (see ``rob1a_interfaces.lockstep``). The sim
re-sends a tick and its data while it waits, so the node must also process each raw
message once, and be able to re-send what it published for the last completed tick.
"""

from __future__ import annotations

from typing import Generic, TypeVar

__all__ = ["StampDeduplicator", "TickOutbox"]

M = TypeVar("M")


class StampDeduplicator:
    """Remembers the newest stamp processed per topic; older or equal stamps are duplicates."""

    def __init__(self) -> None:
        self._last: dict[str, int] = {}

    def is_new(self, topic: str, stamp_ns: int) -> bool:
        """True (and remembered) if ``stamp_ns`` is newer than the last one seen on ``topic``."""
        last = self._last.get(topic)
        if last is not None and stamp_ns <= last:
            return False
        self._last[topic] = stamp_ns
        return True

    def clear(self) -> None:
        """Forget every topic."""
        self._last.clear()


class TickOutbox(Generic[M]):
    """Outputs held until their tick completes, and the outputs of the last completed tick.

    ``max_pending`` bounds memory when ticks never come (e.g. the node is in lockstep but
    the sim is not): the oldest held tick is dropped first.
    """

    def __init__(self, *, max_pending: int = 200) -> None:
        if max_pending < 1:
            raise ValueError(f"max_pending={max_pending!r}: must be >= 1")
        self._max_pending = max_pending
        self._pending: dict[int, dict[str, M]] = {}
        self._last_stamp: int | None = None
        self._last_outputs: list[tuple[str, M]] = []
        self._overflows = 0

    @property
    def pending_ticks(self) -> int:
        """Number of ticks with held outputs."""
        return len(self._pending)

    @property
    def overflows(self) -> int:
        """How many held ticks were dropped because ``max_pending`` was reached."""
        return self._overflows

    @property
    def last_stamp(self) -> int | None:
        """Stamp of the last completed tick, or None."""
        return self._last_stamp

    @property
    def last_outputs(self) -> list[tuple[str, M]]:
        """``(topic, output)`` pairs released for the last completed tick."""
        return list(self._last_outputs)

    def put(self, stamp_ns: int, topic: str, output: M) -> None:
        """Hold ``output`` for ``topic`` until tick ``stamp_ns`` completes."""
        self._pending.setdefault(stamp_ns, {})[topic] = output
        while len(self._pending) > self._max_pending:
            del self._pending[min(self._pending)]
            self._overflows += 1

    def complete(self, stamp_ns: int) -> list[tuple[str, M]]:
        """Release the outputs of tick ``stamp_ns`` (sorted by topic); forget older ticks."""
        held = self._pending.pop(stamp_ns, {})
        for old in [s for s in self._pending if s < stamp_ns]:
            del self._pending[old]
        self._last_stamp = stamp_ns
        self._last_outputs = sorted(held.items(), key=lambda item: item[0])
        return list(self._last_outputs)
