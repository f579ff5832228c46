"""A learner's own controller node: drive forward and stop 0.3 m before the wall ahead.

Run it in lockstep with the simulator, in one process with ``rob1a run`` or in its own
terminal next to ``rob1a-sim --ros-args -p lockstep:=true -p mode:=fast``:

    python stop_at_wall_node.py --ros-args -p use_sim_time:=true
"""

from __future__ import annotations

import math

import rclpy
from geometry_msgs.msg import Twist, Vector3
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from sensor_msgs.msg import Range

from rob1a_interfaces.ros.controller import LockstepController


class StopAtWall(Node):
    """Forward at 0.2 m/s until the front sonar reads less than ``stop_at`` metres."""

    def __init__(self, **kwargs) -> None:
        super().__init__("stop_at_wall", **kwargs)
        self.stop_at = self.declare_parameter("stop_at", 0.3).value
        self.front = math.inf
        self.lockstep = LockstepController(self, self.step)
        self.lockstep.subscribe(Range, "sonar/front", self.on_front)

    def on_front(self, msg: Range) -> None:
        self.front = msg.range  # +inf: nothing within the sonar's range (REP 117)

    def step(self, time_s: float) -> Twist:
        if self.front < self.stop_at:
            self.lockstep.publish_result("succeeded", f"stopped {self.front:.2f} m from the wall at t = {time_s:.2f} s")
            return Twist()
        return Twist(linear=Vector3(x=0.2))


def main() -> None:
    rclpy.init()
    node = StopAtWall()
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
