"""The markers a ROS viewer draws (rob1a_sim.markers): walls where the scene has them,
waypoints coloured by their marks, cones as long as the readings; and their MarkerArray
bytes (rob1a_sim.ros_markers) against rclpy's own serializer."""

from __future__ import annotations

import math

import pytest
from rclpy.serialization import deserialize_message, serialize_message
from visualization_msgs.msg import Marker, MarkerArray

from rob1a_sim import load_robot, load_scene, parse_scene
from rob1a_sim.markers import (ECHO, NO_ECHO, MARK_STEP, RobotMarkers, drawn_marks, mark_color, world_markers)
from rob1a_sim.ros_markers import RobotArrayTemplate, WorldArrayTemplate, marker_array

SCENE = parse_scene({
    "name": "two_walls",
    "walls": [{"points": [[0, 0], [4, 0]], "thickness": 0.1}, {"points": [[4, 0], [4, 2]], "thickness": 0.05}],
    "start": {"x": 1.0, "y": 1.0, "heading": 0.0},
    "waypoints": [{"name": "wp1", "x": 2.0, "y": 1.0, "green_radius": 0.1, "red_radius": 0.5},
                  {"name": "finish", "x": 3.0, "y": 1.5, "green_radius": 0.1, "red_radius": 0.4, "kind": "stop"}],
})


def by_ns(specs, ns):
    return [s for s in specs if s.ns == ns]


def test_the_world_clears_first_then_draws_one_cube_per_wall_where_the_scene_has_it():
    specs = world_markers(SCENE)
    assert specs[0].action == Marker.DELETEALL            # a viewer drops an old scene first
    walls = by_ns(specs, "walls")
    assert [w.id for w in walls] == [0, 1] and all(w.type == Marker.CUBE for w in walls)
    first, second = walls
    assert (first.x, first.y, first.yaw) == pytest.approx((2.0, 0.0, 0.0))
    assert first.scale[:2] == pytest.approx((4.1, 0.1))   # length + thickness: the corners close
    assert (second.x, second.y, second.yaw) == pytest.approx((4.0, 1.0, math.pi / 2))
    assert second.scale[:2] == pytest.approx((2.05, 0.05))


def test_every_shipped_scene_gets_as_many_wall_cubes_as_it_has_walls():
    for name in ("basic", "lite1", "maze2", "p3dx_arena"):
        scene = load_scene(name)
        walls = by_ns(world_markers(scene), "walls")
        assert len(walls) == len(scene.walls), name
        for cube, wall in zip(walls, scene.walls):
            assert (cube.x, cube.y) == pytest.approx(((wall.a[0] + wall.b[0]) / 2, (wall.a[1] + wall.b[1]) / 2))


def test_waypoint_colours_follow_the_marks_red_to_green():
    none, half, full = (world_markers(SCENE, [m, 0.0]) for m in (0.0, 0.5, 1.0))
    disks = [by_ns(specs, "waypoints/green")[0] for specs in (none, half, full)]
    assert disks[0].color[:3] == pytest.approx(mark_color(0.0)[:3])
    assert disks[0].color.r > disks[0].color.g            # red at 0
    assert disks[2].color.g > disks[2].color.r            # green at 1
    assert disks[0].color.a < disks[1].color.a < disks[2].color.a
    assert [d.color.g for d in disks] == sorted(d.color.g for d in disks)
    assert (disks[2].x, disks[2].y, disks[2].scale[0]) == pytest.approx((2.0, 1.0, 0.2))
    assert [s.text for s in by_ns(full, "waypoints/labels")] == ["wp1", "finish"]
    # The red circle stays red and has the red radius; the finish's is dashed (a line list).
    circles = by_ns(full, "waypoints/red")
    assert all(c.color.r > 0.8 and c.color.g < 0.3 for c in circles)
    assert max(math.hypot(x, y) for x, y in circles[0].points) == pytest.approx(0.5)
    assert [c.type for c in circles] == [Marker.LINE_STRIP, Marker.LINE_LIST]
    assert [s.text for s in by_ns(full, "finish")] == ["finish"]
    assert [s.type for s in by_ns(full, "start")] == [Marker.ARROW, Marker.TEXT_VIEW_FACING]


def test_the_world_is_redrawn_only_when_a_mark_changes_by_a_drawn_step():
    assert drawn_marks([0.0, 0.01]) == drawn_marks([0.0, 0.02])
    assert drawn_marks([0.0, 0.0]) != drawn_marks([0.0, MARK_STEP])
    drawn = by_ns(world_markers(SCENE, [0.51, 0.0]), "waypoints/green")[0]
    assert drawn.color == by_ns(world_markers(SCENE, [0.5, 0.0]), "waypoints/green")[0].color


def test_cone_lengths_follow_the_readings_and_no_detection_is_greyed_at_the_range():
    robot = load_robot("rob1a")
    markers = RobotMarkers(robot)
    ranges = {"front": 0.8, "back": math.inf, "left": -math.inf, "right": math.nan}
    cones = {s.text: s for s in markers.markers(1.0, 2.0, 0.5, ranges) if s.ns == "sonars"}
    assert set(cones) == {"front", "back", "left", "right"}
    for name, cone in cones.items():
        spec = robot.sonar(name)
        apex = (spec.x, spec.y)
        assert cone.type == Marker.TRIANGLE_LIST and len(cone.points) % 3 == 0
        assert all(p == pytest.approx(apex) for p in cone.points[0::3])
        reach = max(math.hypot(x - spec.x, y - spec.y) for x, y in cone.points)
        expected = {"front": 0.8, "back": spec.max_range, "left": spec.min_range, "right": spec.max_range}[name]
        assert reach == pytest.approx(expected), name
        # The cone points along the sonar's axis, as wide as its field of view.
        rim = [math.remainder(math.atan2(y - spec.y, x - spec.x) - spec.angle, math.tau)
               for x, y in cone.points if (x, y) != pytest.approx(apex)]
        assert (min(rim), max(rim)) == pytest.approx((-spec.fov / 2, spec.fov / 2))
        assert (cone.x, cone.y, cone.yaw) == (1.0, 2.0, 0.5)   # at the robot's pose in map
    assert cones["front"].color == ECHO and cones["left"].color == ECHO
    assert cones["back"].color == NO_ECHO and cones["right"].color == NO_ECHO
    assert NO_ECHO.a < ECHO.a and abs(NO_ECHO.r - NO_ECHO.g) < 0.1     # greyed


def test_a_p3dx_has_16_cones_with_stable_ids_and_its_footprint():
    robot = load_robot("p3dx")
    specs = RobotMarkers(robot).markers(0.0, 0.0, 0.0, {s.name: 0.5 for s in robot.sonars})
    cones = by_ns(specs, "sonars")
    assert len(cones) == 16 and [c.id for c in cones] == list(range(16))
    assert [c.text for c in cones] == list(robot.sonar_names)
    footprint = by_ns(specs, "robot")[0]
    xs = [x for x, _ in footprint.points]
    assert max(xs) - min(xs) == pytest.approx(robot.body.length)
    assert footprint.points[0] == footprint.points[-1]     # closed


@pytest.mark.parametrize("robot_name", ["rob1a", "p3dx"])
def test_the_robot_template_writes_what_rclpy_would_serialize(robot_name):
    robot = load_robot(robot_name)
    markers = RobotMarkers(robot)
    template = RobotArrayTemplate(markers)
    for k, (x, y, yaw) in enumerate([(1.5, -2.0, -1.3), (-0.25, 3.0, 2.9)]):
        ranges = {s.name: (0.3 + 0.1 * k if i % 3 else math.inf) for i, s in enumerate(robot.sonars)}
        stamp = 12_345_000_000 + k * 50_000_000
        got = deserialize_message(template.encode(x, y, yaw, markers.cones(ranges), stamp), MarkerArray)
        reference = marker_array(markers.markers(x, y, yaw, ranges), stamp)
        # Through rclpy's serializer: the colours as float32, as on the wire.
        assert got == deserialize_message(serialize_message(reference), MarkerArray)
        assert all(m.header.frame_id == "map" for m in got.markers)


def test_the_world_template_writes_new_marks_as_rclpy_would_serialize():
    scene = load_scene("lite1")
    template = WorldArrayTemplate(world_markers(scene), 0)
    marks = [k / len(scene.waypoints) for k in range(len(scene.waypoints))]
    specs = world_markers(scene, marks)
    got = deserialize_message(template.encode(specs, 7_500_000_000), MarkerArray)
    assert got == deserialize_message(serialize_message(marker_array(specs, 7_500_000_000)), MarkerArray)
