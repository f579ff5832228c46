"""The lockstep participant of ``rob1a drive``: a square by wheel ticks, as the lab teaches
(sides and 90 degree turns counted in wheel ticks, never timed: the battery varies)."""

from __future__ import annotations

import math

from geometry_msgs.msg import Twist
from rclpy.node import Node
from sensor_msgs.msg import JointState

from rob1a_interfaces import topics
from rob1a_interfaces.robot import RobotSpec
from rob1a_interfaces.ros import qos
from rob1a_interfaces.ros.lockstep import ParticipantEndpoint

__all__ = ["SquareDriver"]


class SquareDriver(Node):
    """Drives four sides and four right turns, counting wheel ticks; acks every tick."""

    def __init__(self, *, context, side: float, robot: RobotSpec) -> None:
        super().__init__("square_driver", context=context)
        w = robot.wheels
        ticks_per_metre = w.ticks_per_rev / (math.tau * w.radius)
        self._side_ticks = side * ticks_per_metre
        self._turn_ticks = (math.pi / 2) * (w.track / 2) * ticks_per_metre
        self._speed = 0.5 * w.max_speed * w.radius
        self._turn_rate = 2 * self._speed / w.track
        self._segments = [("side" if i % 2 == 0 else "turn", i // 2 + 1) for i in range(8)]
        self._segment = 0
        self._start: tuple[float, float] | None = None
        self._ticks = (0.0, 0.0)
        self.done = False
        self.log: list[str] = []
        self._lockstep = ParticipantEndpoint(self, participant="control", on_complete=self._on_tick,
                                             command_publisher=self.create_publisher(Twist, topics.CMD_VEL,
                                                                                     qos.COMMAND))
        self._lockstep.subscribe(JointState, topics.WHEEL_TICKS, self._on_ticks)
        self._lockstep.start()

    def _on_ticks(self, msg: JointState) -> None:
        self._ticks = (msg.position[0], msg.position[1])

    def _on_tick(self, stamp: int) -> bool:
        twist = Twist()
        if self._segment < len(self._segments):
            kind, number = self._segments[self._segment]
            if self._start is None:
                self._start = self._ticks
            left = self._ticks[0] - self._start[0]
            right = self._ticks[1] - self._start[1]
            if kind == "side" and (left + right) / 2 >= self._side_ticks:
                self._next(f"t={stamp / 1e9:6.2f} s  side {number} done ({(left + right) / 2:.0f} ticks)")
            elif kind == "turn" and (left - right) / 2 >= self._turn_ticks:
                self._next(f"t={stamp / 1e9:6.2f} s  turn {number} done ({(left - right) / 2:.0f} ticks)")
            elif kind == "side":
                twist.linear.x = self._speed
            else:
                twist.angular.z = -self._turn_rate  # right turn: clockwise
        self._lockstep.send_command(twist)
        self._lockstep.ack(stamp)
        return True

    def _next(self, line: str) -> None:
        self.log.append(line)
        self._segment += 1
        self._start = None
        if self._segment == len(self._segments):
            self.done = True
