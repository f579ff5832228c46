"""The object model: names of both schemes, handles, and the documented call semantics."""

from __future__ import annotations

import math

import pytest

from rob1a_vrep import ObjectModel, SimulationLink, UnknownObject
from rob1a_vrep.objects import HANDLE_PARENT, OBJECT_JOINT, OBJECT_PROXIMITY_SENSOR, OBJECT_SHAPE


@pytest.fixture()
def p3dx() -> ObjectModel:
    return ObjectModel(SimulationLink("p3dx", "basic", seed=3))


def test_both_naming_schemes_name_the_same_objects(p3dx: ObjectModel) -> None:
    assert p3dx.handle("Pioneer_p3dx") == p3dx.handle("/PioneerP3DX")
    assert p3dx.handle("Pioneer_p3dx_leftMotor") == p3dx.handle("/PioneerP3DX/leftMotor")
    assert p3dx.handle("Pioneer_p3dx_rightMotor") == p3dx.handle("/PioneerP3DX/rightMotor")
    for i in range(16):
        assert p3dx.handle(f"Pioneer_p3dx_ultrasonicSensor{i + 1}") == p3dx.handle(f"/PioneerP3DX/ultrasonicSensor[{i}]")
    assert p3dx.handle("/PioneerP3DX/ultrasonicSensor") == p3dx.handle("/PioneerP3DX/ultrasonicSensor[0]")
    assert len({o.handle for o in p3dx.objects}) == len(p3dx.objects)


def test_sensor_1_is_the_leftmost_front_sonar(p3dx: ObjectModel) -> None:
    sonars = p3dx.sonar_handles()
    assert sonars["s0"] == p3dx.handle("Pioneer_p3dx_ultrasonicSensor1")
    assert sonars["s7"] == p3dx.handle("Pioneer_p3dx_ultrasonicSensor8")
    assert p3dx.link.robot.sonar("s0").angle_deg == pytest.approx(90.0)


def test_types_parents_children(p3dx: ObjectModel) -> None:
    body = p3dx.handle("Pioneer_p3dx")
    assert p3dx.get(body).type == OBJECT_SHAPE and p3dx.parent(body) == -1
    left = p3dx.handle("Pioneer_p3dx_leftMotor")
    assert p3dx.get(left).type == OBJECT_JOINT and p3dx.parent(left) == body
    kids = [p3dx.child(body, i) for i in range(18)]
    assert kids[:2] == [left, p3dx.handle("Pioneer_p3dx_rightMotor")]
    assert all(p3dx.get(h).type == OBJECT_PROXIMITY_SENSOR for h in kids[2:])
    assert p3dx.child(body, 18) == -1


def test_unknown_names_and_handles_are_errors_naming_them(p3dx: ObjectModel) -> None:
    with pytest.raises(UnknownObject, match="Pioneer_p3dx_frontMotor"):
        p3dx.handle("Pioneer_p3dx_frontMotor")
    assert p3dx.find("/PioneerP3DX/ultrasonicSensor[16]") is None
    with pytest.raises(UnknownObject, match="12345"):
        p3dx.position(12345)


def test_proximity_point_norm_is_the_distance_and_result_0_beyond_range() -> None:
    model = ObjectModel(SimulationLink("p3dx", "basic", seed=3))
    link = model.link
    link.set_wheel_speeds(10.0, 10.0)  # drive towards the east wall of the basic arena
    seen_hit = seen_none = False
    for _ in range(60):
        link.step()
        for name, handle in model.sonar_handles().items():
            result, distance, point, obj, normal = model.read_proximity_sensor(handle)
            value = link.readings().sonars[name]
            if result:
                seen_hit = True
                assert math.dist(point, (0, 0, 0)) == pytest.approx(distance)
                assert point[:2] == [0.0, 0.0]
                assert distance <= link.robot.sonar(name).max_range
                assert obj == model.walls.handle
            else:
                seen_none = True
                assert value == math.inf and (distance, point, obj) == (0.0, [0.0, 0.0, 0.0], -1)
    assert seen_hit and seen_none


def test_positions_and_orientations_world_and_relative(p3dx: ObjectModel) -> None:
    body = p3dx.handle("Pioneer_p3dx")
    x, y, yaw = p3dx.link.readings().pose
    px, py, _ = p3dx.position(body)
    assert (px, py) == pytest.approx((x, y))
    assert p3dx.orientation(body)[2] == pytest.approx(yaw)
    s3 = p3dx.handle("Pioneer_p3dx_ultrasonicSensor4")  # s3: x 0.166, y 0.027
    rel = p3dx.position(s3, body)
    assert rel[:2] == pytest.approx([0.166, 0.027])
    assert p3dx.position(s3, HANDLE_PARENT) == pytest.approx(rel)
    assert p3dx.orientation(body, body) == pytest.approx([0.0, 0.0, 0.0], abs=1e-12)


def test_wheel_targets_reach_the_link_at_step_in_rad_per_s(p3dx: ObjectModel) -> None:
    left, right = p3dx.handle("Pioneer_p3dx_leftMotor"), p3dx.handle("Pioneer_p3dx_rightMotor")
    p3dx.set_joint_target_velocity(left, 2.0)
    p3dx.set_joint_target_velocity(right, -1.5)
    assert p3dx.link.readings().wheel_speeds == (0.0, 0.0)
    p3dx.step()
    assert p3dx.link.readings().wheel_speeds == pytest.approx((2.0, -1.5))
    ticks = p3dx.link.readings().ticks
    assert p3dx.joint_position(left) == pytest.approx(ticks[0] * math.tau / 9850)
    with pytest.raises(UnknownObject, match="not a joint"):
        p3dx.set_joint_target_velocity(p3dx.handle("Pioneer_p3dx"), 1.0)


def test_step_until_stops_at_the_first_tick_at_or_after(p3dx: ObjectModel) -> None:
    assert p3dx.step_until(0.12) == pytest.approx(0.15)
    assert p3dx.step_until(0.15) == pytest.approx(0.15)


def test_drawing_objects_keep_their_points(p3dx: ObjectModel) -> None:
    h = p3dx.add_drawing_object(0, 2.0, 2)
    assert p3dx.add_drawing_object_item(h, [1.0, 2.0, 0.0]) == 1
    assert p3dx.add_drawing_object_item(h, [3.0, 4.0, 0.0, 5.0, 6.0, 0.0]) == 1
    assert p3dx.drawing_points()[h] == [(1.0, 2.0, 0.0), (3.0, 4.0, 0.0)]  # full, not cyclic
    p3dx.add_drawing_object_item(h, None)
    assert p3dx.drawing_points()[h] == []


def test_rob1a_model() -> None:
    model = ObjectModel(SimulationLink("rob1a", "basic", seed=1))
    assert model.get(model.handle("/Rob1A/sonar_front")).sonar == "front"
    assert model.handle("Rob1A_leftMotor") == model.handle("/Rob1A/leftMotor")


def test_the_package_imports_no_rclpy() -> None:
    import subprocess
    import sys

    code = ("import sys, rob1a_vrep, rob1a_vrep.lua_host, rob1a_vrep.legacy_api, rob1a_vrep.launch, "
            "rob1a_vrep.serve, rob1a_vrep.sim_time, rob1a_v02; assert 'rclpy' not in sys.modules")
    subprocess.run([sys.executable, "-c", code], check=True)
