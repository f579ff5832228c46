"""The lockstep protocol, as pure Python (no rclpy): message text formats and the tick barrier.

The simulator owns time. In lockstep mode it advances one *tick* (its ``tick_period``) at a
time and never steps past a tick until every participant acknowledged it:

1. At tick time T the sim publishes the sensor messages due at T, each stamped exactly T,
   then ``/clock`` = T, then ``lockstep/tick``: a ``std_msgs/Header`` with stamp T and
   ``frame_id`` = a *manifest*: ``"<tick index> <topic> <topic> ..."`` listing the fully
   resolved topics it published for T.
2. A node in the middle (the filter node) waits until it has seen tick T and every message
   of its manifest that it subscribes, publishes its outputs stamped T, then its own tick
   (``filters/tick``) with the manifest of what it published.
3. A participant (the control node) waits the same way for every tick source it listens to,
   then computes its command, publishes ``cmd_vel`` and then ``lockstep/ack``: a
   ``std_msgs/Header`` with stamp T and ``frame_id`` = ``"<participant> <commands sent>"``,
   the cumulative number of ``cmd_vel`` messages it has published since it started.
4. The sim steps from T to T + tick_period once it holds an ack for T from every name in
   its ``lockstep_participants`` and has received at least as many ``cmd_vel`` messages as
   those acks announce, so a command can never be overtaken by its own ack.

DDS gives no order between topics, so nobody may assume the tick arrives after its data:
the manifest says what to wait for. While waiting, the sim re-sends tick T (its data
included) every ``lockstep_resend`` wall seconds; receivers ignore what they already
processed (same stamp), which makes start-up order and late joiners harmless.
"""

from __future__ import annotations

from typing import Iterable, NamedTuple
from rob1a_interfaces.errors import Rob1aError

__all__ = [
    "LockstepAck",
    "ProtocolError",
    "TickBarrier",
    "TickManifest",
    "format_ack",
    "format_manifest",
    "parse_ack",
    "parse_manifest",
]


class ProtocolError(Rob1aError):
    """A lockstep message whose text does not follow the protocol."""


class TickManifest(NamedTuple):
    """What a tick source published for one tick: its index and the resolved topic names."""

    index: int
    topics: tuple[str, ...]


class LockstepAck(NamedTuple):
    """A participant's acknowledgement of one tick."""

    participant: str
    commands_sent: int


def format_manifest(index: int, topics: Iterable[str]) -> str:
    """Text of a tick's ``frame_id``: ``"<index> <topic> ..."``."""
    return " ".join([str(int(index)), *topics])


def parse_manifest(text: str) -> TickManifest:
    """Inverse of :func:`format_manifest`; raises :class:`ProtocolError` on malformed text."""
    parts = text.split(None, 1)
    if not parts:
        raise ProtocolError("empty tick manifest")
    head, rest = parts[0], parts[1] if len(parts) > 1 else ""
    try:
        index = int(head)
    except ValueError:
        raise ProtocolError(f"tick manifest must start with the tick index, got {head!r}") from None
    # The topic list repeats from tick to tick: the same tuple for the same text (which
    # also lets TickBarrier.add_tick reuse its work on it).
    topics = _TOPIC_LISTS.get(rest)
    if topics is None:
        topics = tuple(rest.split())
        if len(_TOPIC_LISTS) < 256:
            _TOPIC_LISTS[rest] = topics
    return TickManifest(index=index, topics=topics)


_TOPIC_LISTS: dict[str, tuple[str, ...]] = {}


def format_ack(participant: str, commands_sent: int) -> str:
    """Text of an ack's ``frame_id``: ``"<participant> <commands sent>"``."""
    if not participant or " " in participant:
        raise ProtocolError(f"participant name must be one word, got {participant!r}")
    return f"{participant} {int(commands_sent)}"


def parse_ack(text: str) -> LockstepAck:
    """Inverse of :func:`format_ack`; raises :class:`ProtocolError` on malformed text."""
    parts = text.split()
    if len(parts) != 2:
        raise ProtocolError(f"ack must be '<participant> <commands sent>', got {text!r}")
    try:
        count = int(parts[1])
    except ValueError:
        raise ProtocolError(f"ack command count must be an integer, got {parts[1]!r}") from None
    return LockstepAck(participant=parts[0], commands_sent=count)


class TickBarrier:
    """Decides when a receiver holds everything published for a tick.

    ``sources`` are the tick topics to wait for (e.g. the sim's and the filter node's);
    ``inputs`` are the resolved data topics this receiver subscribes. A tick T is complete
    when every source announced T and every announced topic that is also an input has
    delivered a message stamped T. Each tick completes once; data and duplicates older
    than the last completed tick are dropped, so memory stays bounded.
    """

    def __init__(self, sources: Iterable[str], inputs: Iterable[str]) -> None:
        self._sources = frozenset(sources)
        if not self._sources:
            raise ValueError("a tick barrier needs at least one tick source")
        self._source_count = len(self._sources)
        self._inputs = frozenset(inputs)
        self._announced: dict[int, dict[str, frozenset[str]]] = {}
        self._received: dict[int, set[str]] = {}
        self._last_completed: int | None = None
        self._needed: dict[tuple[str, ...], frozenset[str]] = {}  # announced topics -> those that are inputs

    @property
    def last_completed(self) -> int | None:
        """Stamp (ns) of the last tick that completed, or None before the first."""
        return self._last_completed

    def is_stale(self, stamp_ns: int) -> bool:
        """True for a stamp at or before the last completed tick (a duplicate or late message)."""
        return self._last_completed is not None and stamp_ns <= self._last_completed

    def add_tick(self, source: str, stamp_ns: int, topics: Iterable[str]) -> bool:
        """Record that ``source`` announced tick ``stamp_ns`` with these topics. True when
        every source has announced it now: only then can :meth:`pop_complete` find it."""
        if source not in self._sources or self.is_stale(stamp_ns):
            return False
        key = topics if isinstance(topics, tuple) else tuple(topics)
        needed = self._needed.get(key)
        if needed is None:
            needed = self._inputs.intersection(key)
            if len(self._needed) < 256:
                self._needed[key] = needed
        announced = self._announced.get(stamp_ns)
        if announced is None:
            announced = self._announced[stamp_ns] = {}
        announced[source] = needed
        return len(announced) == self._source_count

    def add_message(self, topic: str, stamp_ns: int) -> bool:
        """Record a data message on an input topic. True when every source has announced
        its tick already (so the message may complete it), as for :meth:`add_tick`."""
        if topic not in self._inputs or self.is_stale(stamp_ns):
            return False
        received = self._received.get(stamp_ns)
        if received is None:
            self._received[stamp_ns] = {topic}
        else:
            received.add(topic)
        return len(self._announced.get(stamp_ns, _NOTHING)) == self._source_count

    def pop_complete(self) -> int | None:
        """Return the stamp of the oldest complete tick (once) and forget older state."""
        # Called after every message: the usual answer (nothing yet) must be cheap.
        announced = self._announced
        if not announced:
            return None
        for stamp in (sorted(announced) if len(announced) > 1 else tuple(announced)):
            by_source = announced[stamp]
            if len(by_source) < self._source_count:
                continue
            received = self._received.get(stamp, _NOTHING)
            if all(needed <= received for needed in by_source.values()):
                self._last_completed = stamp
                for table in (announced, self._received):
                    for old in [s for s in table if s <= stamp]:
                        del table[old]
                return stamp
        return None


_NOTHING: frozenset[str] = frozenset()
