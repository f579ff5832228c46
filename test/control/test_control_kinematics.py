"""Robot data, kinematics round trips, capping, odometry from ticks, compass angles."""

from __future__ import annotations

import math

import pytest

from rob1a_control.angles import (
    circular_mean_deg,
    compass_from_yaw,
    heading_error_deg,
    wrap_180,
    wrap_360,
    yaw_from_compass,
)
from rob1a_interfaces.config import ConfigError, resolve_config
from rob1a_control.kinematics import DiffDrive, cap_pair
from rob1a_control.odometry import OdometryTracker
from rob1a_interfaces.robot import load_robot, parse_robot


@pytest.fixture(params=["rob1a", "p3dx"])
def robot(request, config_dir):
    return load_robot(config_dir / "robots" / f"{request.param}.yaml")


# --- robot data --------------------------------------------------------------------------
def test_robot_files_load_with_the_handout_and_datasheet_figures(config_dir):
    rob1a = load_robot(config_dir / "robots" / "rob1a.yaml")
    assert rob1a.wheels.ticks_per_rev == 200
    assert rob1a.wheels.command_unit == "percent"
    assert rob1a.sonar_max_range == 1.5
    assert rob1a.has_compass
    assert [rob1a.direction_group(d) for d in ("front", "back", "left", "right")] == [
        ("front",), ("back",), ("left",), ("right",)]
    p3dx = load_robot(config_dir / "robots" / "p3dx.yaml")
    assert len(p3dx.sonars) == 16
    assert p3dx.wheels.radius == pytest.approx(0.0975)
    assert p3dx.direction_group("front") == ("s3", "s4")
    assert p3dx.direction_group("left") == ("s0", "s15")
    assert p3dx.side_sonars("left") == ("s0", "s1", "s2", "s3")
    assert p3dx.side_sonars("right") == ("s4", "s5", "s6", "s7")


def test_robot_names_resolve_to_config_files():
    assert resolve_config("robots", "rob1a").name == "rob1a.yaml"
    with pytest.raises(ConfigError, match="unknown robot 'nosuch'"):
        resolve_config("robots", "nosuch")


@pytest.mark.parametrize(
    "mutate, message",
    [
        (lambda d: d["wheels"].pop("radius"), "wheels.radius: missing"),
        (lambda d: d["wheels"].update(track=-0.1), "wheels.track: must be > 0, got -0.1"),
        (lambda d: d["wheels"].update(ticks_per_rev=2.5), "wheels.ticks_per_rev: must be a positive integer, got 2.5"),
        (lambda d: d["wheels"].update(command_unit="mph"), "wheels.command_unit: must be one of"),
        (lambda d: d.pop("wheels"), "wheels: missing required field"),
        (lambda d: d["sonars"][1].update(name="front"), "sonars[1].name: duplicate sonar name 'front'"),
        (lambda d: d["sonars"][0].update(angle="ahead"), "sonars[0].angle: must be a finite number, got 'ahead'"),
    ],
)
def test_bad_robot_data_names_file_key_and_value(config_dir, mutate, message):
    import yaml

    data = yaml.safe_load((config_dir / "robots" / "rob1a.yaml").read_text())
    mutate(data)
    with pytest.raises(ConfigError) as info:
        parse_robot(data, "robots/bad.yaml")
    assert str(info.value).startswith("robots/bad.yaml: ")
    assert message in str(info.value)


def test_unreadable_robot_file(tmp_path):
    with pytest.raises(ConfigError, match="robot file not found"):
        load_robot(tmp_path / "missing.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("wheels: [unclosed")
    with pytest.raises(ConfigError, match="not valid YAML"):
        load_robot(bad)


# --- kinematics --------------------------------------------------------------------------
@pytest.mark.parametrize("v, omega", [(0.2, 0.0), (0.0, 1.5), (-0.1, 0.7), (0.15, -2.0)])
def test_twist_wheel_round_trip(robot, v, omega):
    drive = DiffDrive.from_robot(robot)
    left, right = drive.wheel_speeds(v, omega)
    assert drive.body_velocity(left, right) == pytest.approx((v, omega))


@pytest.mark.parametrize("left, right", [(50.0, 50.0), (30.0, -30.0), (-20.0, 60.0), (100.0, 80.0)])
def test_percent_twist_round_trip(robot, left, right):
    drive = DiffDrive.from_robot(robot)
    v, omega = drive.percent_to_twist(left, right)
    assert drive.twist_to_percent(v, omega) == pytest.approx((left, right))


def test_rob1a_numbers():
    drive = DiffDrive(radius=0.03, track=0.15, max_speed=12.0, ticks_per_rev=200)
    assert drive.percent_to_rad_s(50) == pytest.approx(6.0)
    assert drive.rad_s_to_percent(3.0) == pytest.approx(25.0)
    assert drive.max_linear_speed == pytest.approx(0.36)
    # In place turn at 100 %: wheels at +-0.36 m/s, omega = 0.72 / 0.15 (clockwise = negative)
    assert drive.percent_to_twist(100, -100) == pytest.approx((0.0, -4.8))
    assert drive.metres_per_tick == pytest.approx(2 * math.pi * 0.03 / 200)


def test_capping_keeps_the_ratio_so_the_curvature():
    assert cap_pair(150.0, 75.0, 100.0) == pytest.approx((100.0, 50.0))
    assert cap_pair(-200.0, 100.0, 100.0) == pytest.approx((-100.0, 50.0))
    assert cap_pair(40.0, -60.0, 100.0) == (40.0, -60.0)
    drive = DiffDrive(radius=0.03, track=0.15, max_speed=12.0, ticks_per_rev=200)
    v, omega = 0.5, 1.0  # beyond the robot: the capped command keeps v / omega
    left_pct, right_pct = drive.twist_to_percent(v, omega)
    assert max(abs(left_pct), abs(right_pct)) == pytest.approx(100.0)
    v2, omega2 = drive.percent_to_twist(left_pct, right_pct)
    assert v2 / omega2 == pytest.approx(v / omega)
    assert drive.cap_wheel_speeds(24.0, 12.0) == pytest.approx((12.0, 6.0))


# --- odometry ----------------------------------------------------------------------------
def test_odometry_straight_turn_and_back():
    drive = DiffDrive(radius=0.03, track=0.15, max_speed=12.0, ticks_per_rev=200)
    odo = OdometryTracker(drive)
    odo.update(1000, 1000)                      # the start: cumulative counts need not be 0
    odo.update(1200, 1200)                      # one wheel turn forward
    assert odo.displacement == pytest.approx(2 * math.pi * 0.03)
    assert odo.heading_change_deg == pytest.approx(0.0)
    # right turn in place: left forward, right backward by the ticks of 90 degrees
    n = round(math.radians(90) * 0.15 / 2 / drive.metres_per_tick)
    odo.update(1200 + n, 1200 - n)
    assert odo.heading_change_deg == pytest.approx(90.0, abs=0.4)
    assert odo.displacement == pytest.approx(2 * math.pi * 0.03)
    odo.update(1200 + n - 200, 1200 - n - 200)  # backwards one turn: ticks count down
    assert odo.displacement == pytest.approx(0.0, abs=1e-12)
    assert odo.path_length == pytest.approx(4 * math.pi * 0.03)
    # facing right (-y) and backing up: back to y ~ +0.19, x ~ 0.19
    assert odo.x == pytest.approx(2 * math.pi * 0.03, abs=1e-3)
    assert odo.y == pytest.approx(2 * math.pi * 0.03, abs=2e-3)
    assert odo.ticks_since_start == (n - 200 + 200, -n)


def test_tick_motion_signs():
    drive = DiffDrive(radius=0.0975, track=0.331, max_speed=12.31, ticks_per_rev=9850)
    distance, dyaw = drive.tick_motion(100, -100)
    assert distance == pytest.approx(0.0)
    assert dyaw < 0  # REP 103: clockwise is negative yaw


# --- angles ------------------------------------------------------------------------------
def test_compass_and_ros_yaw_conversion():
    assert compass_from_yaw(0.0) == pytest.approx(90.0)          # East
    assert compass_from_yaw(math.pi / 2) == pytest.approx(0.0)   # North
    assert compass_from_yaw(math.pi) == pytest.approx(270.0)     # West
    assert compass_from_yaw(-math.pi / 2) == pytest.approx(180.0)
    for heading in (0.0, 45.0, 90.0, 181.0, 359.5):
        assert compass_from_yaw(yaw_from_compass(heading)) == pytest.approx(heading)


def test_shortest_heading_error_and_wraps():
    assert heading_error_deg(10.0, 350.0) == pytest.approx(20.0)   # clockwise through North
    assert heading_error_deg(350.0, 10.0) == pytest.approx(-20.0)
    assert heading_error_deg(270.0, 90.0) == pytest.approx(-180.0)
    assert wrap_360(-90.0) == 270.0 and wrap_360(720.0) == 0.0
    assert wrap_180(190.0) == -170.0
    assert abs(wrap_180(circular_mean_deg([350.0, 10.0, 0.0]))) < 1e-9
    assert circular_mean_deg([80.0, 100.0]) == pytest.approx(90.0)
    with pytest.raises(ValueError):
        circular_mean_deg([])
