"""The by-hand V-REP bridge (HandBridge, a live ProgramBridge) in-process next to a realtime
sim: nothing a topic or a program sends it stops it."""

from __future__ import annotations

import math
import socket

import pytest
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter

from ros_helpers import RosoutLines, spin_until

pytestmark = pytest.mark.ros


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_a_flood_of_bad_and_good_wheel_ticks_and_odd_program_text_never_stop_the_bridge(ros_context):
    """4000 wheel_ticks as fast as they go (no wheel names, too few positions, NaN) among the
    sim's own, and program log text that rclpy's logger would refuse: the bridge goes on
    following the sim's ticks and says what it ignored."""
    from sensor_msgs.msg import JointState

    from rob1a_interfaces import topics
    from rob1a_interfaces.ros import qos
    from rob1a_sim.node import SimNode
    from rob1a_vrep.bridge import HandBridge

    sim = SimNode(context=ros_context, parameter_overrides=[
        Parameter("scene", value="p3dx_arena"), Parameter("mode", value="realtime"),
        Parameter("real_time_factor", value=4.0)])
    bridge = HandBridge(node_name="bridge_flood", context=ros_context, parameter_overrides=[
        Parameter("zmq_port", value=free_port()), Parameter("legacy_port", value=free_port())])
    probe = Node("flooder", context=ros_context)
    rosout = RosoutLines(probe)
    ticks = probe.create_publisher(JointState, topics.WHEEL_TICKS, qos.SENSOR)
    executor = SingleThreadedExecutor(context=ros_context)
    for node in (sim, bridge, probe):
        executor.add_node(node)
    bad = [JointState(name=["a", "b"], position=[1.0, 2.0]), JointState(position=[3.0]),
           JointState(name=["left_wheel", "right_wheel"], position=[math.nan, 0.0])]
    try:
        assert spin_until(executor, lambda: bridge.holding is not None, timeout=30.0)
        # Bad ones until the bridge says it ignores them (the match may take a while), then the flood.
        assert spin_until(executor, lambda: ticks.publish(bad[0]) or rosout.has("bridge_flood", "ignored wheel_ticks"),
                          timeout=60.0)
        for i in range(4000):
            ticks.publish(bad[i % 3])
            if i % 25 == 0:
                executor.spin_once(timeout_sec=0.0)
        bridge.handler.log("a program's text with a lone surrogate \udcff and a NUL \0 in it")
        assert rosout.has("bridge_flood", "ignored wheel_ticks", "warning")
        assert spin_until(executor, lambda: rosout.has("bridge_flood", "lone surrogate \\udcff and a NUL \\0", "info"),
                          timeout=60.0)
        held = bridge.holding
        assert spin_until(executor, lambda: bridge.holding is not None and bridge.holding > held + 10 * 50_000_000,
                          timeout=30.0)   # still following the sim's ticks
    finally:
        executor.shutdown()
        for node in (probe, bridge, sim):
            node.destroy_node()
    assert len(rosout.of("bridge_flood", "warning")) < 20   # a flood is a few lines, not one per message
