"""Speed layer ``local_delivery``: messages between nodes of one process handed over in-process.

In the in-process layout every node of a run shares one rclpy context, yet each message
from one of them to another went through DDS: a publish that costs more the more readers
are matched, then a take and a dispatch by the executor for each reader (issue 26: a P3-DX
tick is 85 such deliveries). With this layer, in a context the layout marked with
:func:`install`:

- a publisher made by :func:`create_publisher` (reliable) still publishes every message
  to DDS while a DDS reader is matched (``rob1a topic echo``, the view, Foxglove's relay,
  other processes see everything as before; with none matched, DDS would send a volatile
  message nowhere and the publish is skipped; a latched one, transient local, always goes
  to DDS too, whose history a late DDS reader gets), and also hands the same bytes to the
  local subscribers of its topic;
- a subscription made by :func:`create_subscription` (reliable) for a topic that already
  has such a publisher in the context is local: no DDS reader, its callback is given the
  bytes from the context's in-process queue; a latched (transient-local) one first gets
  what the latched publishers keep (their last ``depth`` messages), as a DDS reader gets a
  writer's history when it matches;
- in a *closed* context (``install(context, closed=True)``: every node that publishes to
  the run is one of ours, in this process, so nothing publishes from elsewhere) a
  subscription to a topic that nobody publishes yet is local too: its publishers can only
  come later, from here. That serves the sim's ``cmd_vel`` and ``lockstep/ack`` and the run
  monitor's topics, subscribed before the nodes that publish them exist, and so a whole
  tick goes round without DDS.

Callbacks never run inside a publish: a publish only appends (callback, message) to the
context's queue and has it turned, by a zero-period timer (rclpy's EventsExecutor serves
no guard conditions) or, the turn after anything went to DDS from here, by a DDS message
of its own (see :class:`_Inbox`: without it the DDS readers of the process fell behind a
tick that never waits for DDS); each turn runs the entries queued when it started, in
publication order, one at a time (what was queued meanwhile waits for the next turn, so
timers and DDS messages are served in between, as before). One queue for the whole context, not one per node: one wake serves
every node a batch went to (measured: 5-10 % of a whole-stack tick against a queue per
node). A message that comes over DDS to a subscription made here is taken after what was
queued before it: a node sees the messages of one process in the order they were
published, local or not.

Why latched topics are local too: with nothing but local deliveries in a tick's chain the
executor serves the queue's timer turn after turn and a DDS reader's messages wait, for
seconds (a program run's ``sim/status`` was stamped 1.1, 2.3, 4.7, 9.5, 19.1 s instead of
every second); a recorder that hears every topic of ours from the queue stamps each with
the ``/clock`` published before it, as across processes.

What changes: a local subscription has no DDS reader, so ``rob1a topic info`` lists one
subscriber fewer (the run's summary adds them back from :func:`local_subscriber_counts`),
and it hears only the publishers of its own process (in the in-process layout the only
ones of these topics; a learner's node publishes from its own code, so a run with one is
not closed). The queue keeps every message (a DDS reader of depth 50 would drop the
oldest after falling 50 behind, which lockstep never lets happen). docs/lockstep.md.
"""

from __future__ import annotations

import collections
import itertools
import os
import weakref
from typing import Any, Callable

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message, serialize_message

from rob1a_interfaces import speed_layers

__all__ = ["LocalPublisher", "LocalSubscription", "create_publisher", "create_subscription", "install",
           "local_subscriber_counts", "uninstall"]

LAYER = "local_delivery"
_BUSES: weakref.WeakKeyDictionary[Any, "_Bus"] = weakref.WeakKeyDictionary()  # by rclpy context


BELL_EVERY = 16
"""Turns of the queue between two wakes by its DDS bell at the latest (see :class:`_Inbox`)."""
_BELL_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10, reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.VOLATILE)
_bells = itertools.count()


class _Inbox:
    """The queue of local deliveries, drained turn by turn from the executor.

    Mostly woken by a timer of period zero, started by the first message and stopped once
    the queue is empty (rclpy's EventsExecutor serves no guard conditions: "Guard conditions
    not supported", rclpy 7.1.6). But turn after turn of that timer, with nothing else to
    wait for, leaves what comes over DDS waiting: in a run whose ticks go round in-process a
    node's ``/clock`` from rclpy's own DDS reader (its ROS time) fell 2.5 sim s behind, up to
    11 s, and a DDS reader in the process missed a third of the messages. So the turn after
    anything went to DDS from here (``dds_sent``), and at least every :data:`BELL_EVERY`
    turns, the queue is woken by a DDS message of its own (the bell, an empty message on a
    hidden topic of this process): served after what DDS brought before it, as any reader's."""

    def __init__(self, node: Any, bus: _Bus) -> None:
        from std_msgs.msg import Empty   # the bell's type, once a queue exists

        self.queue: collections.deque[tuple[Callable[[Any], None], Any]] = collections.deque()
        self.guard = node.create_timer(0.0, self.drain, autostart=False)
        self._bus = bus
        self._waking = ""   # what will turn the queue next: "timer" (armed), "bell" (rung), "" nothing
        self._turns = 0     # since the last bell
        topic = f"/_rob1a/local_delivery_bell_{os.getpid()}_{next(_bells)}"
        self._bell = node.create_publisher(Empty, topic, _BELL_QOS)
        self._ring = serialize_message(Empty())
        node.create_subscription(Empty, topic, self._on_bell, _BELL_QOS, raw=True)

    def put(self, callback: Callable[[Any], None], message: Any) -> None:
        if not self._waking:
            try:
                self._wake()
            except Exception:  # the node is gone (destroyed at the end of a run): nobody to tell
                return
        self.queue.append((callback, message))

    def _wake(self) -> None:
        """Have the queue turned: by the bell when it is due (and heard: matched), else by
        the timer (left armed: a zero-period timer turns again and again)."""
        if (self._bus.dds_sent or self._turns >= BELL_EVERY) and self._bell.get_subscription_count():
            if self._waking == "timer":
                self.guard.cancel()
            self._bus.dds_sent = False
            self._turns = 0
            self._waking = "bell"
            self._bell.publish(self._ring)
        elif self._waking != "timer":
            self.guard.reset()
            self._waking = "timer"

    def _on_bell(self, _data: bytes) -> None:
        if self._waking == "bell":
            self._waking = ""
        self.drain()

    def drain(self) -> None:
        queue = self.queue
        self._turns += 1
        for _ in range(len(queue)):  # what came meanwhile waits for the next turn
            callback, message = queue.popleft()
            callback(message)
        if queue:
            if self._waking != "bell":
                self._wake()   # the timer turns again, or the bell is due
        elif self._waking == "timer":
            self.guard.cancel()
            self._waking = ""


class _Bus:
    """The local publishers and subscriptions of one context, by resolved topic name;
    ``closed``: nothing publishes to the context's topics from elsewhere (:func:`install`)."""

    def __init__(self, closed: bool) -> None:
        self.closed = closed
        self.dds_sent = False   # a publisher of ours sent to DDS since the queue's last bell
        self.published: dict[str, int] = {}
        self.latched: dict[str, list[LocalPublisher]] = {}
        self.subscribers: dict[str, list[LocalSubscription]] = {}
        self.shared: _Inbox | None = None

    def inbox(self, node: Any) -> _Inbox:
        """The context's one queue (its timer on the first node that receives locally): one
        wake of the executor serves every node a batch of messages went to."""
        if self.shared is None:
            self.shared = _Inbox(node, self)
        return self.shared


def install(context: Any, *, closed: bool = False) -> None:
    """Let the nodes of ``context`` (one process, one executor) deliver to each other locally.

    ``closed``: every publisher to the run's topics will be made here by
    :func:`create_publisher` (our own nodes only, no learner's node, nothing from another
    process), so a subscription may be local before its publishers exist."""
    if speed_layers.enabled(LAYER):
        _BUSES.setdefault(context, _Bus(closed))


def uninstall(context: Any) -> None:
    """Forget ``context``'s local publishers and subscriptions (the run is over)."""
    _BUSES.pop(context, None)


def local_subscriber_counts(context: Any) -> dict[str, int]:
    """Local subscriptions per resolved topic (those ``count_subscribers`` does not see)."""
    bus = _BUSES.get(context)
    return {} if bus is None else {t: len(s) for t, s in bus.subscribers.items() if s}


def _reliable(qos_profile: QoSProfile) -> bool:
    """Reliable: a local queue delivers exactly what DDS would (every message, in order)."""
    return qos_profile.reliability == ReliabilityPolicy.RELIABLE


def _latched(qos_profile: QoSProfile) -> bool:
    """Transient local: a late reader gets the writer's last ``depth`` messages."""
    return qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL


def _history_depth(qos_profile: QoSProfile) -> int | None:
    """How many messages a latched publisher keeps for late readers (None: all, KEEP_ALL)."""
    return None if qos_profile.history == HistoryPolicy.KEEP_ALL else max(1, int(qos_profile.depth))


class LocalPublisher:
    """An rclpy publisher that also hands each message to the local subscriptions of its
    topic; a latched one (``history`` not None) keeps its last messages for local
    subscriptions that come later. Anything else is the wrapped publisher's
    (``topic_name``, counts...)."""

    def __init__(self, publisher: Any, bus: _Bus, subscribers: list[LocalSubscription],
                 history: collections.deque[bytes] | None = None) -> None:
        self.publisher = publisher
        self._bus = bus
        self._subscribers = subscribers  # the bus's live list for this topic
        self.history = history

    def publish(self, message: Any) -> None:
        """Publish ``message`` (a message or its CDR bytes) to DDS and queue it locally.

        No DDS reader matched (every reader of the topic is local, or there is none): no
        DDS publish of a volatile message, as DDS itself would send it to nobody; the
        count is asked each time (~2 us against ~5 us for a publish of bytes, ~12 us of a
        message), so a reader that matched (``rob1a topic echo``, the view, another
        process) gets every message from then on. A latched message always goes to DDS
        (few: states change seldom), so its history is there for a late DDS reader."""
        publisher = self.publisher
        history = self.history
        if history is not None or publisher.get_subscription_count():
            publisher.publish(message)
            self._bus.dds_sent = True
        if self._subscribers or history is not None:
            data = message if isinstance(message, bytes) else serialize_message(message)
            if history is not None:
                history.append(data)
            for sub in self._subscribers:
                sub.deliver(data)

    def __getattr__(self, name: str) -> Any:
        return getattr(self.publisher, name)


class LocalSubscription:
    """A subscription served from the node's in-process queue (no DDS reader)."""

    def __init__(self, bus: _Bus, node: Any, msg_type: Any, topic_name: str, callback: Callable[[Any], None],
                 raw: bool) -> None:
        self.topic_name = topic_name
        self.msg_type = msg_type
        self.callback = callback
        self.raw = raw
        self.inbox = bus.inbox(node)
        self._bus = bus

    def deliver(self, data: bytes) -> None:
        """Queue one message's bytes for the callback (a typed subscription gets its own
        message, as from DDS)."""
        self.inbox.put(self.callback, data if self.raw else deserialize_message(data, self.msg_type))

    def get_publisher_count(self) -> int:
        """The local publishers of the topic (the ones this subscription hears)."""
        return self._bus.published.get(self.topic_name, 0)

    def destroy(self) -> None:
        """Stop receiving."""
        subs = self._bus.subscribers.get(self.topic_name, [])
        if self in subs:
            subs.remove(self)


def create_publisher(node: Any, msg_type: Any, topic: str, qos_profile: QoSProfile, *,
                     shared: bool = False) -> Any:
    """``node.create_publisher``, delivering locally too when the context has the layer.

    ``shared``: nodes that may not be ours publish the topic too (every participant's
    ``lockstep/ack``, a learner's among them): outside a closed context the publisher stays
    a plain one, or a subscription made after it would be local and deaf to them."""
    publisher = node.create_publisher(msg_type, topic, qos_profile)
    bus = _BUSES.get(node.context)
    if bus is None or not _reliable(qos_profile) or (shared and not bus.closed):
        return publisher
    name = publisher.topic_name
    bus.published[name] = bus.published.get(name, 0) + 1
    history = collections.deque(maxlen=_history_depth(qos_profile)) if _latched(qos_profile) else None
    local = LocalPublisher(publisher, bus, bus.subscribers.setdefault(name, []), history)
    if history is not None:
        bus.latched.setdefault(name, []).append(local)
    return local


def create_subscription(node: Any, msg_type: Any, topic: str, callback: Callable[[Any], None],
                        qos_profile: QoSProfile, *, raw: bool = False) -> Any:
    """``node.create_subscription``, or a :class:`LocalSubscription` when the context has
    the layer, the subscription is reliable and a local publisher of the topic exists (a
    latched subscription only from latched publishers, as DDS matches them), or, in a
    closed context, nobody publishes the topic yet."""
    bus = _BUSES.get(node.context)
    if bus is None:
        return node.create_subscription(msg_type, topic, callback, qos_profile, raw=raw)
    name = node.resolve_topic_name(topic)
    if _reliable(qos_profile):
        latched = bus.latched.get(name, [])
        if bus.published.get(name):
            local = not _latched(qos_profile) or len(latched) == bus.published[name]
        else:   # closed: its publishers can only come later, from here (no history to miss)
            local = bus.closed and not node.count_publishers(name)
        if local:
            sub = LocalSubscription(bus, node, msg_type, name, callback, raw)
            if _latched(qos_profile):   # what each latched publisher keeps, as DDS hands a late reader
                depth = _history_depth(qos_profile)
                for publisher in latched:
                    assert publisher.history is not None
                    kept = list(publisher.history)
                    for data in kept if depth is None else kept[-depth:]:
                        sub.deliver(data)
            bus.subscribers.setdefault(name, []).append(sub)
            return sub
    return node.create_subscription(msg_type, topic, _after_local(bus, node, callback), qos_profile, raw=raw)


def _after_local(bus: _Bus, node: Any, callback: Callable[[Any], None]) -> Callable[[Any], None]:
    """``callback`` for a DDS subscription of a node that may also receive locally: what was
    queued for the node before this message came is run first. A publish queues locally at
    once, so a node sees its messages in the order they were published whichever way they
    came (the recorder stamps a latched topic of a publisher made elsewhere, over DDS, with
    the ``/clock`` published before it, as without the layer)."""
    def on_message(message: Any) -> None:
        inbox = bus.shared
        if inbox is not None and inbox.queue:
            inbox.drain()
        callback(message)
    return on_message


def destroy_subscription(node: Any, subscription: Any) -> None:
    """``node.destroy_subscription`` for either kind."""
    if isinstance(subscription, LocalSubscription):
        subscription.destroy()
    else:
        node.destroy_subscription(subscription)
