"""TopicRelayNode: every topic of a ROS graph to the Foxglove server (``rob1a foxglove``).

For a stack started by hand (or in other processes): it discovers topics once a second
(``get_topic_names_and_types``, as the recorder and ``ros2 bag record -a`` do), subscribes
to each with ``raw=True`` (the CDR bytes as published, relayed as they are) and a QoS
adapted to the publishers (rob1a_recording's, transient local when every publisher is),
and advertises it when it appears. Log time: the latest ``/clock`` (sim time) once one
came, else the wall clock. A run in this process feeds the server from its recorder
instead (:mod:`.tap`): a second subscription per topic costs the run a delivery per message.
"""

from __future__ import annotations

import time
from typing import Any

from rclpy.clock import Clock, ClockType
from rclpy.node import Node

from rob1a_bringup.foxglove.errors import FoxgloveError
from rob1a_bringup.foxglove.schemas import message_class, topic_schema
from rob1a_bringup.foxglove.server import SEND_PERIOD, FoxgloveServer, ServedTopic
from rob1a_interfaces.ros.node_log import NodeLog
from rob1a_recording.recorder_node import clock_stamp_ns, latched_depth, subscription_qos

__all__ = ["DISCOVERY_PERIOD", "TopicRelayNode", "serve_live"]

DISCOVERY_PERIOD = 1.0
"""Wall seconds between two looks for new topics."""


def _hidden(topic: str) -> bool:
    return any(part.startswith("_") for part in topic.split("/") if part)


class TopicRelayNode(Node):
    """Relays every (non-hidden) topic of its context's domain to ``server``."""

    def __init__(self, server: FoxgloveServer, **kwargs: Any) -> None:
        super().__init__(kwargs.pop("node_name", "foxglove"), **kwargs)
        self._server = server
        self._log = NodeLog(self.get_logger())
        self._subscribed: dict[str, Any] = {}
        self._skipped: set[str] = set()
        self.clock_ns: int | None = None
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(DISCOVERY_PERIOD, self.discover, clock=steady)
        self.create_timer(SEND_PERIOD, server.send_due, clock=steady)   # what waits goes out in batches
        self.discover()

    def discover(self) -> None:
        """Subscribe to each topic with a publisher and no subscription yet."""
        own = self.get_name()
        for topic, types in self.get_topic_names_and_types():
            if topic in self._subscribed or topic in self._skipped or _hidden(topic):
                continue
            infos = [i for i in self.get_publishers_info_by_topic(topic) if i.node_name != own]
            if infos:
                self._relay(topic, types[0], [i.qos_profile for i in infos])

    def _relay(self, topic: str, msgtype: str, offered: list) -> None:
        cls = message_class(msgtype)   # what rclpy subscribes with
        try:
            if cls is None:
                raise FoxgloveError(f"type {msgtype} is not installed here")
            schema = topic_schema(msgtype)
        except FoxgloveError as exc:
            self._skipped.add(topic)
            self._log.warning(f"foxglove: not relaying {topic}: {exc}")
            return
        served = self._server.advertise(topic, schema, latched=latched_depth(offered))
        callback = self._on_clock(served) if topic == "/clock" else self._on_message(served)
        self._subscribed[topic] = self.create_subscription(cls, topic, callback, subscription_qos(offered), raw=True)

    def _now(self) -> int:
        return self.clock_ns if self.clock_ns is not None else time.time_ns()

    def _on_message(self, served: ServedTopic):
        def relay(data: bytes) -> None:
            served.log(data, self._now())
        return relay

    def _on_clock(self, served: ServedTopic):
        def relay(data: bytes) -> None:
            stamp = clock_stamp_ns(data)
            if stamp is not None:
                self.clock_ns = stamp
                self._server.broadcast_time(stamp)
            served.log(data, self._now())
        return relay


def serve_live(server: FoxgloveServer) -> None:
    """Relay the graph of this process's ROS domain to ``server`` until Ctrl-C (KeyboardInterrupt) or shutdown."""
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import ExternalShutdownException
    from rclpy.signals import SignalHandlerOptions

    from rob1a_interfaces.ros.entry import events_executor

    context = Context()
    rclpy.init(args=[], context=context, signal_handler_options=SignalHandlerOptions.NO)
    executor = events_executor(context=context)
    node = TopicRelayNode(server, context=context)
    executor.add_node(node)
    try:
        while context.ok():
            executor.spin_once(timeout_sec=0.1)
    except ExternalShutdownException:
        pass
    finally:
        executor.remove_node(node)
        node.destroy_node()
        executor.shutdown()
        context.try_shutdown()
