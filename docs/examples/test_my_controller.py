"""Tests of my own robot controllers on rob1a (copy this file into your project; docs/testing.md).

Installing rob1a (``pip install rob1a``) registers its pytest plugin: the fixtures
``rob1a_sim``, ``rob1a_stack``, ``ros_context`` and ``rob1a_domain`` need no import and no
conftest.py, and every test process runs in a ROS domain of its own, so ``pytest -n 2``
(with pytest-xdist) runs these side by side. Three kinds of test:

1. my own rclpy controller node, graded in the whole stack on a track generated from a seed;
2. my own program on the handout's ``rob1a_v02`` API, graded the same way with ``rob1a.run``;
3. the simulator stepped by hand, one lockstep tick at a time.
"""

from __future__ import annotations

import math

import pytest
from geometry_msgs.msg import Twist, Vector3
from rclpy.node import Node
from sensor_msgs.msg import Range

import rob1a
from rob1a import testing
from rob1a_interfaces.ros.controller import LockstepController

TRACK_SEED = 42


class ForwardToWall(Node):
    """My controller: forward until the front sonar reads less than ``stop_at`` metres.
    (In your project: ``from my_package.controller import MyController``.)"""

    def __init__(self, **kwargs) -> None:
        super().__init__("forward_to_wall", **kwargs)
        self.stop_at = self.declare_parameter("stop_at", 0.3).value
        self.front = math.inf
        self.lockstep = LockstepController(self, self.step)   # the sim waits for each command
        self.lockstep.subscribe(Range, "sonar/front", self.on_front)

    def on_front(self, msg: Range) -> None:
        self.front = msg.range   # +inf: nothing within the sonar's range

    def step(self, time_s: float) -> Twist:
        if self.front < self.stop_at:
            self.lockstep.publish_result("succeeded", f"stopped {self.front:.2f} m from the wall at t = {time_s:.2f} s")
            return Twist()
        return Twist(linear=Vector3(x=0.2))


MY_PROGRAM = '''
import time
import rob1a_v02 as rob1a

rb = rob1a.Rob1A()
while True:
    front = rb.get_sonar("front")   # 0: nothing within 1.5 m
    if front != 0 and front < 0.31:
        break
    rb.set_speed(50, 50)
    time.sleep(0.05)                # sim time: the sim steps while the program sleeps
rb.stop()
time.sleep(1.0)                     # come to rest, then end: the run is over
'''


@pytest.fixture
def lite_track(tmp_path):
    """A lite track never seen before, made from a seed (as ``rob1a track lite --seed 42``)."""
    return rob1a.write_track("lite", TRACK_SEED, tmp_path / "lite42.yaml")


def test_my_node_drives_to_the_first_corner_without_touching_a_wall(rob1a_stack, lite_track):
    stack = rob1a_stack(scene=str(lite_track), seed=TRACK_SEED, controller=ForwardToWall,
                        controller_params={"stop_at": 0.35})
    outcome = stack.run_to_end(timeout=120)
    testing.assert_succeeded(outcome)
    testing.assert_collisions(outcome, at_most=0)
    testing.assert_reached(outcome, "wp1", within=0.45)   # the first corner's red circle
    assert outcome.marks.per_waypoint["wp1"] > 0


def test_my_program_earns_the_first_waypoint(tmp_path, lite_track):
    program = tmp_path / "advance.py"
    program.write_text(MY_PROGRAM)
    outcome = rob1a.run(scene=str(lite_track), program=program, seed=TRACK_SEED, max_time=120)
    assert outcome.result == "finished", outcome.reason   # the program ended by itself
    testing.assert_collisions(outcome)
    testing.assert_reached(outcome, "wp1", within=0.45)
    testing.assert_stopped(outcome, by=outcome.sim_time_s - 0.5)   # at rest before the end
    testing.assert_marks(outcome, at_least=0.5)


def test_the_sim_stepped_by_hand(rob1a_sim, lite_track):
    sim = rob1a_sim(scene=str(lite_track), seed=TRACK_SEED)
    driver = sim.driver                # the lockstep participant "control": you send its commands
    driver.wait_first_tick()
    start = driver.pose                # the true pose (t, x, y, yaw) of the current tick
    driver.step(0.2, 0.0, ticks=20)    # 0.2 m/s for 20 ticks of 50 ms
    assert driver.time_s == pytest.approx(1.0)
    moved = math.hypot(driver.pose.x - start.x, driver.pose.y - start.y)
    assert 0.1 < moved < 0.25          # 0.2 m, times this run's battery level
    assert driver.latest["wheel_ticks"].position[0] > 0    # every sensor topic's latest message
    testing.assert_topic_rate(driver, "sonar/front", 10.0)   # a new sonar reading every 100 ms
    assert sim.collisions == 0
