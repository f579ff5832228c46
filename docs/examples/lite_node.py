"""A learner's controller for the lite challenge, as a typed rclpy node (docs/own_controller.md).

Drive along the corridor to the wall ahead, turn 90 degrees in place (by wheel-tick
odometry, to a multiple of 90 degrees from the start) to the side that is open, and so on until the dead end at the finish: front, left and right all
see a wall. Reads the filtered sonars (the run's filter node) and the wheel ticks, writes
``cmd_vel``, and ends the run with ``control/result``.

    rob1a run --scene lite1 --node docs/examples/lite_node.py:LiteNode        # one process
    rob1a run --scene lite1 --node-cmd "python docs/examples/lite_node.py"    # its own process
    python docs/examples/lite_node.py --ros-args -p use_sim_time:=true        # next to rob1a-sim and rob1a-filters
"""

from __future__ import annotations

import math

import rclpy
from geometry_msgs.msg import Twist, Vector3
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from sensor_msgs.msg import JointState, Range

from rob1a_interfaces.ros.controller import LockstepController

M_PER_TICK = 2 * math.pi * 0.03 / 200   # Rob1A: wheel radius 0.03 m, 200 ticks per wheel turn
TRACK = 0.15                             # m between the wheels


def clamp(value: float, limit: float) -> float:
    return max(-limit, min(limit, value))


class LiteNode(Node):
    """Corner to corner along the lite corridor, then stop at the dead end."""

    def __init__(self) -> None:
        super().__init__("lite_controller")
        self.stop_at = self.declare_parameter("stop_at", 0.33).value     # m, front sonar at the corner
        self.speed = self.declare_parameter("speed", 0.25).value         # m/s on the straight
        self.range = {"front": math.inf, "left": math.inf, "right": math.inf}
        self.ticks: tuple[float, float] | None = None
        self.yaw = 0.0        # rad, counter-clockwise from the start, by odometry
        self.heading = 0.0    # rad, the corridor's direction: a multiple of 90 degrees
        self.state, self.since = "settle", 0.0
        # filtered=True: each tick also waits for the filter node's outputs (exact runs).
        self.lockstep = LockstepController(self, self.step, filtered=True)
        for name in self.range:
            self.lockstep.subscribe(Range, f"filtered/sonar/{name}", lambda msg, n=name: self.on_range(n, msg))
        self.lockstep.subscribe(JointState, "wheel_ticks", self.on_ticks)

    def on_range(self, name: str, msg: Range) -> None:
        self.range[name] = msg.range          # +inf: nothing within 1.5 m (REP 117)

    def on_ticks(self, msg: JointState) -> None:
        left, right = msg.position[0], msg.position[1]
        if self.ticks is not None:
            self.yaw += ((right - self.ticks[1]) - (left - self.ticks[0])) * M_PER_TICK / TRACK
        self.ticks = (left, right)

    def go(self, state: str, time_s: float) -> Twist:
        self.state, self.since = state, time_s
        return Twist()

    def step(self, time_s: float) -> Twist:
        front, left, right = self.range["front"], self.range["left"], self.range["right"]
        error = math.atan2(math.sin(self.heading - self.yaw), math.cos(self.heading - self.yaw))
        if self.state == "settle":            # standing: the filters see the new view (0.6 s)
            if time_s - self.since < 0.6:
                return Twist()
            if front > self.stop_at + 0.1:
                return self.go("drive", time_s)
            if left < 0.6 and right < 0.6:    # walls ahead and on both sides: the finish
                self.lockstep.publish_result("succeeded", f"dead end at t = {time_s:.2f} s")
                return self.go("done", time_s)
            self.heading += math.pi / 2 if left > right else -math.pi / 2   # to the open side
            return self.go("turn", time_s)
        if self.state == "drive":
            if front < self.stop_at:
                return self.go("settle", time_s)
            steer = 2.0 * error
            if left + right < 0.8:            # walls on both sides: keep to the middle
                steer += clamp(1.0 * (left - right), 0.1)
            speed = self.speed if front > 0.6 else 0.08
            return Twist(linear=Vector3(x=speed), angular=Vector3(z=clamp(steer, 0.4)))
        if self.state == "turn":              # in place, to the new heading
            if abs(error) < 0.01:
                return self.go("settle", time_s)
            rate = clamp(3.0 * error, 1.5)
            return Twist(angular=Vector3(z=math.copysign(max(abs(rate), 0.15), rate)))
        return Twist()                        # done: stand still


def main() -> None:
    rclpy.init()
    node = None
    try:
        node = LiteNode()   # inside the try: a Ctrl-C while it is being built ends cleanly too
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass  # Ctrl-C, or the context shut down from outside: a clean end, no traceback
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
