"""QoS profiles, chosen in one place so every publisher and subscriber agree.

Everything that takes part in lockstep is reliable: a lost sonar message would make a
seeded run differ between one process and three. Depths are generous because a receiver
may fall behind by a few ticks while the executor is busy.
"""

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from rob1a_interfaces.ros import local_delivery

SENSOR = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=50,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
"""Raw and filtered sensor topics, odometry and ground truth."""

COMMAND = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=50,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
"""``cmd_vel``."""

LOCKSTEP = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=50,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
"""Tick and ack messages."""

CLOCK = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=10,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
"""``/clock`` publisher (rclpy's time source subscribes best effort, which matches)."""

STATE = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)
"""Publishers of the state topics (``sim/status``, ``sim/marks``, ``sim/scene``,
``control/state``, ``control/result``, ``map``): latched, and a state keeps only its latest
value, so a late subscriber (``rob1a topic echo sim/marks --once`` after a run) gets the
state now, never an old one. The history of a run is ``sim/events``."""

STATUS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=10,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)
"""Subscribers of the state topics: latched (a late one gets the latest value from a
:data:`STATE` publisher), with room for the few changes that come while the executor is
busy (the run log counts every ``control/state`` change)."""

EVENTS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=100,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)
"""Event lines for the run log: a late subscriber still gets the recent ones."""

RESULT_RELIABLE = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=10,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
"""``control/result`` as read by the sim and the runner: volatile, so it matches a latched
(``STATE``) publisher and a plain one (``create_publisher(String, topic, 10)``) alike."""

RESULT_BEST_EFFORT = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=10,
    reliability=ReliabilityPolicy.BEST_EFFORT,
    durability=DurabilityPolicy.VOLATILE,
)
"""The second subscription of ``control/result``: it also matches a best-effort publisher."""


def subscribe_any_publisher(node, msg_type, topic: str, callback) -> list:
    """Subscribe ``topic`` so that a publisher of any QoS is heard: a reliable volatile
    subscription (reliable delivery from reliable publishers, latched or not) and a
    best-effort one (best-effort publishers). A reliable publisher reaches both: the
    callback must take a repeated message (the result's first copy counts). The reliable
    one is in-process where the run's nodes publish the topic (speed_layers' local_delivery)."""
    return [local_delivery.create_subscription(node, msg_type, topic, callback, RESULT_RELIABLE),
            node.create_subscription(msg_type, topic, callback, RESULT_BEST_EFFORT)]
