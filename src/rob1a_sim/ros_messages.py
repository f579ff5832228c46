"""The sim's per-tick messages as serialized templates: the ROS side of the simulator's readings.

Each message is built once (constant fields set, a frame, covariances) and serialized by
rclpy; every tick only its numbers (stamp, readings, pose) are written into those bytes
(:class:`rob1a_interfaces.ros.serialized.MessageTemplate`). The topics and types are the
ordinary ones (docs/topics.md).
"""

from __future__ import annotations

import functools
import math
from typing import Any

from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, JointState, Range

from rob1a_interfaces import topics
from rob1a_interfaces.heading import compass_to_yaw, yaw_to_quaternion
from rob1a_interfaces.robot import SonarSpec
from rob1a_interfaces.ros import local_delivery, qos
from rob1a_interfaces.ros.serialized import MessageTemplate
from rob1a_sim.engine import NS_PER_S, Simulation, TickReadings
from rob1a_sim.odometry import TickOdometry

__all__ = ["SimTemplates", "compass_yaw_quaternion", "diagnostic", "range_message"]

STAMP = ["header.stamp.sec", "header.stamp.nanosec"]
POSE = ["pose.position.x", "pose.position.y", "pose.orientation.z", "pose.orientation.w"]


def range_message(spec: SonarSpec) -> Range:
    """The constant part of a sonar's ``sensor_msgs/Range`` (REP 117)."""
    msg = Range()
    msg.header.frame_id = f"sonar_{spec.name}"
    msg.radiation_type = Range.ULTRASOUND
    msg.field_of_view = float(spec.fov)
    msg.min_range = float(spec.min_range)
    msg.max_range = float(spec.max_range)
    msg.variance = float(spec.noise.sigma ** 2)
    return msg


class SimTemplates:
    """The sim's publishers and the templates of what they publish every tick."""

    def __init__(self, node: Any, sim: Simulation, *, ground_truth: bool = True) -> None:
        robot = sim.robot
        publisher = functools.partial(local_delivery.create_publisher, node)  # DDS, and in-process (speed_layers)
        self.clock_pub = publisher(Clock, topics.CLOCK, qos.CLOCK)
        self.sonar_pubs = {s.name: publisher(Range, topics.sonar(s.name), qos.SENSOR) for s in sim.sonars}
        self.heading_pub = publisher(Imu, topics.HEADING, qos.SENSOR) if robot.compass else None
        self.ticks_pub = publisher(JointState, topics.WHEEL_TICKS, qos.SENSOR)
        self.odom_pub = publisher(Odometry, topics.ODOM, qos.SENSOR)
        self.truth_pub = publisher(PoseStamped, topics.GROUND_TRUTH, qos.SENSOR) if ground_truth else None
        self._sonars = {s.name: MessageTemplate(range_message(s), STAMP + ["range"]) for s in sim.sonars}
        heading_variance = math.radians(robot.compass.sigma_deg) ** 2 if robot.compass else 0.0
        imu = Imu()
        imu.header.frame_id = "base_link"
        # A planar robot: roll and pitch are known to be zero; yaw has the compass noise.
        imu.orientation_covariance = [1e-9, 0.0, 0.0, 0.0, 1e-9, 0.0, 0.0, 0.0, max(heading_variance, 1e-9)]
        imu.angular_velocity_covariance[0] = -1.0  # not measured (sensor_msgs/Imu convention)
        imu.linear_acceleration_covariance[0] = -1.0
        ticks = JointState()
        ticks.header.frame_id = "base_link"
        ticks.name = ["left_wheel", "right_wheel"]
        ticks.position = [0.0, 0.0]
        ticks.velocity = [0.0, 0.0]
        odom = Odometry()
        odom.header.frame_id = "odom"
        odom.child_frame_id = "base_link"
        # Dead reckoning: small per-axis uncertainty; z, roll, pitch do not move.
        odom.pose.covariance[0] = odom.pose.covariance[7] = 1e-4
        odom.pose.covariance[35] = 1e-3
        odom.pose.covariance[14] = odom.pose.covariance[21] = odom.pose.covariance[28] = 1e-9
        truth = PoseStamped()
        truth.header.frame_id = "map"
        self._imu = MessageTemplate(imu, STAMP + ["orientation.z", "orientation.w"])
        self._ticks = MessageTemplate(ticks, STAMP + ["position[0]", "position[1]", "velocity[0]", "velocity[1]"])
        self._odom = MessageTemplate(odom, STAMP + ["pose." + f for f in POSE]
                                     + ["twist.twist.linear.x", "twist.twist.angular.z"])
        self._truth = MessageTemplate(truth, STAMP + POSE)
        self._clock = MessageTemplate(Clock(), ["clock.sec", "clock.nanosec"])
        self._names = {pub: pub.topic_name for pub in [*self.sonar_pubs.values(), self.heading_pub, self.ticks_pub,
                                                       self.odom_pub, self.truth_pub] if pub is not None}
        self._topic_texts: dict[tuple[tuple[str, ...], bool], str] = {}

    def tick(self, r: TickReadings, odometry: TickOdometry,
             heading: tuple[float, float] | None) -> tuple[list[tuple[Any, bytes]], str]:
        """The (publisher, bytes) pairs of tick ``r`` in publication order, /clock last, and
        the space-led text of the data topics (the manifest's topic list)."""
        sec, nanosec = divmod(r.time_ns, NS_PER_S)
        out: list[tuple[Any, bytes]] = []
        ranges = r.sonar_ranges
        for name in r.fresh_sonars:
            out.append((self.sonar_pubs[name], self._sonars[name].encode((sec, nanosec, ranges[name]))))
        if self.heading_pub is not None and heading is not None:
            out.append((self.heading_pub, self._imu.encode((sec, nanosec, *heading))))
        out.append((self.ticks_pub, self._ticks.encode((sec, nanosec, float(r.ticks[0]), float(r.ticks[1]),
                                                        r.wheel_speeds[0], r.wheel_speeds[1]))))
        o = odometry
        _, _, z, w = yaw_to_quaternion(o.yaw)
        out.append((self.odom_pub, self._odom.encode((sec, nanosec, o.x, o.y, z, w, o.linear, o.angular))))
        if self.truth_pub is not None:
            _, _, z, w = yaw_to_quaternion(r.pose.yaw)
            out.append((self.truth_pub, self._truth.encode((sec, nanosec, r.pose.x, r.pose.y, z, w))))
        # The manifest's topics depend only on which sensors were fresh: named once per set.
        key = (r.fresh_sonars, heading is not None)
        text = self._topic_texts.get(key)
        if text is None:
            text = self._topic_texts[key] = "".join(" " + self._names[pub] for pub, _ in out)
        out.append((self.clock_pub, self._clock.encode((sec, nanosec))))
        return out, text


def compass_yaw_quaternion(r: TickReadings) -> tuple[float, float] | None:
    """(z, w) of the compass heading as an ENU orientation, None when no fresh reading."""
    if r.heading_deg is None or not r.heading_fresh:
        return None
    _, _, z, w = yaw_to_quaternion(compass_to_yaw(r.heading_deg))
    return z, w


def diagnostic(name: str, hardware_id: str, message: str, values: dict[str, str]) -> DiagnosticStatus:
    """A ``diagnostic_msgs/DiagnosticStatus`` with ``values`` as its key/value pairs."""
    msg = DiagnosticStatus(name=name, hardware_id=hardware_id, message=message)
    msg.values = [KeyValue(key=k, value=v) for k, v in values.items()]
    return msg
