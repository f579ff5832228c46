"""A synthetic run bag with known answers (20 s, two tasks, two collisions, a result), for
the tests of the recording tools and of their bad input."""

from __future__ import annotations

import json
import math

from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry
from rclpy.serialization import serialize_message
from rosgraph_msgs.msg import Clock
from std_msgs.msg import String

from rob1a_recording import BagWriter
from rob1a_recording.msgdefs import message_definition

TYPES = {"/clock": "rosgraph_msgs/msg/Clock", "/ground_truth": "geometry_msgs/msg/PoseStamped",
         "/odom": "nav_msgs/msg/Odometry", "/control/state": "std_msgs/msg/String",
         "/control/result": "std_msgs/msg/String", "/sim/status": "diagnostic_msgs/msg/DiagnosticStatus"}


def pose_xy(t: float) -> tuple[float, float, float]:
    """1 m east in 10 s, then 1 m north in 10 s."""
    if t <= 10.0:
        return 0.1 * t, 0.0, 0.0
    return 1.0, 0.1 * (t - 10.0), math.pi / 2


def make_run(folder, *, close: bool = True):
    """20 s of a synthetic run: ticks of 0.1 s, two tasks, two collisions, a result."""
    writer = BagWriter(folder, run_metadata={"scene": "basic", "robot": "rob1a", "seed": 7})
    ch = {}
    for topic, msgtype in TYPES.items():
        text, digest = message_definition(msgtype)
        ch[topic] = writer.add_topic(topic, msgtype, msgdef=text, type_hash=digest)
    collisions = 0
    for i in range(201):
        t = i / 10
        ns = i * 100_000_000
        sec, nsec = divmod(ns, 10**9)
        x, y, yaw = pose_xy(t)
        truth = PoseStamped()
        truth.header.stamp.sec, truth.header.stamp.nanosec = sec, nsec
        truth.header.frame_id = "map"
        truth.pose.position.x, truth.pose.position.y = x, y
        truth.pose.orientation.z, truth.pose.orientation.w = math.sin(yaw / 2), math.cos(yaw / 2)
        odom = Odometry()
        odom.header = truth.header
        odom.pose.pose = truth.pose
        writer.write(ch["/ground_truth"], ns, serialize_message(truth))
        writer.write(ch["/odom"], ns, serialize_message(odom))
        clock = Clock()
        clock.clock = truth.header.stamp
        writer.write(ch["/clock"], ns, serialize_message(clock))
        if i == 0:
            writer.write(ch["/control/state"], ns, serialize_message(String(data="0 east moving")))
        if i == 100:
            writer.write(ch["/control/state"], ns, serialize_message(String(data="1 north moving")))
        if i in (55, 150):
            collisions += 1
        if i % 10 == 0 or i in (55, 150):
            status = DiagnosticStatus(name="rob1a_sim", hardware_id="rob1a")
            status.values = [KeyValue(key="sim_time", value=f"{t:.3f}"), KeyValue(key="collisions",
                             value=str(collisions)), KeyValue(key="seed", value="7")]
            writer.write(ch["/sim/status"], ns, serialize_message(status))
    writer.write(ch["/control/state"], ns, serialize_message(String(data="1 north succeeded")))
    writer.write(ch["/control/result"], ns, serialize_message(String(data=json.dumps(
        {"scenario": "ell", "result": "succeeded", "reason": "all 2 tasks succeeded", "sim_time_s": 20.0}))))
    if close:
        writer.close()
    return writer
