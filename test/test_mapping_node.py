"""MapperNode: ranges and a pose in, a nav_msgs/OccupancyGrid on ``map`` out (real rclpy,
a fresh context, bounded spins)."""

from __future__ import annotations

import os
import time

import pytest

pytest.importorskip("rclpy")


@pytest.mark.ros
def test_mapper_publishes_an_occupancy_grid_from_ranges_and_ground_truth():
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    import rclpy
    from geometry_msgs.msg import PoseStamped
    from nav_msgs.msg import OccupancyGrid
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter
    from sensor_msgs.msg import Range

    from rob1a_interfaces.ros import qos
    from rob1a_mapping.node import MapperNode

    context = Context()
    rclpy.init(context=context, domain_id=int(os.environ.get("ROS_DOMAIN_ID", "214")))
    try:
        mapper = MapperNode(context=context, parameter_overrides=[Parameter("publish_every", value=4)])
        peer = rclpy.create_node("mapper_peer", context=context)
        got: list = []
        peer.create_subscription(OccupancyGrid, "map", got.append, qos.STATUS)
        pose_pub = peer.create_publisher(PoseStamped, "ground_truth", qos.SENSOR)
        range_pub = peer.create_publisher(Range, "sonar/s3", qos.SENSOR)
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(mapper)
        executor.add_node(peer)
        deadline = time.monotonic() + 20.0
        while not got and time.monotonic() < deadline:
            pose_pub.publish(PoseStamped())
            msg = Range()
            msg.range = 0.5
            range_pub.publish(msg)
            executor.spin_once(timeout_sec=0.05)
        assert got, "no map published"
        grid = got[-1]
        assert grid.info.width * grid.info.height == len(grid.data)
        assert max(grid.data) > 50 and -1 in grid.data
        executor.shutdown()
        mapper.destroy_node()
        peer.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)
