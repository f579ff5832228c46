"""SquareDriverNode-style lockstep participant used by ``rob1a drive``: sides by wheel ticks,
90 degree turns by wheel ticks, as the lab teaches (never by time: the battery varies)."""

from __future__ import annotations

import math

from geometry_msgs.msg import Twist
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Header

from rob1a_interfaces import topics
from rob1a_interfaces.lockstep import TickBarrier, format_ack, parse_manifest
from rob1a_interfaces.ros import qos

__all__ = ["SquareDriver"]


class SquareDriver(Node):
    """Drives four sides and four right turns, counting wheel ticks; acks every tick."""

    def __init__(self, *, context, side: float, robot) -> None:
        super().__init__("square_driver", context=context)
        w = robot.wheels
        ticks_per_metre = w.ticks_per_rev / (math.tau * w.radius)
        self._side_ticks = side * ticks_per_metre
        self._turn_ticks = (math.pi / 2) * (w.track / 2) * ticks_per_metre
        self._speed = 0.5 * w.max_speed * w.radius
        self._turn_rate = 2 * self._speed / w.track
        self._segments = [("side", i // 2 + 1) if i % 2 == 0 else ("turn", i // 2 + 1) for i in range(8)]
        self._segment = 0
        self._start: tuple[float, float] | None = None
        self._ticks = (0.0, 0.0)
        self._sent = 0
        self.done = False
        self.log: list[str] = []
        self._cmd = self.create_publisher(Twist, topics.CMD_VEL, qos.COMMAND)
        self._ack = self.create_publisher(Header, topics.LOCKSTEP_ACK, qos.LOCKSTEP)
        ticks_sub = self.create_subscription(JointState, topics.WHEEL_TICKS, self._on_ticks, qos.SENSOR)
        tick_sub = self.create_subscription(Header, topics.LOCKSTEP_TICK, self._on_tick, qos.LOCKSTEP)
        self._barrier = TickBarrier([tick_sub.topic_name], [ticks_sub.topic_name])
        self._ticks_topic = ticks_sub.topic_name
        self._tick_topic = tick_sub.topic_name
        self._last_ack: Header | None = None

    def _on_ticks(self, msg: JointState) -> None:
        stamp = msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec
        if not self._barrier.is_stale(stamp):
            self._ticks = (msg.position[0], msg.position[1])
        self._barrier.add_message(self._ticks_topic, stamp)
        self._run()

    def _on_tick(self, msg: Header) -> None:
        stamp = msg.stamp.sec * 10**9 + msg.stamp.nanosec
        if self._barrier.is_stale(stamp) and self._last_ack is not None:
            self._ack.publish(self._last_ack)  # the sim re-sent a tick we already answered
            return
        self._barrier.add_tick(self._tick_topic, stamp, parse_manifest(msg.frame_id).topics)
        self._run()

    def _run(self) -> None:
        stamp = self._barrier.pop_complete()
        if stamp is None:
            return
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
        self._cmd.publish(twist)
        self._sent += 1
        ack = Header()
        ack.stamp.sec, ack.stamp.nanosec = divmod(stamp, 10**9)
        ack.frame_id = format_ack("control", self._sent)
        self._ack.publish(ack)
        self._last_ack = ack

    def _next(self, line: str) -> None:
        self.log.append(line)
        self._segment += 1
        self._start = None
        if self._segment == len(self._segments):
            self.done = True
