"""No command can kill the sim: any finite twist or wheel speed is capped, in the core and
through a real SimNode over DDS (issue 12)."""

from __future__ import annotations

import math

import pytest
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter

from ros_helpers import LockstepDriver, spin_until
from rob1a_sim import Simulation, load_robot, load_scene
from rob1a_sim.node import SimNode

BIG = 1.7976931348623157e308
TINY = 5e-324
EXTREMES = [
    (1e307, 0.0), (0.0, 1e308), (1e308, 1e308), (-1e308, 1e308), (BIG, -BIG), (-BIG, -BIG),
    (TINY, 0.0), (0.0, TINY), (-TINY, TINY), (1e308, TINY), (TINY, -1e308), (1e200, 1e-200),
    (1e101, -3e101), (0.3, 1e150), (-1e16, 0.0),
]


@pytest.mark.parametrize(("linear", "angular"), EXTREMES)
def test_any_finite_twist_is_capped_and_the_sim_steps_on(linear, angular):
    robot = load_robot("rob1a")
    sim = Simulation(robot, load_scene("basic"), seed=1)
    left, right = sim.command_twist(linear, angular)
    limit = robot.wheels.max_speed
    assert math.isfinite(left) and math.isfinite(right)
    assert abs(left) <= limit and abs(right) <= limit
    for _ in range(20):
        readings = sim.step()
    assert all(math.isfinite(v) for v in readings.pose)


def test_huge_commands_keep_their_direction():
    robot = load_robot("rob1a")
    sim = Simulation(robot, load_scene("basic"))
    limit = robot.wheels.max_speed
    assert sim.command_twist(1e308, 0.0) == (limit, limit)            # straight ahead, full speed
    assert sim.command_twist(-1e307, 0.0) == (-limit, -limit)
    assert sim.command_twist(0.0, 1e308) == (-limit, limit)           # on the spot, counter-clockwise
    assert sim.command_twist(TINY, 0.0) == pytest.approx((0.0, 0.0))  # a denormal is a stop


@pytest.mark.parametrize(("left", "right"), [(1e308, -1e308), (BIG, TINY), (-BIG, 0.0)])
def test_any_finite_wheel_speed_or_percent_is_capped(left, right):
    robot = load_robot("rob1a")
    sim = Simulation(robot, load_scene("basic"))
    limit = robot.wheels.max_speed
    for got in (sim.command_wheels(left, right), sim.command_percent(left, right)):
        assert all(math.isfinite(v) and abs(v) <= limit for v in got)
    sim.step()


@pytest.mark.ros
def test_sim_node_survives_extreme_cmd_vel_over_dds(ros_context):
    """A real SimNode in lockstep, fed one extreme twist after another: it ticks on."""
    extremes = [*EXTREMES, (math.nan, 1.0), (math.inf, 0.0), (0.0, -math.inf)]

    def command(i):
        return extremes[i % len(extremes)]

    sim = SimNode(context=ros_context, parameter_overrides=[
        Parameter("mode", value="fast"), Parameter("lockstep", value=True), Parameter("seed", value=2)])
    driver = LockstepDriver(ros_context, command)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(sim)
    executor.add_node(driver.node)
    ticks = 2 * len(extremes) + 5
    try:
        assert spin_until(executor, lambda: sim.sim.readings.tick >= ticks, timeout=60.0)
    finally:
        executor.remove_node(sim)
        executor.remove_node(driver.node)
        executor.shutdown()
        sim.destroy_node()
        driver.node.destroy_node()
    pose = sim.sim.readings.pose
    assert all(math.isfinite(v) for v in pose)
    limit = sim.sim.robot.wheels.max_speed
    assert all(abs(v) <= limit for v in sim.sim.wheel_command)
