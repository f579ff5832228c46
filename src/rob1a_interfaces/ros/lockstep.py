"""The lockstep roles on ROS topics: one thin adapter per role of :mod:`rob1a_interfaces.lockstep`.

- :class:`ServerEndpoint`: the sim's side (publishes ``lockstep/tick``, takes ``lockstep/ack``).
- :class:`RelayEndpoint`: a node in the middle (takes ``lockstep/tick``, publishes its held
  outputs and ``filters/tick`` once a tick is complete).
- :class:`ParticipantEndpoint`: a node that must be waited for (takes the tick sources and
  its inputs, tells its owner when a tick is complete, publishes the owner's acks).

Tick and ack messages are ``std_msgs/Header`` taken and sent as serialized bytes (see
:mod:`rob1a_interfaces.ros.serialized`). Every refusal (another run's tick, a malformed
ack, an unknown participant) is logged once per reason, never raised: nothing a topic
carries can stop a node.
"""

from __future__ import annotations

import functools
from typing import Any, Callable, Iterable, Sequence

from rclpy.node import Node
from rclpy.publisher import Publisher
from rclpy.qos import QoSProfile
from std_msgs.msg import Header

from rob1a_interfaces import topics
from rob1a_interfaces.lockstep import (
    LockstepParticipant,
    LockstepRelay,
    LockstepServer,
    RunIdentity,
    TickEvent,
)
from rob1a_interfaces.ros import local_delivery, qos
from rob1a_interfaces.ros.node_log import NodeLog
from rob1a_interfaces.ros.serialized import decode_header, encode_header, header_stamp_ns

__all__ = ["ParticipantEndpoint", "RelayEndpoint", "ServerEndpoint"]


class _Warnings:
    """Log each distinct warning once."""

    def __init__(self, node: Node) -> None:
        self.log = NodeLog(node.get_logger())
        self._seen: set[str] = set()

    def once(self, key: str, text: str) -> None:
        if key not in self._seen and len(self._seen) < 64:
            self._seen.add(key)
            self.log.warning(text)


def _foreign_warning(warnings: _Warnings, run: RunIdentity, topic: str) -> None:
    if run.foreign:
        other = run.foreign[-1]
        warnings.once(f"foreign-{other}", f"ignored {topic} of another run ({other!r}): this node is in run "
                      f"{run.run_id!r}; is a second simulator running on this ROS domain?")


class ServerEndpoint:
    """The sim's lockstep topics. ``on_ack`` is called after each accepted ack (fast mode
    steps as soon as the last one came)."""

    def __init__(self, node: Node, core: LockstepServer, on_ack: Callable[[], None] | None = None) -> None:
        self.core = core
        self._on_ack_accepted = on_ack
        self._warnings = _Warnings(node)
        self.publisher = local_delivery.create_publisher(node, Header, topics.LOCKSTEP_TICK, qos.LOCKSTEP)
        local_delivery.create_subscription(node, Header, topics.LOCKSTEP_ACK, self._on_ack, qos.LOCKSTEP, raw=True)

    def tick_message(self, stamp_ns: int, index: int, topic_text: str) -> bytes:
        """The serialized tick of ``stamp_ns`` (``topic_text`` as for LockstepServer.manifest)."""
        return encode_header(stamp_ns, self.core.manifest(index, topic_text))

    def _on_ack(self, data: bytes) -> None:
        try:
            stamp, text = decode_header(data)
        except (ValueError, IndexError, UnicodeDecodeError) as exc:
            self._warnings.once("undecodable", f"ignored an undecodable lockstep ack ({exc})")
            return
        reason = self.core.take_ack(stamp, text)
        if reason is not None:
            self._warnings.once(reason, reason)
        elif self._on_ack_accepted is not None:
            self._on_ack_accepted()


class RelayEndpoint:
    """A relay's lockstep topics: held outputs go out, then ``filters/tick``, once the sim's
    tick and every announced input arrived. ``inputs`` are the relative input topics."""

    def __init__(self, node: Node, inputs: Iterable[str], *, run_id: str = "",
                 tick_topic: str = topics.FILTERS_TICK) -> None:
        self._node = node
        self._warnings = _Warnings(node)
        source = node.resolve_topic_name(topics.LOCKSTEP_TICK)
        self.core: LockstepRelay[tuple[Publisher, bytes]] = LockstepRelay(
            source=source, inputs=[node.resolve_topic_name(t) for t in inputs], run=RunIdentity(run_id))
        self._tick_pub = local_delivery.create_publisher(node, Header, tick_topic, qos.LOCKSTEP)
        self._topic_names: dict[Publisher, str] = {}
        local_delivery.create_subscription(node, Header, topics.LOCKSTEP_TICK, self._on_tick, qos.LOCKSTEP, raw=True)

    def output(self, input_topic: str, stamp_ns: int, publisher: Publisher, data: bytes) -> None:
        """``data`` (for ``publisher``) was made from the input of tick ``stamp_ns`` on the
        resolved ``input_topic``: publish it with its tick, or at once if that tick is over."""
        topic = self._topic_names.get(publisher)
        if topic is None:  # asked of rclpy once per publisher, not once per message
            topic = self._topic_names[publisher] = publisher.topic_name
        held = self.core.hold(input_topic, stamp_ns, topic, (publisher, data))
        if held is None:
            publisher.publish(data)
            return
        if self.core.overflows:
            self._warnings.log.warning(
                "lockstep is on but no lockstep/tick completes: is the simulator in lockstep? "
                "(start this node with -p lockstep:=false otherwise)", every=10.0, key="overflow")
        if held:
            self._release()

    def _on_tick(self, data: bytes) -> None:
        stamp, text = decode_header(data)
        event = self.core.take_tick(stamp, text)
        if event is TickEvent.NEW:
            self._release()
        elif event is TickEvent.REPEATED:
            last = self.core.last_release
            assert last is not None
            for _, (publisher, out) in last.outputs:
                publisher.publish(out)
            self._tick_pub.publish(encode_header(last.stamp_ns, last.manifest))
        elif event is TickEvent.FOREIGN:
            _foreign_warning(self._warnings, self.core.run, topics.LOCKSTEP_TICK)
        elif event is TickEvent.MALFORMED:
            self._warnings.once("malformed", f"ignored a malformed lockstep tick: {text!r}")

    def _release(self) -> None:
        while (release := self.core.pop_release()) is not None:
            for _, (publisher, out) in release.outputs:
                publisher.publish(out)
            self._tick_pub.publish(encode_header(release.stamp_ns, release.manifest))


class ParticipantEndpoint:
    """A participant's lockstep topics.

    ``on_complete(stamp_ns)`` is called once per complete tick, oldest first; it returns
    True to be given the next complete tick at once, False to pause (the owner calls
    :meth:`resume` later, e.g. after a paced wait). The owner acknowledges each tick with
    :meth:`ack` and sends its commands with :meth:`send_command`. Inputs are registered
    with :meth:`subscribe` (the subscription reports each message's stamp) or reported
    with :meth:`input`."""

    def __init__(self, node: Node, *, participant: str, on_complete: Callable[[int], bool],
                 sources: Sequence[str] = (topics.LOCKSTEP_TICK,), run_id: str = "",
                 period_ns: int | None = None, command_publisher: Publisher | None = None) -> None:
        self._node = node
        self._warnings = _Warnings(node)
        self._on_complete = on_complete
        self._inputs: list[str] = []
        self._sources = [node.resolve_topic_name(t) for t in sources]
        self._sources_given = tuple(sources)
        self.core = LockstepParticipant(participant=participant, sources=self._sources, inputs=(),
                                        run=RunIdentity(run_id), period_ns=period_ns)
        self._paused = False
        self._ack_pub = local_delivery.create_publisher(node, Header, topics.LOCKSTEP_ACK, qos.LOCKSTEP)
        self._command_pub = command_publisher
        self._started = False

    def subscribe(self, msg_type: Any, topic: str, callback: Callable[[Any], bool | None],
                  qos_profile: QoSProfile = qos.SENSOR, *, raw: bool = False) -> Any:
        """A subscription whose messages are inputs of the tick their stamp names; the
        callback gets the message (or its bytes with ``raw``) before the tick may complete,
        and returns False for a message it refuses (which then completes nothing)."""
        if self._started:
            raise RuntimeError("subscribe every input before start()")
        holder: list[str] = []

        def on_message(msg: Any) -> None:
            if callback(msg) is False:  # refused: not an input of its tick
                return
            if raw:
                stamp_ns = header_stamp_ns(msg)
            else:
                stamp = msg.header.stamp
                stamp_ns = stamp.sec * 1_000_000_000 + stamp.nanosec
            if self.core.take_input(holder[0], stamp_ns):
                self._run()

        sub = local_delivery.create_subscription(self._node, msg_type, topic, on_message, qos_profile, raw=raw)
        holder.append(sub.topic_name)
        self._inputs.append(sub.topic_name)
        return sub

    def start(self) -> None:
        """Begin listening to the tick sources (after every input is subscribed)."""
        if self._started:
            return
        self._started = True
        run = self.core.run
        self.core = LockstepParticipant(participant=self.core.participant, sources=self._sources,
                                        inputs=self._inputs, run=run, period_ns=self.core.period_ns)
        for given, resolved in zip(self._sources_given, self._sources):
            local_delivery.create_subscription(self._node, Header, given, functools.partial(self._on_tick, resolved),
                                               qos.LOCKSTEP, raw=True)

    @property
    def inputs(self) -> tuple[str, ...]:
        """The resolved input topics."""
        return tuple(self._inputs)

    def input(self, topic: str, stamp_ns: int) -> None:
        """An input message of the resolved ``topic`` stamped ``stamp_ns`` arrived."""
        if self.core.take_input(topic, stamp_ns):
            self._run()

    def _on_tick(self, source: str, data: bytes) -> None:
        stamp, text = decode_header(data)
        event = self.core.take_tick(source, stamp, text)
        if event is TickEvent.NEW:
            self._run()
        elif event is TickEvent.REPEATED:
            last = self.core.last_ack
            assert last is not None
            self._ack_pub.publish(encode_header(last[0], last[1]))  # the tick was re-sent: answer again
        elif event is TickEvent.FOREIGN:
            _foreign_warning(self._warnings, self.core.run, source)
        elif event is TickEvent.MALFORMED:
            self._warnings.once(f"malformed-{source}", f"ignored a malformed tick on {source}: {text!r}")

    def _run(self) -> None:
        core = self.core
        while not self._paused and (stamp := core.pop_complete()) is not None:
            if not self._on_complete(stamp):
                self._paused = True

    def resume(self) -> None:
        """Go on with the complete ticks after a pause."""
        self._paused = False
        self._run()

    def send_command(self, data: Any) -> None:
        """Publish one ``cmd_vel`` (a message or its bytes) and count it for the next ack."""
        assert self._command_pub is not None, "no command publisher given"
        self._command_pub.publish(data)
        self.core.command_sent()

    def ack(self, stamp_ns: int) -> None:
        """Acknowledge tick ``stamp_ns`` with the commands sent so far."""
        self._ack_pub.publish(encode_header(stamp_ns, self.core.ack_text(stamp_ns)))
