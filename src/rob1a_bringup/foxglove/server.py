"""FoxgloveServer: the Foxglove WebSocket protocol (``foxglove-sdk``) for ROS 2 topics as they are on the wire.

Every topic is a channel with message encoding ``cdr`` and its type's ``ros2msg`` schema
(:mod:`.schemas`), so Foxglove decodes the bytes as it does from foxglove_bridge. The
SDK's server runs on its own threads and keeps a bounded queue per client (the oldest
message is dropped when a client does not read): logging a message never waits for a
client, so a stalled client cannot stall a run. Each server has its own SDK context, so
two servers in one process (a test) never share channels.

Latched topics (transient local, e.g. ``sim/scene``, ``markers/world``): the last messages
are kept and sent to each client that subscribes later, to that client only, as a ROS
subscriber would get them. The server advertises the ``time`` capability and broadcasts
the run's clock (sim time), at most :data:`TIME_PERIOD` wall seconds apart.
"""

from __future__ import annotations

import collections
import threading
import time
from typing import Iterable

import foxglove
from foxglove.websocket import Capability, ChannelView, Client, ServerListener

from rob1a_bringup.foxglove.errors import FoxgloveError
from rob1a_bringup.foxglove.schemas import MESSAGE_ENCODING, SCHEMA_ENCODING, TopicSchema

__all__ = ["DEFAULT_HOST", "DEFAULT_PORT", "PORT_TRIES", "TIME_PERIOD", "FoxgloveServer", "ServedTopic"]

DEFAULT_HOST = "127.0.0.1"
"""Loopback only unless told otherwise: Foxglove's clients may be remote, the run is not theirs to see."""
DEFAULT_PORT = 8765
"""foxglove_bridge's port, which Foxglove offers first."""
PORT_TRIES = 20
"""Ports tried from the one asked for (it, and the next ones) before giving up."""
TIME_PERIOD = 0.05
"""Wall seconds between two broadcasts of the run's clock."""
MESSAGE_BACKLOG = 1024
"""Messages queued per client before the oldest is dropped."""
LIVE_RATE = 30.0
"""Messages per wall second and topic a live server sends at most (bursts of as many pass):
a fast run makes hundreds per second of each per-tick topic, more than a viewer draws. A
realtime run's topics (20 Hz) pass whole; rare topics (events, log lines, results) too."""
SEND_PERIOD = 1 / 30
"""Wall seconds a live server gathers messages before handing them to the SDK in one go.
Each hand-over after a pause wakes the SDK's sending thread, which cost the caller about
100 us of CPU (measured here: 109 us per message sent alone, 2.5 us each in a batch);
message by message, a client subscribed to everything took a quarter of a fast run's
sim seconds per CPU second (bench/foxglove_cost.py)."""


class ServedTopic:
    """One advertised topic; :meth:`log` sends its CDR bytes to the clients subscribed."""

    __slots__ = ("_channel", "_kept", "_last", "_outbox", "_rate", "_tokens", "subscribers", "topic")

    def __init__(self, channel: foxglove.Channel, topic: str, latched: int, rate: float | None,
                 outbox: list | None) -> None:
        self._channel = channel
        self._outbox = outbox
        self.topic = topic
        self.subscribers = 0
        self._kept: collections.deque[tuple[bytes, int]] | None = (
            collections.deque(maxlen=latched) if latched > 0 else None)
        self._rate = rate
        self._tokens = rate or 0.0
        self._last = time.monotonic()

    @property
    def channel_id(self) -> int:
        return self._channel.id()

    def log(self, data: bytes, log_time_ns: int) -> None:
        """Send one message (nothing to do without a subscriber, but for a latched topic's history)."""
        if self._kept is not None:
            self._kept.append((data, log_time_ns))
        if self.subscribers and (self._rate is None or self._admit()):
            if self._outbox is None:
                self._channel.log(data, log_time=log_time_ns)
            else:
                self._outbox.append((self._channel, data, log_time_ns))

    def _admit(self) -> bool:
        """A token bucket of ``rate`` messages per wall second, bursts of as many."""
        assert self._rate is not None
        now = time.monotonic()
        self._tokens = min(self._rate, self._tokens + (now - self._last) * self._rate)
        self._last = now
        if self._tokens < 1.0:
            return False
        self._tokens -= 1.0
        return True

    def log_all(self, items: Iterable[bytes], log_time_ns: int) -> None:
        """Send several messages of one log time, in order."""
        if self._kept is None and not self.subscribers:
            return
        for data in items:
            self.log(data, log_time_ns)

    def send_history(self, client_id: int) -> None:
        """A latched topic's kept messages, to one client (that just subscribed)."""
        for data, log_time_ns in list(self._kept or ()):   # a copy: the run may append meanwhile
            self._channel.log(data, log_time=log_time_ns, sink_id=client_id)


class _Subscriptions(ServerListener):
    """Counts each channel's subscribers and gives late subscribers the latched history."""

    def __init__(self) -> None:
        self.by_channel: dict[int, ServedTopic] = {}
        self.changed = threading.Event()

    def on_subscribe(self, client: Client, channel: ChannelView) -> None:
        served = self.by_channel.get(channel.id)
        if served is not None:
            served.subscribers += 1
            served.send_history(client.id)
        self.changed.set()

    def on_unsubscribe(self, client: Client, channel: ChannelView) -> None:
        served = self.by_channel.get(channel.id)
        if served is not None:
            served.subscribers = max(0, served.subscribers - 1)
        self.changed.set()


class FoxgloveServer:
    """A Foxglove WebSocket server on ``host:port``, or the next free port (0: any free one).

    ``backlog``: messages queued per client before its oldest is dropped (a replay queues
    its whole bag: nothing lost to a client slower than ``--as-fast``; a live run keeps the
    default, so a stalled client costs it nothing but that queue). ``rate``: messages per wall
    second and topic sent at most (LIVE_RATE; None: all, as a replay does; latched history
    is kept whole either way). ``batched``: messages wait up to SEND_PERIOD and go out
    together, in the order they came, from :meth:`send_due` (the feeder calls it) or
    :meth:`stop`; unbatched, each goes out as it is logged (a replay).
    Raises FoxgloveError when no port can be had or the address is bad. ``url`` is what to
    open in Foxglove; :meth:`advertise` adds a topic (also once clients are connected: they
    are told at once), :meth:`stop` ends it."""

    def __init__(self, host: str = DEFAULT_HOST, port: int = DEFAULT_PORT, *, name: str = "rob1a",
                 tries: int = PORT_TRIES, backlog: int = MESSAGE_BACKLOG, rate: float | None = LIVE_RATE,
                 batched: bool = True) -> None:
        if not 0 <= port <= 65535:
            raise FoxgloveError(f"port must be in 0..65535, got {port}")
        self._context = foxglove.Context()
        self._subscriptions = _Subscriptions()
        self._server = self._bind(host, port, name, tries, backlog)
        shown = f"[{host}]" if ":" in host else host
        self.url = f"ws://{shown}:{self._server.port}"
        self.port = self._server.port
        self._topics: dict[str, ServedTopic] = {}
        self._rate = rate
        self._outbox: list[tuple[foxglove.Channel, bytes, int]] | None = [] if batched else None
        self._last_send = time.monotonic()
        self._clock_ns: int | None = None
        self._last_time = 0.0
        self._stopped = False

    def _bind(self, host: str, port: int, name: str, tries: int, backlog: int) -> foxglove.WebSocketServer:
        last = ""
        for candidate in ([0] if port == 0 else range(port, min(port + max(1, tries), 65536))):
            try:
                return foxglove.start_server(name=name, host=host, port=candidate, context=self._context,
                                             server_listener=self._subscriptions, capabilities=[Capability.Time],
                                             supported_encodings=[MESSAGE_ENCODING],
                                             message_backlog_size=backlog)
            except RuntimeError as exc:
                last = str(exc).removeprefix("FoxgloveError: ")
                if "in use" not in last:
                    break   # a bad address: the next port will not help
        span = f"{port}" if port == 0 or tries <= 1 else f"{port}..{min(port + tries, 65536) - 1}"
        raise FoxgloveError(f"cannot serve Foxglove on {host}:{span}: {last}")

    @property
    def topics(self) -> dict[str, ServedTopic]:
        """The advertised topics, by name."""
        return dict(self._topics)

    def advertise(self, topic: str, schema: TopicSchema, *, latched: int = 0) -> ServedTopic:
        """The channel of ``topic`` (made on first call): CDR messages of ``schema``;
        ``latched``: how many of its last messages a late subscriber gets."""
        served = self._topics.get(topic)
        if served is None:
            channel = foxglove.Channel(topic, message_encoding=MESSAGE_ENCODING, context=self._context,
                                       schema=foxglove.Schema(name=schema.name, encoding=SCHEMA_ENCODING,
                                                              data=schema.definition.encode()))
            served = self._topics[topic] = ServedTopic(channel, topic, latched, self._rate, self._outbox)
            self._subscriptions.by_channel[served.channel_id] = served
        return served

    def subscribed(self) -> set[str]:
        """The topics at least one client subscribes to now."""
        return {t for t, s in self._topics.items() if s.subscribers}

    def wait_for_subscriptions(self, timeout: float) -> bool:
        """Until a client subscribes or unsubscribes (True), or ``timeout`` wall seconds (False)."""
        changed = self._subscriptions.changed.wait(timeout)
        self._subscriptions.changed.clear()
        return changed

    def broadcast_time(self, time_ns: int, *, force: bool = False) -> None:
        """Tell the clients the run's clock (at most every TIME_PERIOD wall seconds, unless
        ``force``; batched: with the next batch of messages)."""
        if self._outbox is not None and not force:
            self._clock_ns = time_ns
            return
        now = time.monotonic()
        if self._stopped or (not force and now - self._last_time < TIME_PERIOD):
            return
        self._last_time = now
        self._server.broadcast_time(time_ns)

    def send_due(self, *, force: bool = False) -> None:
        """Hand the gathered messages to the SDK once SEND_PERIOD has passed (or ``force``)."""
        outbox = self._outbox
        now = time.monotonic()
        if outbox is None or self._stopped or (not force and now - self._last_send < SEND_PERIOD):
            return
        self._last_send = now
        batch = outbox[:]
        outbox.clear()
        for channel, data, log_time_ns in batch:
            channel.log(data, log_time=log_time_ns)
        if self._clock_ns is not None:
            self._server.broadcast_time(self._clock_ns)
            self._clock_ns = None

    def stop(self) -> None:
        """Send what waits, close every client's connection and stop serving (idempotent)."""
        if not self._stopped:
            self.send_due(force=True)
            self._stopped = True
            self._server.stop()
