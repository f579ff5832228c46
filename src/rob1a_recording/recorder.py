"""RecorderNode: ``ros2 bag record`` for rob1a, as a node you can spin in-process.

Discovers topics every ``discovery_period`` wall seconds (``get_topic_names_and_types``, as
``ros2 bag record -a`` does) or waits for the listed ``topics``, subscribes with
``raw=True`` (the callback receives the CDR bytes as published, which are stored as they
are) and a QoS from :mod:`rob1a_interfaces.ros.qos` adapted to the publishers (transient
local when every publisher is, best effort when one is). Log time of a message = its
receive time: in sim time (``use_sim_time``, the default here) the latest ``/clock``
value received, else the wall clock. In sim time each topic's messages are written in the
order received, and before each ``/clock`` everything received since the last one: a
subscription's callback only appends the bytes to that topic's inbox (``list.append``,
no Python code per message), and the clock callback hands the inboxes to the bag stamped
with the clock they arrived under. Messages of different topics with the same log time
may thus be in another order than they came in (DDS gives no order between topics anyway).

The bag is written by :class:`~rob1a_recording.bag_writer.BagWriter`: a killed
recorder loses at most ``flush_period`` wall seconds; ``close()`` (also called by
``destroy_node()``) finishes it. Standalone: ``rob1a record --output DIR`` or
``python -m rob1a_recording.recorder_node --ros-args -p output:=DIR``; Ctrl-C and
SIGTERM close the bag cleanly (:mod:`rob1a_recording.recorder_main`). Import it from
:mod:`rob1a_recording.recorder_node`, the recorder's public module.

The node's parts, one job each: its parameters (:mod:`~rob1a_recording.recorder_params`),
the QoS it subscribes with (:mod:`~rob1a_recording.recorder_qos`), the sim-time stamping
(:mod:`~rob1a_recording.sim_time_inbox`) and the lockstep start gate
(:mod:`~rob1a_recording.start_gate`); here only discovery, subscriptions and wiring.
"""

from __future__ import annotations

import datetime as _dt
import importlib
import time
from pathlib import Path
from typing import Any, Mapping, Sequence

from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.parameter import Parameter

from rob1a_recording.bag_writer import RUN_METADATA, BagWriter
from rob1a_recording.msgdefs import message_definition
from rob1a_recording.recorder_options import RecorderOptions
from rob1a_recording.recorder_params import LIST_PARAMETERS, PARAMETERS, declare_string_lists, default_output
from rob1a_recording.recorder_qos import latched_depth, qos_dict, subscription_qos
from rob1a_recording.recorder_tap import RecordingTap
from rob1a_recording.sim_time_inbox import SimTimeInbox
from rob1a_recording.start_gate import START_REPORT_AFTER, start_blockers
from rob1a_interfaces import topics as topic_names
from rob1a_interfaces.ros import local_delivery, qos
from rob1a_interfaces.lockstep import LockstepParticipant, RunIdentity, TickEvent, parse_manifest
from rob1a_interfaces.ros.node_log import NodeLog
from rob1a_interfaces.ros.params import ParameterError, declare_parameters
from rob1a_interfaces.ros.serialized import decode_header, encode_header

__all__ = ["PRE_CLOCK_WAIT", "PRE_CLOCK_WAIT_SUBSCRIBED", "RecorderNode"]

PRE_CLOCK_WAIT = 0.5
"""Wall seconds messages wait for the first /clock (sim time) before being logged at 0..."""

PRE_CLOCK_WAIT_SUBSCRIBED = 5.0
"""...or this long once a /clock publisher was found (its subscription may match later
than the others' on a busy machine)."""


def _is_hidden(topic: str) -> bool:
    return any(part.startswith("_") for part in topic.split("/") if part)


def _add_options(overrides: list[Parameter], options: RecorderOptions) -> set[str]:
    """Append a Parameter to ``overrides`` for each option given whose parameter is not in
    them already (``parameter_overrides`` win); returns the names of the parameters set."""
    given: set[str] = {str(p.name) for p in overrides}
    for name, value in options.parameter_values().items():
        if value is not None and name not in given:
            overrides.append(Parameter(name, value=value))
            given.add(name)
    return given


def _message_class(msgtype: str):
    pkg, kind, name = msgtype.split("/")
    return getattr(importlib.import_module(f"{pkg}.{kind}"), name)


class RecorderNode(Node):
    """Records topics into a rosbag2 MCAP bag.

    ``options`` (:class:`~rob1a_recording.recorder_options.RecorderOptions`) say what to
    record, where and how; each sets a parameter (see :data:`PARAMETERS`) that
    ``parameter_overrides`` does not set already. Other keyword arguments go to
    :class:`rclpy.node.Node` (``context``, ``parameter_overrides``, ``namespace``...).
    ``taps`` (:class:`~rob1a_recording.recorder_tap.RecordingTap`) see every message as the
    bag gets it.
    """

    def __init__(self, options: RecorderOptions | None = None, *, node_name: str = "recorder",
                 taps: Sequence[RecordingTap] = (), **kwargs: Any) -> None:
        overrides = list(kwargs.pop("parameter_overrides", None) or [])
        given = _add_options(overrides, options or RecorderOptions())
        super().__init__(node_name, parameter_overrides=overrides, **kwargs)
        self._log = NodeLog(self.get_logger())   # what timer and graph callbacks log: one call site per severity
        # Every node of the stack runs on the sim's /clock; so does the recorder's log time,
        # unless use_sim_time:=false is given. The recorder reads /clock itself (its raw
        # subscription records it too), so the node's own clock is not switched to sim time:
        # rclpy's time source would subscribe /clock a second time, one more delivery per tick.
        given_sim_time = self._parameter_overrides.get("use_sim_time")  # -p or parameter_overrides
        self._sim_time = True if given_sim_time is None else bool(given_sim_time.value)
        p = declare_parameters(self, PARAMETERS)
        p.update(declare_string_lists(self, LIST_PARAMETERS))
        self._selected = self._selection(p["topics"], p["all"], all_given="all" in given)
        self.bag_path = Path(p["output"] or default_output())
        self._bag = BagWriter(self.bag_path, flush_period=p["flush_period"], compression=p["compression"],
                              run_metadata=self._bag_metadata(p["run_metadata"]))
        # Sim time: messages that arrive before the first /clock (latched history, a sim
        # running already) wait for it and take its time, so the bag starts at the first
        # clock, not at 0. Without a clock for PRE_CLOCK_WAIT wall seconds they go out at 0.
        self._taps = tuple(taps)
        # Without taps the inbox writes to the bag directly: no extra call per tick.
        self._inbox = SimTimeInbox(self._write_grouped if self._taps else self._bag.write_grouped,
                                   sim_time=self._sim_time)
        self._clock_topic = self.resolve_topic_name(topic_names.CLOCK)
        self._subscriptions_by_topic: dict[str, Any] = {}
        self._channel_of: dict[str, int] = {}
        self._skipped: set[str] = set()
        self._closed = False
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._discovery_timer = self.create_timer(p["discovery_period"], self.discover, clock=steady)
        self._flush_timer = self.create_timer(p["flush_period"] / 2, self._on_flush_timer, clock=steady)
        self._join_lockstep(p)
        self.get_logger().info(
            f"recording {'every topic' if self._selected is None else ', '.join(sorted(self._selected))} to "
            f"{self.bag_path} "
            f"({'sim' if self._sim_time else 'wall'} time)"
            + (f", lockstep participant {self._participant!r}" if self._participant else ""))
        self.discover()

    def _selection(self, topics: list[str] | None, record_all: bool, *, all_given: bool) -> set[str] | None:
        """The resolved names of the topics to record; None: every topic. Given topics
        mean all:=false unless ``all`` was given too, which is then an error."""
        selected = [t for t in (topics or []) if t]
        if selected and not all_given:
            record_all = False
        if selected and record_all:
            raise ParameterError("parameters 'all' and 'topics': all:=true records every topic; drop one of them")
        if not selected and not record_all:
            raise ParameterError("parameter 'topics': all:=false needs the list of topics to record")
        return None if record_all else {self.resolve_topic_name(t) for t in selected}

    def _bag_metadata(self, items: list[str] | None) -> dict[str, str]:
        """The bag's run metadata: who recorded it, when, on which clock, and the given key=value pairs."""
        meta = {"recorded_by": "rob1a recorder",
                "recording_started": _dt.datetime.now().astimezone().isoformat(timespec="seconds"),
                "time_source": "sim (/clock)" if self._sim_time else "wall clock"}
        for item in items or []:
            key, value = item.split("=", 1)
            meta[key.strip()] = value.strip()
        return meta

    def _join_lockstep(self, p: Mapping[str, Any]) -> None:
        """The start gate's state, and as a lockstep participant the tick subscription and ack publisher."""
        self._participant = p["lockstep_participant"]
        self._start_only = p["lockstep_start_only"]
        self._wait_for_nodes = p["wait_for_nodes"]
        self._started = False
        self._last_new_topic = time.monotonic()
        self._created = time.monotonic()
        self._slow_start_reported = False
        if not self._participant:
            return
        from std_msgs.msg import Header

        self._tick_topic = self.resolve_topic_name(topic_names.LOCKSTEP_TICK)
        self._lockstep = LockstepParticipant(participant=self._participant, sources=[self._tick_topic],
                                             inputs=(), run=RunIdentity(p["run_id"]))
        # Made before the sim: its acks are in-process only where no learner's node acks too.
        self._ack_pub = local_delivery.create_publisher(self, Header, topic_names.LOCKSTEP_ACK, qos.LOCKSTEP,
                                                        shared=True)
        self._tick_sub = local_delivery.create_subscription(self, Header, topic_names.LOCKSTEP_TICK,
                                                            self._on_lockstep_tick, qos.LOCKSTEP, raw=True)

    # -- discovery ------------------------------------------------------------------------

    def _wanted(self, topic: str) -> bool:
        if self._selected is not None:
            return topic in self._selected
        return not _is_hidden(topic)

    def discover(self) -> None:
        """Subscribe to every wanted topic that has a publisher and no subscription yet."""
        if self._closed:
            return
        for topic, types in self.get_topic_names_and_types():
            if topic in self._subscriptions_by_topic or topic in self._skipped:
                continue
            record = self._wanted(topic)
            timekeeping = self._sim_time and topic == self._clock_topic
            if not (record or timekeeping):
                continue
            infos = self.get_publishers_info_by_topic(topic)
            if not infos:
                continue  # only subscribers so far: wait for a publisher to learn its QoS
            self._subscribe(topic, types, infos, record)

    def _on_lockstep_tick(self, data: bytes) -> None:
        """Acknowledge a sim tick; the first one only once every topic is subscribed and matched.
        With ``lockstep_start_only`` (the default) only the first one.

        Until then the sim keeps re-sending tick 0, so whatever the start-up order of the
        processes, the bag holds the run from its first tick."""
        if self._closed or (self._started and self._start_only):
            return
        stamp, text = decode_header(data)
        if self._lockstep.take_tick(self._tick_topic, stamp, text) in (TickEvent.FOREIGN, TickEvent.MALFORMED):
            return
        self._lockstep.pop_complete()  # no inputs: the tick is complete as it comes
        if not self._started:
            self.discover()
            held = self._inbox.held_channels()
            subscribed = {t: sub.get_publisher_count() for t, sub in self._subscriptions_by_topic.items()}
            blockers = start_blockers(
                announced=[t for t in parse_manifest(text).topics if self._wanted(t)],
                subscribed=subscribed, recorded=self.counts(),
                held={t for t, c in self._channel_of.items() if c in held},
                settled_for=time.monotonic() - self._last_new_topic, nodes_waiting=self._nodes_waiting(),
                published={t for t, count in subscribed.items() if count or self.count_publishers(t)})
            if blockers:
                self._report_slow_start(blockers)
                return
            self._started = True
        self._ack_pub.publish(encode_header(stamp, self._lockstep.ack_text(stamp)))  # it sends no cmd_vel
        if self._start_only:
            # Started: from now on the sim does not wait for us (lockstep_start_participants).
            if self._tick_sub is not None:
                self.destroy_subscription(self._tick_sub)
            self._tick_sub = None

    def _nodes_waiting(self) -> str:
        """What an awaited node (``wait_for_nodes``) still lacks: not in the graph yet, or a
        wanted topic it publishes not subscribed yet ("" when none). The sim's tick names only
        the sim's topics; without this a controller in another process, discovered a little
        late, would be missing from the bag (and from the run's monitor)."""
        if not self._wait_for_nodes:
            return ""
        present = dict(self.get_node_names_and_namespaces())
        for name in self._wait_for_nodes:
            if name not in present:
                return f"node {name} not discovered"
            try:
                published = self.get_publisher_names_and_types_by_node(name, present[name])
            except Exception:  # left the graph in between
                return f"node {name} not discovered"
            for topic, _ in published:
                if self._wanted(topic) and topic not in self._subscriptions_by_topic:
                    return f"{topic} of node {name} not subscribed"
        return ""

    def _report_slow_start(self, blockers: list[str]) -> None:
        """Say once, after START_REPORT_AFTER, what the start still waits for: a start-up that
        hangs names its cause instead of running silently into the wall limit."""
        if self._slow_start_reported or time.monotonic() - self._created < START_REPORT_AFTER:
            return
        self._slow_start_reported = True
        self._log.warning(f"the run has not started after {START_REPORT_AFTER:g} s: the recorder "
                                  f"waits for {'; '.join(blockers)}")

    def _subscribe(self, topic: str, types: list[str], infos: list, record: bool) -> None:
        msgtype = types[0]
        if len(types) > 1:
            self._log.warning(f"{topic} has several types {types}: recording {msgtype}")
        try:
            cls = _message_class(msgtype)
            msgdef, store_hash = message_definition(msgtype, cls)
        except Exception as exc:  # unknown package, no definition
            self._log.warning(f"not recording {topic}: type {msgtype} unavailable ({exc})")
            self._skipped.add(topic)
            return
        offered = [i.qos_profile for i in infos]
        endpoint_hash = str(infos[0].topic_type_hash)
        type_hash = endpoint_hash if endpoint_hash.startswith("RIHS01_") else store_hash
        channel = None
        if record:
            channel = self._bag.add_topic(topic, msgtype, msgdef=msgdef, type_hash=type_hash,
                                          offered_qos_profiles=[qos_dict(q) for q in offered])
            self._channel_of[topic] = channel
            keep = latched_depth(offered)
            self._tell_taps(lambda tap: tap.topic_added(channel, topic, msgtype, msgdef, latched=keep))
        if topic == self._clock_topic and self._sim_time:
            callback = self._clock_callback(channel)
        else:
            assert channel is not None  # not the clock: recorded
            callback = self._callback(channel)
        # A topic published in this process is received from its queue (speed_layers: local_delivery),
        # through the same callback: the bag and the taps get the same bytes at the same times.
        self._subscriptions_by_topic[topic] = local_delivery.create_subscription(
            self, cls, topic, callback, subscription_qos(offered), raw=True)
        # A lockstep recorder waits SETTLE_TIME after the last new subscription, whoever made it.
        self._last_new_topic = time.monotonic()
        if record:
            self._log.debug(f"recording {topic} ({msgtype})")

    def _callback(self, channel: int):
        if self._sim_time:
            # The bytes wait in the topic's inbox for the next /clock (see the module doc):
            # a builtin method as the callback, so a message costs no Python frame here.
            return self._inbox.sink(channel)
        write = self._bag.write

        def on_message(data: bytes) -> None:
            now = time.time_ns()
            write(channel, now, data)
            if self._taps:
                self._tell_taps(lambda tap: tap.messages(now, ((channel, (data,)),)))
        return on_message

    def _write_grouped(self, log_time_ns: int, groups: Sequence[tuple[int, list[bytes]]]) -> None:
        """The bag's batch write, then the taps' (sim time, with taps)."""
        self._bag.write_grouped(log_time_ns, groups)
        self._tell_taps(lambda tap: tap.messages(log_time_ns, groups))

    def _tell_taps(self, call) -> None:
        for tap in self._taps:
            try:
                call(tap)
            except Exception as exc:  # a tap's bug must not cost the bag anything
                self._log.warning(f"recording tap {type(tap).__name__} failed: {type(exc).__name__}: {exc}",
                                  every=5.0, key="tap")

    def _clock_callback(self, channel: int | None):
        return lambda data: self._inbox.on_clock(data, channel)

    def _on_flush_timer(self) -> None:
        self._inbox.release_current()  # a flush must hold what was received
        wait = PRE_CLOCK_WAIT_SUBSCRIBED if self._clock_topic in self._subscriptions_by_topic else PRE_CLOCK_WAIT
        # A lockstep participant knows a sim is coming (the run cannot start without its
        # ack): it holds early messages for the first /clock however long that takes.
        if not self._participant and self._inbox.held_for(time.monotonic()) >= wait:
            self._log.warning(f"no /clock after {wait:g} s: logging at time 0 until one comes "
                                      "(record with use_sim_time:=false for wall-clock times)")
            self._inbox.give_up_waiting()
        self._bag.flush_if_due()

    # -- state and shutdown --------------------------------------------------------------

    @property
    def recorded_topics(self) -> list[str]:
        """Topics being recorded (in the order they were found)."""
        return [t.name for t in self._bag.topics]

    def counts(self) -> dict[str, int]:
        """Messages recorded so far, per topic (not those still waiting for a first /clock)."""
        self._inbox.release_current()
        return self._bag.counts()

    @property
    def message_count(self) -> int:
        self._inbox.release_current()
        return self._bag.message_count

    @property
    def closed(self) -> bool:
        return self._closed

    def set_run_metadata(self, **values: Any) -> None:
        """Add run metadata (scene, seed...) now: written at once, kept even by a killed bag."""
        self._bag.add_metadata(RUN_METADATA, values)

    def close(self) -> dict[str, Any] | None:
        """Stop recording and finish the bag (summary, footer, metadata.yaml); idempotent.

        Returns the rosbag2 bagfile information, None if it was closed already."""
        if self._closed:
            return None
        self._closed = True
        for timer in (self._discovery_timer, self._flush_timer):
            timer.cancel()
        for sub in self._subscriptions_by_topic.values():
            local_delivery.destroy_subscription(self, sub)
        self._subscriptions_by_topic.clear()
        self._inbox.release(self._inbox.clock_ns or 0)
        return self._bag.close()

    def destroy_node(self) -> None:
        self.close()
        super().destroy_node()

