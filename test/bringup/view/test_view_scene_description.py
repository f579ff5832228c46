"""The scene description the sim publishes on sim/scene: what a viewer draws from."""

from __future__ import annotations

import json
import math

import pytest

from rob1a_sim import describe_scene, load_robot, load_scene


def test_lite_scene_with_rob1a_gives_walls_waypoints_start_and_four_sonars():
    scene, robot = load_scene("lite1"), load_robot("rob1a")
    d = json.loads(json.dumps(describe_scene(scene, robot), allow_nan=False))  # JSON-able as it is
    assert d["scene"]["name"] == "lite1" and d["scene"]["points"] == 8.0
    assert len(d["walls"]) == len(scene.walls)
    for polygon, wall in zip(d["walls"], scene.walls):
        flat = [v for corner in polygon for v in corner]
        assert flat == pytest.approx([v for corner in wall.corners() for v in corner], abs=1e-6)
    assert [w["name"] for w in d["waypoints"]] == ["wp1", "wp2", "wp3", "wp4", "finish"]
    assert d["waypoints"][-1]["kind"] == "stop" and d["waypoints"][0]["red_radius"] == 0.45
    # Heading 270 (compass, West) is yaw pi (REP 103).
    assert d["start"]["heading_deg"] == 270.0
    assert abs(math.remainder(d["start"]["yaw"] - math.pi, math.tau)) < 1e-6
    sonars = {s["name"]: s for s in d["robot"]["sonars"]}
    assert set(sonars) == {"front", "back", "left", "right"}
    assert sonars["left"]["angle"] == pytest.approx(math.pi / 2)
    assert sonars["front"]["max_range"] == robot.sonar("front").max_range


def test_footprint_is_the_body_rectangle_in_the_robot_frame():
    robot = load_robot("p3dx")
    fp = describe_scene(load_scene("basic"), robot)["robot"]["footprint"]
    xs, ys = [p[0] for p in fp], [p[1] for p in fp]
    assert max(xs) - min(xs) == pytest.approx(robot.body.length)
    assert max(ys) - min(ys) == pytest.approx(robot.body.width)
    assert (max(xs) + min(xs)) / 2 == pytest.approx(robot.body.offset_x)


def test_p3dx_has_sixteen_sonar_mounts():
    d = describe_scene(load_scene("basic"), load_robot("p3dx"))
    assert len(d["robot"]["sonars"]) == 16
    assert {s["name"] for s in d["robot"]["sonars"]} == set(load_robot("p3dx").sonar_names)


@pytest.mark.ros
def test_sim_node_publishes_the_description_latched_for_late_subscribers(ros_context):
    from rclpy.node import Node
    from rclpy.parameter import Parameter
    from std_msgs.msg import String

    from ros_helpers import spin_for, spin_until
    from rob1a_interfaces import topics
    from rob1a_interfaces.ros import qos
    from rob1a_interfaces.ros.entry import events_executor
    from rob1a_sim.node import SimNode

    sim = SimNode(context=ros_context, parameter_overrides=[
        Parameter("scene", value="lite1"), Parameter("robot", value="rob1a"), Parameter("mode", value="fast"),
        Parameter("lockstep", value=True)])
    executor = events_executor(context=ros_context)
    executor.add_node(sim)
    spin_for(executor, 0.3)  # published long before anyone listens
    late = Node("late_viewer", context=ros_context)
    got: list[str] = []
    late.create_subscription(String, topics.SIM_SCENE, lambda m: got.append(m.data), qos.STATUS)
    executor.add_node(late)
    try:
        assert spin_until(executor, lambda: bool(got), timeout=10.0)
        assert json.loads(got[0]) == json.loads(json.dumps(describe_scene(load_scene("lite1"), load_robot("rob1a"))))
    finally:
        executor.shutdown()
        late.destroy_node()
        sim.destroy_node()
