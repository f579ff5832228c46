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
        mapper = MapperNode(context=context, parameter_overrides=[Parameter("publish_every", value=4),
                                                                   Parameter("update_period", value=0.0)])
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


@pytest.mark.ros
def test_with_a_scene_the_odometry_map_is_drawn_in_the_world_frame():
    """Odometry starts at the scene's start (p3dx_room: 3.5, 1.0, facing North): a range of
    0.5 m on s3 (10 deg left of ahead) at odom (0, 0, 0) marks the world point the pure
    sonar_hits gives for the start pose, and the grid covers the room (0.5 m around)."""
    import math

    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    import rclpy
    from nav_msgs.msg import OccupancyGrid, Odometry
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter
    from sensor_msgs.msg import Range

    from rob1a_interfaces.ros import qos
    from rob1a_mapping import sonar_hits
    from rob1a_mapping.node import MapperNode
    from rob1a_sim import load_robot

    context = Context()
    rclpy.init(context=context, domain_id=int(os.environ.get("ROS_DOMAIN_ID", "214")))
    try:
        mapper = MapperNode(context=context, parameter_overrides=[
            Parameter("publish_every", value=1), Parameter("scene", value="p3dx_room"),
            Parameter("pose_source", value="odom")])
        peer = rclpy.create_node("mapper_peer", context=context)
        got: list = []
        peer.create_subscription(OccupancyGrid, "map", got.append, qos.STATUS)
        odom_pub = peer.create_publisher(Odometry, "odom", qos.SENSOR)
        range_pub = peer.create_publisher(Range, "sonar/s3", qos.SENSOR)
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(mapper)
        executor.add_node(peer)
        deadline = time.monotonic() + 20.0
        while not got and time.monotonic() < deadline:
            odom = Odometry()
            odom.pose.pose.orientation.w = 1.0
            odom_pub.publish(odom)
            msg = Range()
            msg.range = 0.5
            range_pub.publish(msg)
            executor.spin_once(timeout_sec=0.05)
        assert got, "no map published"
        grid = got[-1]
        assert (grid.info.origin.position.x, grid.info.origin.position.y) == (-0.5, -0.5)
        # Drawn by a ROS viewer in the markers' frame: map, the origin unrotated (row-major from it).
        assert grid.header.frame_id == "map" and grid.info.origin.orientation.w == 1.0
        assert (grid.info.width, grid.info.height) == (140, 120)
        res = grid.info.resolution
        occupied = [(i, j) for j in range(grid.info.height) for i in range(grid.info.width)
                    if grid.data[j * grid.info.width + i] > 50]
        assert occupied
        cx = sum(-0.5 + (i + 0.5) * res for i, _ in occupied) / len(occupied)
        cy = sum(-0.5 + (j + 0.5) * res for _, j in occupied) / len(occupied)
        hit = sonar_hits(load_robot("p3dx"), (3.5, 1.0, math.pi / 2), {"s3": 0.5})[0]
        assert math.hypot(cx - hit.x, cy - hit.y) < 0.06, (cx, cy, hit)
        executor.shutdown()
        mapper.destroy_node()
        peer.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)
