"""``use_sim_time`` with ``/clock`` taken as serialized bytes.

With ``use_sim_time:=true`` rclpy's ``TimeSource`` subscribes ``/clock`` as a typed
``rosgraph_msgs/Clock``: every tick rclpy builds a Python message from it, then a ``Time``
from that. In fast lockstep ``/clock`` comes every tick, and that conversion costs more
than the delivery (see :mod:`rob1a_interfaces.ros.serialized`). :func:`take_clock_raw`
makes a node's ``TimeSource`` subscribe the same topic, with the same QoS, as bytes and
read the time from them; the node's clock, its jump callbacks and the ``use_sim_time``
parameter behave as before (turning it off and on again still works).

It reaches into rclpy's ``TimeSource`` (``_clock_sub``, ``_subscribe_to_clock_topic``,
``_associated_clocks``, ``_last_time_set``, ``attach_clock``) and sets the clocks' time
through their handles, as the pinned rclpy 7.1.6 does inside; with any other shape it
leaves the typed subscription alone, and ``test_interfaces_sim_clock.py`` says so by
failing.
"""

from __future__ import annotations

from rclpy.clock_type import ClockType
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.time import Time
from rosgraph_msgs.msg import Clock

from rob1a_interfaces import topics
from rob1a_interfaces.ros.serialized import header_stamp_ns

__all__ = ["take_clock_raw"]

# What rclpy's TimeSource subscribes with (rclpy/time_source.py).
_CLOCK_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT)
_SHAPE = ("_clock_sub", "_associated_clocks", "_last_time_set", "_subscribe_to_clock_topic", "attach_clock")


def take_clock_raw(node: Node) -> bool:
    """Make ``node``'s sim-time clock read ``/clock`` as bytes; True if it does now.

    Call it right after ``Node.__init__``. Returns False (and changes nothing) when the
    node's time source is not rclpy's as this module knows it."""
    source = getattr(node, "_time_source", None)
    if source is None or not all(hasattr(source, name) for name in _SHAPE):
        return False

    latest = [0]

    def on_clock(data: bytes) -> None:
        # What TimeSource.clock_callback does, from the bytes' leading stamp, one level
        # down: the clocks' handles take the C time point (no rclpy Time per tick).
        ns = latest[0] = header_stamp_ns(data)
        point = _rclpy.rcl_time_point_t(ns, ClockType.ROS_TIME)
        for clock in source._associated_clocks:
            with clock.handle:
                clock.handle.set_ros_time_override(point)

    attach = source.attach_clock

    def attach_clock(clock) -> None:
        # A clock attached later starts from the latest time, as with rclpy's own callback.
        source._last_time_set = Time(nanoseconds=latest[0], clock_type=ClockType.ROS_TIME)
        attach(clock)

    def subscribe() -> None:
        if source._clock_sub is None:
            source._clock_sub = node.create_subscription(Clock, topics.CLOCK, on_clock, _CLOCK_QOS, raw=True)

    # The ros_time_is_active setter calls this whenever use_sim_time turns on.
    source._subscribe_to_clock_topic = subscribe
    source.attach_clock = attach_clock
    if source._clock_sub is not None:  # use_sim_time was already on: swap the subscription
        node.destroy_subscription(source._clock_sub)
        source._clock_sub = None
        subscribe()
    return True
