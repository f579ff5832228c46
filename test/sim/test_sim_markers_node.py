"""SimNode's markers in-process, over real rclpy and DDS: markers/world latched (a viewer
that comes late still gets the scene), markers/robot at its rate from the true pose, the
``markers`` switch and a bad rate refused."""

from __future__ import annotations

import math

import pytest
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from visualization_msgs.msg import Marker, MarkerArray

from ros_helpers import LockstepDriver, spin_until
from rob1a_interfaces.ros import qos
from rob1a_interfaces.ros.params import ParameterError
from rob1a_sim import load_scene
from rob1a_sim.node import SimNode

pytestmark = pytest.mark.ros


def make_sim(ctx, **values):
    return SimNode(context=ctx, parameter_overrides=[Parameter(k, value=v) for k, v in values.items()])


def stamp_ns(msg: Marker) -> int:
    return msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec


def test_robot_markers_follow_the_true_pose_at_their_rate_and_a_late_viewer_gets_the_world(ros_context):
    sim = make_sim(ros_context, scene="qualify1", mode="fast", lockstep=True, markers_rate=5.0, seed=2)
    driver = LockstepDriver(ros_context, lambda i: (0.2, 0.0))
    probe = Node("marker_probe", context=ros_context)
    robot: list[MarkerArray] = []
    probe.create_subscription(MarkerArray, "markers/robot", robot.append, qos.SENSOR)
    executor = SingleThreadedExecutor(context=ros_context)
    for node in (sim, driver.node, probe):
        executor.add_node(node)
    late = None
    try:
        assert spin_until(executor, lambda: len(robot) >= 8, timeout=60.0)
        # A viewer that starts now, long after the world was published, still gets it.
        late = Node("late_viewer", context=ros_context)
        world: list[MarkerArray] = []
        late.create_subscription(MarkerArray, "markers/world", world.append, qos.STATUS)
        executor.add_node(late)
        assert spin_until(executor, lambda: bool(world), timeout=60.0)
    finally:
        executor.shutdown()
        for node in (late, probe, driver.node, sim):
            if node is not None:
                node.destroy_node()
    # 5 per sim second: every 4th tick of 50 ms, stamped with its tick's time.
    stamps = [stamp_ns(a.markers[0]) for a in robot]
    assert all(s % 200_000_000 == 0 for s in stamps)
    assert all(b - a == 200_000_000 for a, b in zip(stamps, stamps[1:]))
    for array in robot:
        footprint = array.markers[0]
        x, y = driver.truth[stamp_ns(footprint)]
        assert (footprint.pose.position.x, footprint.pose.position.y) == pytest.approx((x, y), abs=1e-12)
        assert {m.header.frame_id for m in array.markers} == {"map"}
        assert [m.ns for m in array.markers] == ["robot", "robot"] + ["sonars"] * 4
    scene = load_scene("qualify1")
    latest = world[-1]
    assert latest.markers[0].action == Marker.DELETEALL
    walls = [m for m in latest.markers if m.ns == "walls"]
    assert len(walls) == len(scene.walls)
    for cube, wall in zip(walls, scene.walls):
        assert cube.pose.position.x == pytest.approx((wall.a[0] + wall.b[0]) / 2)
        assert cube.pose.position.y == pytest.approx((wall.a[1] + wall.b[1]) / 2)
        assert cube.scale.x == pytest.approx(math.dist(wall.a, wall.b) + wall.thickness)
    assert len([m for m in latest.markers if m.ns == "waypoints/green"]) == len(scene.waypoints)


def test_markers_false_publishes_neither_topic(ros_context):
    on = make_sim(ros_context, mode="fast", duration=1.0)
    off = SimNode(node_name="sim_off", context=ros_context, parameter_overrides=[Parameter("markers", value=False)])
    try:
        on_topics = {p.topic_name for p in on.publishers}
        off_topics = {p.topic_name for p in off.publishers}
    finally:
        off.destroy_node()
        on.destroy_node()
    assert {"/markers/world", "/markers/robot"} <= on_topics
    assert not {"/markers/world", "/markers/robot"} & off_topics
    assert "/ground_truth" in off_topics


def test_a_bad_marker_rate_is_refused_in_one_line(ros_context):
    with pytest.raises(ParameterError, match=r"parameter 'markers_rate': must be a number in \(0, 1000\], got 0\.0"):
        make_sim(ros_context, markers_rate=0.0)
    with pytest.raises(ParameterError, match=r"parameter 'markers': must be true or false, got 'no'"):
        make_sim(ros_context, markers="no")
