"""use_sim_time with /clock taken as bytes: the node's clock follows the sim's /clock."""

from __future__ import annotations

import pytest
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock

from ros_helpers import spin_until
from rob1a_interfaces.ros.sim_clock import take_clock_raw
from rob1a_interfaces.topics import CLOCK as CLOCK_TOPIC

pytestmark = pytest.mark.ros


def _publish_clock(publisher, ns: int) -> None:
    msg = Clock()
    msg.clock.sec, msg.clock.nanosec = divmod(ns, 10**9)
    publisher.publish(msg)


def test_the_nodes_clock_reads_clock_as_bytes(ros_context):
    node = Node("timed", context=ros_context, parameter_overrides=[Parameter("use_sim_time", value=True)])
    sim = Node("clock_source", context=ros_context)
    assert take_clock_raw(node)
    clock_subs = [s for s in node.subscriptions if s.topic_name == CLOCK_TOPIC]
    assert len(clock_subs) == 1 and clock_subs[0].raw       # the typed one was swapped, not doubled
    publisher = sim.create_publisher(Clock, CLOCK_TOPIC, 10)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(node)
    executor.add_node(sim)
    try:
        for ns in (1_250_000_000, 7_000_000_050):
            assert spin_until(executor, lambda: (_publish_clock(publisher, ns),
                                                 node.get_clock().now().nanoseconds == ns)[1], timeout=5.0)
        # A clock attached to the node's time source later starts from the latest /clock.
        from rclpy.clock import ROSClock
        late = ROSClock()
        node._time_source.attach_clock(late)
        assert late.now().nanoseconds == 7_000_000_050
        # use_sim_time off: the wall clock; on again: a raw subscription again, sim time again.
        node.set_parameters([Parameter("use_sim_time", value=False)])
        assert not [s for s in node.subscriptions if s.topic_name == CLOCK_TOPIC]
        assert node.get_clock().now().nanoseconds > 10**18
        node.set_parameters([Parameter("use_sim_time", value=True)])
        clock_subs = [s for s in node.subscriptions if s.topic_name == CLOCK_TOPIC]
        assert len(clock_subs) == 1 and clock_subs[0].raw
        assert spin_until(executor, lambda: (_publish_clock(publisher, 9_000_000_000),
                                             node.get_clock().now().nanoseconds == 9_000_000_000)[1], timeout=5.0)
    finally:
        executor.shutdown()
        node.destroy_node()
        sim.destroy_node()


def test_a_node_on_the_wall_clock_gets_no_clock_subscription(ros_context):
    node = Node("wall", context=ros_context)
    try:
        assert take_clock_raw(node)
        assert not [s for s in node.subscriptions if s.topic_name == CLOCK_TOPIC]
        assert node.get_clock().now().nanoseconds > 10**18
    finally:
        node.destroy_node()
