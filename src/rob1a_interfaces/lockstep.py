"""The lockstep protocol as pure Python (no rclpy): its texts and one state machine per role.

The simulator owns time. In lockstep mode it advances one *tick* (its ``tick_period``) at a
time and never steps past a tick until every participant acknowledged it:

1. At tick time T the sim publishes the sensor messages due at T, each stamped exactly T,
   then ``/clock`` = T, then ``lockstep/tick``: a ``std_msgs/Header`` with stamp T and
   ``frame_id`` = a *manifest*: ``"<run> <tick index> <topic> <topic> ..."``, the run's
   identity and the fully resolved topics it published for T.
2. A *relay* (the filter node) waits until it has seen tick T and every message of its
   manifest that it subscribes, publishes its outputs stamped T, then its own tick
   (``filters/tick``) with the manifest of what it published.
3. A *participant* (the control node, a program bridge, the recorder) waits the same way
   for every tick source it listens to, then computes its command, publishes ``cmd_vel``
   and then ``lockstep/ack``: a ``std_msgs/Header`` with stamp T and ``frame_id`` =
   ``"<run> <participant> <commands sent>"``, the cumulative number of ``cmd_vel`` messages
   it has published since it started.
4. The *server* (the sim) steps from T to T + tick_period once it holds an ack for T from
   every name in its ``lockstep_participants`` and has received at least as many
   ``cmd_vel`` messages as those acks announce, so a command can never be overtaken by
   its own ack.

DDS gives no order between topics, so nobody may assume the tick arrives after its data:
the manifest says what to wait for. While waiting, the sim re-sends tick T (its data
included) every ``lockstep_resend`` wall seconds; receivers ignore what they already
processed (same stamp) and answer a re-sent tick with their last answer, which makes
start-up order and late joiners harmless.

Every tick and ack carries the run's identity (one word, the sim's ``run_id``). A node
given a run id takes part in that run only; a node given none joins the first run it
hears. Ticks and acks of another run are ignored (and reported once), so two runs that
share a ROS domain can never mix.

The roles: :class:`LockstepServer` (the sim), :class:`LockstepRelay` (a node in the
middle), :class:`LockstepParticipant` (a node that commands or must be waited for), all
built on :class:`TickBarrier` and :class:`RunIdentity`. They do no I/O: their ROS adapters
are in :mod:`rob1a_interfaces.ros.lockstep`.
"""

from __future__ import annotations

import enum
import re
import secrets
from typing import Generic, Iterable, NamedTuple, TypeVar

from rob1a_interfaces.errors import Rob1aError

__all__ = [
    "LockstepAck",
    "LockstepParticipant",
    "LockstepRelay",
    "LockstepServer",
    "ProtocolError",
    "Release",
    "RunIdentity",
    "TickBarrier",
    "TickEvent",
    "TickManifest",
    "format_ack",
    "format_manifest",
    "new_run_id",
    "parse_ack",
    "parse_manifest",
]

M = TypeVar("M")


class ProtocolError(Rob1aError):
    """A lockstep message whose text does not follow the protocol."""


class TickManifest(NamedTuple):
    """What a tick source published for one tick: the run, the index, the resolved topics."""

    run: str
    index: int
    topics: tuple[str, ...]


class LockstepAck(NamedTuple):
    """A participant's acknowledgement of one tick."""

    run: str
    participant: str
    commands_sent: int


_NUMBER_LIKE = re.compile(r"[0-9]+e[0-9]+")


def new_run_id() -> str:
    """A fresh run identity: 8 random hex digits (a word that no other run shares), never
    all decimal digits nor ``<digits>e<digits>``: given on a command line (``-p run_id:=``,
    each node in its own process) such a word would be read as a number and refused."""
    while True:
        run_id = secrets.token_hex(4)
        if not run_id.isdigit() and not _NUMBER_LIKE.fullmatch(run_id):
            return run_id


def _word(what: str, value: str) -> str:
    # The same few words (a run id, participant names) are checked every tick: once each.
    if value in _WORDS:
        return value
    if not value or any(c.isspace() for c in value):
        raise ProtocolError(f"{what} must be one word, got {value!r}")
    if len(_WORDS) < 256:
        _WORDS.add(value)
    return value


_WORDS: set[str] = set()


def format_manifest(run: str, index: int, topics: Iterable[str]) -> str:
    """Text of a tick's ``frame_id``: ``"<run> <index> <topic> ..."``."""
    return " ".join([_word("run id", run), str(int(index)), *topics])


def parse_manifest(text: str) -> TickManifest:
    """Inverse of :func:`format_manifest`; raises :class:`ProtocolError` on malformed text."""
    parts = text.split(None, 2)
    if len(parts) < 2:
        raise ProtocolError(f"tick manifest must be '<run> <index> <topic> ...', got {text!r}")
    run, head = parts[0], parts[1]
    rest = parts[2] if len(parts) > 2 else ""
    try:
        index = int(head)
    except ValueError:
        raise ProtocolError(f"tick manifest must give the tick index after the run, got {head!r}") from None
    # The topic list repeats from tick to tick: the same tuple for the same text (which
    # also lets TickBarrier.add_tick reuse its work on it).
    topics = _TOPIC_LISTS.get(rest)
    if topics is None:
        topics = tuple(rest.split())
        if len(_TOPIC_LISTS) < 256:
            _TOPIC_LISTS[rest] = topics
    return TickManifest(run, index, topics)


_TOPIC_LISTS: dict[str, tuple[str, ...]] = {}


def format_ack(run: str, participant: str, commands_sent: int) -> str:
    """Text of an ack's ``frame_id``: ``"<run> <participant> <commands sent>"``."""
    return f"{_word('run id', run)} {_word('participant name', participant)} {int(commands_sent)}"


def parse_ack(text: str) -> LockstepAck:
    """Inverse of :func:`format_ack`; raises :class:`ProtocolError` on malformed text."""
    parts = text.split()
    if len(parts) != 3:
        raise ProtocolError(f"ack must be '<run> <participant> <commands sent>', got {text!r}")
    try:
        count = int(parts[2])
    except ValueError:
        raise ProtocolError(f"ack command count must be an integer, got {parts[2]!r}") from None
    return LockstepAck(parts[0], parts[1], count)


class RunIdentity:
    """Which run a node belongs to: the given ``run_id``, or the first one heard when empty.

    :meth:`accepts` says whether a message of ``run`` belongs to this node's run; the
    first foreign run id of each kind is kept in :attr:`foreign` so an adapter can say once
    that another run shares the domain."""

    def __init__(self, run_id: str = "") -> None:
        if run_id:
            _word("run id", run_id)
        self.run_id = run_id
        self.foreign: list[str] = []

    def accepts(self, run: str) -> bool:
        """True for this node's run (adopting ``run`` if the node has none yet)."""
        if run == self.run_id:
            return True
        if not self.run_id:
            self.run_id = run
            return True
        if run not in self.foreign and len(self.foreign) < 16:
            self.foreign.append(run)
        return False


class TickEvent(enum.Enum):
    """What a received tick means to a relay or participant."""

    NEW = "new"              # a tick not seen before (it may be complete now)
    REPEATED = "repeated"    # a re-sent tick already answered: answer it again
    OLD = "old"              # older than the last answer: nothing to do
    FOREIGN = "foreign"      # another run's tick: ignored
    MALFORMED = "malformed"  # not a manifest: ignored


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
        if topic not in self._inputs:
            return False
        last = self._last_completed   # is_stale(), inlined: called for every data message
        if last is not None and stamp_ns <= last:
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


def _take_tick(run: RunIdentity, barrier: TickBarrier, source: str, stamp_ns: int, text: str,
               answered_ns: int | None) -> tuple[TickEvent, TickManifest | None]:
    """What a received tick means to a relay or participant (and its manifest when NEW, once
    recorded in ``barrier``); ``answered_ns`` is the stamp of the last tick it answered."""
    try:
        manifest = parse_manifest(text)
    except ProtocolError:
        return TickEvent.MALFORMED, None
    if not run.accepts(manifest.run):
        return TickEvent.FOREIGN, None
    if barrier.is_stale(stamp_ns):
        return (TickEvent.REPEATED if answered_ns == stamp_ns else TickEvent.OLD), None
    barrier.add_tick(source, stamp_ns, manifest.topics)
    return TickEvent.NEW, manifest


class LockstepServer:
    """The simulator's side: who must acknowledge a tick, and when to re-send it.

    ``participants`` must acknowledge every tick, ``start_participants`` only the first
    (a recorder: the run starts once it listens, then it never slows the run). Acks of
    another run, of names not expected, or that are malformed are refused with a reason
    (the adapter logs each reason once). Times for re-sending are wall seconds given by
    the caller."""

    def __init__(self, *, run_id: str, participants: Iterable[str], start_participants: Iterable[str] = (),
                 resend_after: float = 0.25) -> None:
        self.run_id = _word("run id", run_id)
        self.participants = tuple(_word("participant name", n) for n in participants)
        self.start_participants = tuple(_word("participant name", n) for n in start_participants)
        self.first_tick_participants = self.participants + tuple(
            n for n in self.start_participants if n not in self.participants)
        if not resend_after > 0:
            raise ProtocolError(f"resend_after must be > 0 s, got {resend_after!r}")
        self.resend_after = float(resend_after)
        self._acks: dict[str, tuple[int, int]] = {}
        self.commands_received = 0
        self._sent_at = 0.0
        self.stalls = 0

    def manifest(self, index: int, topics: str) -> str:
        """A tick's manifest; ``topics`` is the space-led text of the resolved topic names
        (``" /sonar/front /odom"``), built once per set of topics by the caller."""
        return f"{self.run_id} {index}{topics}"

    def take_ack(self, stamp_ns: int, text: str) -> str | None:
        """Record an ack; returns None, or the reason it was refused (for one warning)."""
        try:
            ack = parse_ack(text)
        except ProtocolError as exc:
            return f"ignored a malformed lockstep ack: {exc}"
        if ack.run != self.run_id:
            return f"ignored acks of another run ({ack.run!r}, from {ack.participant!r}): this run is {self.run_id!r}"
        if ack.participant not in self.first_tick_participants:
            return (f"ignored acks from unknown participant {ack.participant!r} (expected: "
                    f"{', '.join(self.first_tick_participants) or 'none'})")
        self._acks[ack.participant] = (stamp_ns, ack.commands_sent)
        return None

    def take_command(self) -> None:
        """One ``cmd_vel`` arrived."""
        self.commands_received += 1

    def acked(self, now_ns: int) -> bool:
        """True when every participant acknowledged tick ``now_ns`` and its commands arrived."""
        expected = 0
        acks = self._acks
        for name in (self.first_tick_participants if now_ns == 0 else self.participants):
            ack = acks.get(name)
            if ack is None or ack[0] != now_ns:
                return False
            expected += ack[1]
        return self.commands_received >= expected

    def started(self) -> bool:
        """True when every start participant acknowledged tick 0 (a sim that does not wait
        for its participants still holds tick 0 until its recorder listens)."""
        return all(self._acks.get(n, (None,))[0] == 0 for n in self.start_participants)

    def sent(self, wall_now: float) -> None:
        """The current tick (or its re-send) went out at ``wall_now``."""
        self._sent_at = wall_now

    def resend_due(self, wall_now: float) -> bool:
        """True when the unacknowledged tick has waited ``resend_after`` since it went out."""
        return wall_now - self._sent_at >= self.resend_after

    def waiting_for(self, now_ns: int) -> list[str]:
        """The participants whose ack for ``now_ns`` is missing (for messages)."""
        names = self.first_tick_participants if now_ns == 0 else self.participants
        return [n for n in names if self._acks.get(n, (None,))[0] != now_ns]


class Release(NamedTuple, Generic[M]):
    """A relay's outputs of one completed tick and the text of its own tick."""

    stamp_ns: int
    outputs: list[tuple[str, M]]
    manifest: str


class LockstepRelay(Generic[M]):
    """A node in the middle (the filter node): it turns each input into an output when it
    arrives but releases the outputs of tick T only once T is complete, then announces
    them in its own tick.

    The sim re-sends a tick and its data while it waits, so each input is processed once
    (:meth:`is_new`), and a re-sent tick is answered with the last release again.
    ``max_pending`` bounds memory when ticks never come (a relay in lockstep next to a sim
    that is not): the oldest held tick is dropped first and counted in :attr:`overflows`."""

    def __init__(self, *, source: str, inputs: Iterable[str], run: RunIdentity | None = None,
                 max_pending: int = 200) -> None:
        self.source = source
        self.run = run or RunIdentity()
        self.barrier = TickBarrier(sources=[source], inputs=inputs)
        self._last_input: dict[str, int] = {}
        self._pending: dict[int, dict[str, M]] = {}
        self._indices: dict[int, int] = {}
        self._max_pending = max_pending
        self.overflows = 0
        self.last_release: Release[M] | None = None

    def is_new(self, topic: str, stamp_ns: int) -> bool:
        """True (and remembered) if ``stamp_ns`` is newer than the last input on ``topic``."""
        last = self._last_input.get(topic)
        if last is not None and stamp_ns <= last:
            return False
        self._last_input[topic] = stamp_ns
        return True

    def hold(self, input_topic: str, stamp_ns: int, output_topic: str, output: M) -> bool | None:
        """Hold ``output`` (made from an input of tick ``stamp_ns``) for its tick.

        Returns None when the tick completed already (publish the output at once), else
        whether the tick may be complete now (call :meth:`pop_release`)."""
        barrier = self.barrier
        announced = barrier.add_message(input_topic, stamp_ns)
        if barrier.is_stale(stamp_ns):
            return None
        pending = self._pending
        held = pending.get(stamp_ns)
        if held is None:
            held = pending[stamp_ns] = {}
            while len(pending) > self._max_pending:
                del pending[min(pending)]
                self.overflows += 1
        held[output_topic] = output
        return announced

    def take_tick(self, stamp_ns: int, text: str) -> TickEvent:
        """Record the source's tick; NEW means :meth:`pop_release` may find it complete."""
        last = self.last_release
        event, manifest = _take_tick(self.run, self.barrier, self.source, stamp_ns, text,
                                     last.stamp_ns if last is not None else None)
        if manifest is not None:
            self._indices[stamp_ns] = manifest.index
        return event

    def pop_release(self) -> Release[M] | None:
        """The outputs of the oldest complete tick (sorted by topic) and its manifest, once."""
        stamp = self.barrier.pop_complete()
        if stamp is None:
            return None
        index = self._indices.pop(stamp)
        for table in (self._indices, self._pending):
            for old in [s for s in table if s < stamp]:
                del table[old]
        held = self._pending.pop(stamp, {})
        outputs = sorted(held.items(), key=lambda item: item[0])
        release = Release(stamp, outputs, format_manifest(self.run.run_id, index, [t for t, _ in outputs]))
        self.last_release = release
        return release


class LockstepParticipant:
    """A node that must be waited for: it learns when a tick is complete (every source
    announced it and every announced input arrived) and then acknowledges it, with the
    number of commands it has sent so far.

    With a ``period`` longer than the tick, :meth:`due` says which complete ticks start a
    control iteration; the others are acknowledged without a command. The owner decides
    when to acknowledge (at once, after a paced wait, or when a program asks the sim to
    go on) with :meth:`ack_text`; a re-sent tick is answered with :attr:`last_ack`."""

    def __init__(self, *, participant: str, sources: Iterable[str], inputs: Iterable[str],
                 run: RunIdentity | None = None, period_ns: int | None = None) -> None:
        self.participant = _word("participant name", participant)
        self.run = run or RunIdentity()
        self.barrier = TickBarrier(sources=sources, inputs=inputs)
        self.period_ns = period_ns
        self._next_due: int | None = None
        self.commands_sent = 0
        self.last_ack: tuple[int, str] | None = None

    def take_tick(self, source: str, stamp_ns: int, text: str) -> TickEvent:
        """Record a source's tick; NEW means :meth:`pop_complete` may find a tick complete."""
        last = self.last_ack
        return _take_tick(self.run, self.barrier, source, stamp_ns, text, last[0] if last is not None else None)[0]

    def take_input(self, topic: str, stamp_ns: int) -> bool:
        """Record an input message; True when it may complete its tick."""
        return self.barrier.add_message(topic, stamp_ns)

    def pop_complete(self) -> int | None:
        """The stamp of the oldest complete tick, once; None when none is."""
        return self.barrier.pop_complete()

    def due(self, stamp_ns: int) -> bool:
        """True when the complete tick ``stamp_ns`` starts a control iteration (always,
        without a period); the first complete tick always does."""
        period = self.period_ns
        if not period:
            return True
        if self._next_due is not None and stamp_ns < self._next_due - period // 100:
            return False
        if self._next_due is None:
            self._next_due = stamp_ns
        while self._next_due <= stamp_ns:
            self._next_due += period
        return True

    def command_sent(self) -> None:
        """One ``cmd_vel`` went out."""
        self.commands_sent += 1

    def ack_text(self, stamp_ns: int) -> str:
        """The ack of tick ``stamp_ns`` (remembered as :attr:`last_ack`)."""
        text = format_ack(self.run.run_id or "-", self.participant, self.commands_sent)
        self.last_ack = (stamp_ns, text)
        return text
