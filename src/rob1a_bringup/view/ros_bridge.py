"""ViewBridgeNode: subscribes what a running stack publishes and folds it into a ViewState.

Thin: it only subscribes (with the QoS the publishers use, latched topics latched; from
the run's in-process queue when it runs in the run's own process, ``rob1a run --view``: a
DDS reader there fell behind a run whose ticks go round in-process, local_delivery) and
hands the messages to :class:`~rob1a_bringup.view.live_feed.LiveFeed`: the frequent ones
raw, into its inboxes, the rare ones as messages. Sonar topics are
found in the scene description (``sim/scene``) and, for a sim that does not publish one,
in the ROS graph once a second.
"""

from __future__ import annotations

import functools
import time
from typing import Any, Callable

from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import OccupancyGrid, Odometry
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Range
from std_msgs.msg import String

from rob1a_bringup.view.live_feed import LiveFeed
from rob1a_interfaces import topics
from rob1a_interfaces.ros import local_delivery, qos
from rob1a_interfaces.ros.node_log import NodeLog

__all__ = ["ViewBridgeNode"]

MAP_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
"""As map servers and mappers publish (latched); a volatile publisher matches it too."""


class ViewBridgeNode(Node):
    """Feeds a :class:`LiveFeed` from the stack's topics (sim, control, mapper)."""

    def __init__(self, feed: LiveFeed, **kwargs: Any) -> None:
        super().__init__(kwargs.pop("node_name", "view"), **kwargs)
        self._log = NodeLog(self.get_logger())
        self._feed = feed
        self._sonar_topics: set[str] = set()
        # Frequent topics: raw bytes into the feed's inboxes (see live_feed); the others folded.
        self._raw(Clock, topics.CLOCK, qos.CLOCK)
        self._raw(PoseStamped, topics.GROUND_TRUTH, qos.SENSOR, keep_all=True)
        self._raw(Odometry, topics.ODOM, qos.SENSOR)
        plan = [
            (DiagnosticStatus, topics.SIM_MARKS, qos.STATUS), (String, topics.SIM_EVENTS, qos.EVENTS),
            (String, topics.CONTROL_STATE, qos.STATUS), (String, topics.CONTROL_RESULT, qos.STATUS),
            (String, topics.SIM_SCENE, qos.STATUS), (OccupancyGrid, topics.MAP, MAP_QOS),
        ]
        for msg_type, topic, profile in plan:
            local_delivery.create_subscription(self, msg_type, topic, self._receiver(topic), profile)
        self.create_timer(1.0, self._discover_sonars)
        # Without a tab open nothing reads frames: drain anyway, so the inboxes stay short.
        self.create_timer(0.2, feed.drain)

    def _raw(self, msg_type: type, topic: str, profile: QoSProfile, *, keep_all: bool = False) -> None:
        inbox = self._feed.inbox(topic, functools.partial(deserialize_message, message_type=msg_type),
                                 keep_all=keep_all)
        local_delivery.create_subscription(self, msg_type, topic, inbox.append, profile, raw=True)

    def _receiver(self, topic: str) -> Callable[[Any], None]:
        feed = self._feed

        def receive(msg: Any) -> None:
            try:
                feed.fold(topic, msg, time.monotonic())
                if topic == topics.SIM_SCENE:
                    self._subscribe_sonars(feed.sonar_names())
            except Exception as exc:  # a bug of the view must not stop the run it watches
                self._log.warning(f"view: {topic} message not shown ({type(exc).__name__}: {exc})",
                                  every=5.0, key=topic)
        return receive

    def _subscribe_sonars(self, names: list[str]) -> None:
        for name in names:
            topic = topics.sonar(name)
            if topic not in self._sonar_topics:
                self._sonar_topics.add(topic)
                self._raw(Range, topic, qos.SENSOR)

    def _discover_sonars(self) -> None:
        prefix = self.resolve_topic_name(topics.sonar("x"))[:-1]   # "/sonar/" in this namespace
        names = [name[len(prefix):] for name, types in self.get_topic_names_and_types()
                 if name.startswith(prefix) and "sensor_msgs/msg/Range" in types and "/" not in name[len(prefix):]]
        self._subscribe_sonars(names)
