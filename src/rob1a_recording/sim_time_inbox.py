"""The recorder's sim-time stamping: each message is logged at the latest ``/clock`` received.

A subscription's callback only appends the CDR bytes to its topic's inbox (a builtin
``list.append``, no Python frame per message); each ``/clock`` hands everything received
since the one before to the bag, stamped with that earlier clock. Messages that came before
any clock (latched history, a sim running already) wait for the first one and take its
time, so a bag starts at its first clock, not at 0; without a clock for a while they go out
at 0 (the caller decides how long: :meth:`SimTimeInbox.held_for`).

Pure: no rclpy. ``write_grouped(log_time_ns, [(channel, [bytes, ...]), ...])`` is the
bag's batch write (:meth:`rob1a_recording.bag_writer.BagWriter.write_grouped`).
"""

from __future__ import annotations

from typing import Callable, Sequence

from rob1a_interfaces.ros.serialized import header_stamp_ns

__all__ = ["SimTimeInbox", "clock_stamp_ns"]

WriteGrouped = Callable[[int, Sequence[tuple[int, list[bytes]]]], object]


def clock_stamp_ns(data: bytes) -> int | None:
    """Time in a serialized ``rosgraph_msgs/Clock`` (CDR: encapsulation, int32 sec, uint32 nsec)."""
    return header_stamp_ns(data) if len(data) >= 12 else None


class SimTimeInbox:
    """Per-topic inboxes of received bytes, released to the bag under the clock they came in."""

    def __init__(self, write_grouped: WriteGrouped, *, sim_time: bool = True) -> None:
        self._write_grouped = write_grouped
        self.clock_ns: int | None = None if sim_time else 0
        """The latest /clock (ns); None until the first one (sim time), 0 in wall time."""
        self._inbox: dict[int, list[bytes]] = {}
        self._held_since: float | None = None

    def sink(self, channel: int) -> Callable[[bytes], None]:
        """The callback of a recorded topic: appends to its inbox."""
        return self._inbox.setdefault(channel, []).append

    def on_clock(self, data: bytes, channel: int | None) -> None:
        """A ``/clock`` message arrived (recorded on ``channel``, or only read when None)."""
        stamp = clock_stamp_ns(data)
        if stamp is not None:
            # What came before this clock was received under the previous one (the very
            # first messages, before any clock, take the first clock's time).
            self.release(stamp if self.clock_ns is None else self.clock_ns)
            self.clock_ns = stamp
        # The clock message itself waits in its inbox like the rest, and goes out with what
        # arrives under it (its log time is its own time).
        if channel is not None:
            self._inbox.setdefault(channel, []).append(data)

    def release(self, log_time_ns: int) -> None:
        """Hand every message waiting in the inboxes to the bag at ``log_time_ns``."""
        groups = [(channel, items) for channel, items in self._inbox.items() if items]
        if groups:
            self._write_grouped(log_time_ns, groups)  # written before it returns
            for _, items in groups:
                items.clear()  # the same lists: the subscriptions append to them
        self._held_since = None

    def release_current(self) -> None:
        """Release what waits, at the latest clock, if one came (else it keeps waiting)."""
        if self.clock_ns is not None:
            self.release(self.clock_ns)

    def held_channels(self) -> set[int]:
        """Channels with messages waiting (for the first clock)."""
        return {channel for channel, items in self._inbox.items() if items}

    def held_for(self, now: float) -> float:
        """Seconds (of the caller's ``now``) messages have waited for a first clock; 0 when none wait."""
        if self.clock_ns is not None or not any(self._inbox.values()):
            return 0.0
        if self._held_since is None:
            self._held_since = now
        return now - self._held_since

    def give_up_waiting(self) -> None:
        """No clock is coming: log what waits, and all that follows until one comes, at 0."""
        self.clock_ns = 0
        self.release(0)
