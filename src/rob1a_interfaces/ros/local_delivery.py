"""Speed layer ``local_delivery``: messages between nodes of one process handed over in-process.

In the in-process layout every node of a run shares one rclpy context, yet each message
from one of them to another went through DDS: a publish that costs more the more readers
are matched, then a take and a dispatch by the executor for each reader (issue 26: a P3-DX
tick is 85 such deliveries). With this layer, in a context the layout marked with
:func:`install`:

- a publisher made by :func:`create_publisher` still publishes every message to DDS
  while a DDS reader is matched (``rob1a topic echo``, the view, Foxglove's relay, other
  processes see everything as before; with none matched, DDS would send the message
  nowhere and the publish is skipped), and also hands the same bytes to the local
  subscribers of its topic;
- a subscription made by :func:`create_subscription` for a topic that already has such a
  publisher in the context, both sides volatile and reliable, is local: no DDS reader, its
  callback is given the bytes from the context's in-process queue.

Callbacks never run inside a publish: a publish only appends (callback, message) to the
context's queue and starts its zero-period timer (rclpy's EventsExecutor serves no guard
conditions); the executor serves the timer like any other ready entity, and its callback
runs the entries queued when it started, in publication order, one at a time (what was
queued meanwhile waits for the next turn, so timers and DDS messages are served in
between, as before). One queue for the whole context, not one per node: one wake serves
every node a batch went to (measured: 5-10 % of a whole-stack tick against a queue per
node). A message that comes over DDS to a subscription made here is taken after what was
queued before it: a node sees the messages of one process in the order they were
published, local or not.

What changes: a local subscription has no DDS reader, so ``rob1a topic info`` lists one
subscriber fewer (the run's summary adds them back from :func:`local_subscriber_counts`),
and it hears only the publishers of its own process (in the in-process layout the only
ones of these topics). The queue keeps every message (a DDS reader of depth 50 would drop
the oldest after falling 50 behind, which lockstep never lets happen). docs/lockstep.md.
"""

from __future__ import annotations

import collections
import weakref
from typing import Any, Callable

from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message, serialize_message

from rob1a_interfaces import speed_layers

__all__ = ["LocalPublisher", "LocalSubscription", "create_publisher", "create_subscription", "install",
           "local_subscriber_counts", "uninstall"]

LAYER = "local_delivery"
_BUSES: weakref.WeakKeyDictionary[Any, "_Bus"] = weakref.WeakKeyDictionary()  # by rclpy context


class _Inbox:
    """The queue of local deliveries, drained by its timer's callback."""

    def __init__(self, node: Any) -> None:
        self.queue: collections.deque[tuple[Callable[[Any], None], Any]] = collections.deque()
        # A timer of period zero, started by the first message and stopped once the queue is
        # empty: rclpy's EventsExecutor serves no guard conditions ("Guard conditions not
        # supported", rclpy 7.1.6), and a timer is the ready entity it serves.
        self.guard = node.create_timer(0.0, self.drain, autostart=False)

    def put(self, callback: Callable[[Any], None], message: Any) -> None:
        if not self.queue:
            try:
                self.guard.reset()
            except Exception:  # the node is gone (destroyed at the end of a run): nobody to tell
                return
        self.queue.append((callback, message))

    def drain(self) -> None:
        queue = self.queue
        for _ in range(len(queue)):  # what came meanwhile waits for the next turn
            callback, message = queue.popleft()
            callback(message)
        if not queue:
            self.guard.cancel()


class _Bus:
    """The local publishers and subscriptions of one context, by resolved topic name."""

    def __init__(self) -> None:
        self.published: dict[str, int] = {}
        self.subscribers: dict[str, list[LocalSubscription]] = {}
        self.shared: _Inbox | None = None

    def inbox(self, node: Any) -> _Inbox:
        """The context's one queue (its timer on the first node that receives locally): one
        wake of the executor serves every node a batch of messages went to."""
        if self.shared is None:
            self.shared = _Inbox(node)
        return self.shared


def install(context: Any) -> None:
    """Let the nodes of ``context`` (one process, one executor) deliver to each other locally."""
    if speed_layers.enabled(LAYER):
        _BUSES.setdefault(context, _Bus())


def uninstall(context: Any) -> None:
    """Forget ``context``'s local publishers and subscriptions (the run is over)."""
    _BUSES.pop(context, None)


def local_subscriber_counts(context: Any) -> dict[str, int]:
    """Local subscriptions per resolved topic (those ``count_subscribers`` does not see)."""
    bus = _BUSES.get(context)
    return {} if bus is None else {t: len(s) for t, s in bus.subscribers.items() if s}


def _plain(qos_profile: QoSProfile) -> bool:
    """Volatile and reliable: a local queue delivers exactly what DDS would."""
    return (qos_profile.durability == DurabilityPolicy.VOLATILE
            and qos_profile.reliability == ReliabilityPolicy.RELIABLE)


class LocalPublisher:
    """An rclpy publisher that also hands each message to the local subscriptions of its
    topic. Anything else is the wrapped publisher's (``topic_name``, counts...)."""

    def __init__(self, publisher: Any, subscribers: list[LocalSubscription]) -> None:
        self.publisher = publisher
        self._subscribers = subscribers  # the bus's live list for this topic

    def publish(self, message: Any) -> None:
        """Publish ``message`` (a message or its CDR bytes) to DDS and queue it locally.

        No DDS reader matched (every reader of the topic is local, or there is none): no
        DDS publish, as DDS itself would send a volatile sample to nobody; the count is
        asked each time (~2 us against ~5 us for a publish of bytes, ~12 us of a message),
        so a reader that matched (``rob1a topic echo``, the view, another process) gets
        every message from then on."""
        publisher = self.publisher
        if publisher.get_subscription_count():
            publisher.publish(message)
        if self._subscribers:
            data = message if isinstance(message, bytes) else None
            for sub in self._subscribers:
                if sub.raw:
                    if data is None:
                        data = serialize_message(message)
                    sub.inbox.put(sub.callback, data)
                else:  # a typed subscription gets its own message, as from DDS
                    if data is None:
                        data = serialize_message(message)
                    sub.inbox.put(sub.callback, deserialize_message(data, sub.msg_type))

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

    def get_publisher_count(self) -> int:
        """The local publishers of the topic (the ones this subscription hears)."""
        return self._bus.published.get(self.topic_name, 0)

    def destroy(self) -> None:
        """Stop receiving."""
        subs = self._bus.subscribers.get(self.topic_name, [])
        if self in subs:
            subs.remove(self)


def create_publisher(node: Any, msg_type: Any, topic: str, qos_profile: QoSProfile) -> Any:
    """``node.create_publisher``, delivering locally too when the context has the layer."""
    publisher = node.create_publisher(msg_type, topic, qos_profile)
    bus = _BUSES.get(node.context)
    if bus is None or not _plain(qos_profile):
        return publisher
    name = publisher.topic_name
    bus.published[name] = bus.published.get(name, 0) + 1
    return LocalPublisher(publisher, bus.subscribers.setdefault(name, []))


def create_subscription(node: Any, msg_type: Any, topic: str, callback: Callable[[Any], None],
                        qos_profile: QoSProfile, *, raw: bool = False) -> Any:
    """``node.create_subscription``, or a :class:`LocalSubscription` when a local publisher
    of the topic exists in the context and both sides are volatile and reliable."""
    bus = _BUSES.get(node.context)
    if bus is not None and _plain(qos_profile):
        name = node.resolve_topic_name(topic)
        if bus.published.get(name):
            sub = LocalSubscription(bus, node, msg_type, name, callback, raw)
            bus.subscribers.setdefault(name, []).append(sub)
            return sub
        callback = _after_local(bus, node, callback)
    return node.create_subscription(msg_type, topic, callback, qos_profile, raw=raw)


def _after_local(bus: _Bus, node: Any, callback: Callable[[Any], None]) -> Callable[[Any], None]:
    """``callback`` for a DDS subscription of a node that may also receive locally: what was
    queued for the node before this message came is run first. A publish queues locally at
    once, so a node sees its messages in the order they were published whichever way they
    came (the recorder stamps ``sim/status``, latched and so over DDS, with the ``/clock``
    published before it, as without the layer)."""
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
