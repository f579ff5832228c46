"""SimNode: the simulator core on ROS 2 topics, owning /clock and the lockstep.

This module only converts: parameters -> Simulation, Simulation readings -> messages,
``cmd_vel`` -> wheel speeds. The protocol is described in :mod:`rob1a_interfaces.lockstep`
and docs/lockstep.md; topics in docs/topics.md.
"""

from __future__ import annotations

import json
import math
import time

from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseStamped, Twist
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, JointState, Range
from std_msgs.msg import Header, String

from rob1a_interfaces import topics
from rob1a_interfaces.lockstep import ProtocolError, format_manifest, parse_ack
from rob1a_interfaces.ros import qos
from rob1a_interfaces.ros.entry import run_node
from rob1a_interfaces.ros.params import ParamSpec, declare_parameters
from rob1a_interfaces.ros.serialized import MessageTemplate, decode_header, encode_header
from rob1a_sim.engine import NS_PER_S, Simulation, SimulationError, TickReadings
from rob1a_interfaces.heading import compass_to_yaw, yaw_to_quaternion
from rob1a_sim.odometry import TickOdometry
from rob1a_interfaces.robot import load_robot
from rob1a_sim.scene import load_scene
from rob1a_sim.scene_description import describe_scene

__all__ = ["SimNode", "main", "PARAMETERS"]

PARAMETERS = (
    ParamSpec("scene", "basic", "Scene name (config/scenes/<name>.yaml) or path to a scene file", read_only=True),
    ParamSpec("robot", "rob1a", "Robot name (config/robots/<name>.yaml) or path to a robot file", read_only=True),
    ParamSpec("seed", 0, "Seed of every random draw (battery, compass bias, sensor noise)", read_only=True,
              minimum=0, maximum=2**31 - 1),
    ParamSpec("mode", "realtime", "realtime: paced by the wall clock (x real_time_factor); fast: as fast as "
              "the CPU goes", choices=("realtime", "fast")),
    ParamSpec("real_time_factor", 1.0, "Sim seconds per wall second in realtime mode", minimum=0.0,
              maximum=1000.0, exclusive_minimum=True),
    ParamSpec("tick_period", 0.05, "Seconds of sim time per tick (sensor publication and lockstep period)",
              read_only=True, minimum=0.001, maximum=1.0),
    ParamSpec("physics_step", 0.05, "Physics substep in seconds; tick_period must be a multiple of it",
              read_only=True, minimum=0.0005, maximum=1.0),
    ParamSpec("lockstep", False, "Do not step past a tick until every participant acknowledged it",
              read_only=True),
    ParamSpec("lockstep_participants", ["control"], "Participant names whose ack each tick waits for",
              read_only=True),
    ParamSpec("lockstep_start_participants", [""], "Names whose ack only the first tick waits for (a "
              "recorder: the run starts once it listens, then it never slows the run)", read_only=True),
    ParamSpec("lockstep_resend", 0.25, "Wall seconds after which an unacknowledged tick is published again",
              minimum=0.01, maximum=60.0),
    ParamSpec("cmd_timeout", 1.0, "Sim seconds without cmd_vel after which the robot is stopped (watchdog)",
              minimum=0.0, maximum=3600.0, exclusive_minimum=True),
    ParamSpec("duration", 0.0, "Sim seconds after which the simulation stops stepping (0 = never)",
              minimum=0.0, maximum=1e7),
    ParamSpec("publish_ground_truth", True, "Publish the true pose on ground_truth", read_only=True),
    ParamSpec("stop_on_result", False, "Stop stepping once a controller publishes control/result (the end "
              "of a run)", read_only=True),
)


STAMP = ["header.stamp.sec", "header.stamp.nanosec"]


class SimNode(Node):
    """Publishes the robot's sensors, odometry, ground truth and /clock; drives on cmd_vel.

    In lockstep the node steps from tick T to the next only after an ack for T from every
    participant (see :mod:`rob1a_interfaces.lockstep`); ``fast`` mode then runs as fast as
    the acks come, ``realtime`` mode paces the ticks by the wall clock.
    """

    def __init__(self, **kwargs) -> None:
        kwargs.setdefault("node_name", "sim")
        name = kwargs.pop("node_name")
        super().__init__(name, **kwargs)
        # The sim owns time: its own clock is the wall clock, whatever was passed.
        self.set_parameters([Parameter("use_sim_time", value=False)])
        p = declare_parameters(self, PARAMETERS)
        robot = load_robot(p["robot"])
        scene = load_scene(p["scene"])
        try:
            self.sim = Simulation(robot, scene, p["seed"], tick_period=p["tick_period"],
                                  physics_step=p["physics_step"])
        except SimulationError as exc:
            raise SimulationError(f"robot {robot.file}, scene {scene.file}: {exc}") from None
        self._robot = robot
        self._lockstep = p["lockstep"]
        self._participants = tuple(p["lockstep_participants"])
        self._start_participants = tuple(n for n in p["lockstep_start_participants"] if n)
        self._first_tick_participants = self._participants + self._start_participants
        self._resend_after = p["lockstep_resend"]
        self._cmd_timeout_ns = round(p["cmd_timeout"] * NS_PER_S)
        self._duration_ns = round(p["duration"] * NS_PER_S)
        self._mode = p["mode"]
        self._rtf = p["real_time_factor"]
        self._stop_on_result = p["stop_on_result"]

        self._clock_pub = self.create_publisher(Clock, topics.CLOCK, qos.CLOCK)
        self._sonar_pubs = {s.name: self.create_publisher(Range, topics.sonar(s.name), qos.SENSOR)
                            for s in self.sim.sonars}
        self._heading_pub = (self.create_publisher(Imu, topics.HEADING, qos.SENSOR)
                             if robot.compass is not None else None)
        self._ticks_pub = self.create_publisher(JointState, topics.WHEEL_TICKS, qos.SENSOR)
        self._odom_pub = self.create_publisher(Odometry, topics.ODOM, qos.SENSOR)
        self._truth_pub = (self.create_publisher(PoseStamped, topics.GROUND_TRUTH, qos.SENSOR)
                           if p["publish_ground_truth"] else None)
        self._tick_pub = self.create_publisher(Header, topics.LOCKSTEP_TICK, qos.LOCKSTEP)
        self._status_pub = self.create_publisher(DiagnosticStatus, topics.SIM_STATUS, qos.STATUS)
        self._marks_pub = self.create_publisher(DiagnosticStatus, topics.SIM_MARKS, qos.STATUS)
        self._events_pub = self.create_publisher(String, topics.SIM_EVENTS, qos.EVENTS)
        # The scene and robot geometry, once and latched, for viewers (rob1a view).
        self._scene_pub = self.create_publisher(String, topics.SIM_SCENE, qos.STATUS)
        self._scene_pub.publish(String(data=json.dumps(describe_scene(scene, robot))))
        # The end of a run (the controller's result) freezes the marks.
        self.create_subscription(String, topics.CONTROL_RESULT, self._on_control_result, qos.STATUS)
        self.create_subscription(Twist, topics.CMD_VEL, self._on_cmd_vel, qos.COMMAND, raw=True)
        self.create_subscription(Header, topics.LOCKSTEP_ACK, self._on_ack, qos.LOCKSTEP, raw=True)
        self._twist = MessageTemplate(Twist(), ["linear.x", "angular.z"])

        self._heading_variance = math.radians(robot.compass.sigma_deg) ** 2 if robot.compass else 0.0
        self._templates = self._message_templates()
        self._sonar_templates = {s.name: MessageTemplate(self._range_template(s), STAMP + ["range"])
                                 for s in self.sim.sonars}
        self._manifest_topics: dict[tuple[tuple[str, ...], bool], str] = {}
        self._topic_names = {pub: pub.topic_name for pub in
                             [*self._sonar_pubs.values(), self._heading_pub, self._ticks_pub, self._odom_pub,
                              self._truth_pub] if pub is not None}
        self._odometry = TickOdometry(robot.wheels)
        self._acks: dict[str, tuple[int, int]] = {}
        self._cmd_received = 0
        self._last_cmd_ns = 0
        self._watchdog_tripped = False
        self._warned: set[str] = set()
        self._last_status_ns = -NS_PER_S
        self._last_collisions = 0
        self._finished = False
        self._last_messages: list[tuple[object, bytes]] = []
        self._published_at = time.monotonic()
        self.stalls = 0
        self._marks_published = False

        self._publish_tick(self.sim.readings)
        if self._mode == "realtime":
            self._step_timer = self.create_timer(self.sim.tick_period / self._rtf, self._on_realtime_timer)
        elif not self._lockstep:
            self._step_timer = self.create_timer(0.0, self._advance)
        if self._lockstep:
            self._resend_timer = self.create_timer(min(self._resend_after, 0.05), self._maybe_resend)
        self.get_logger().info(
            f"{robot.name} in scene {scene.name!r}, seed {self.sim.seed}: battery {self.sim.battery:.3f}, "
            f"compass bias {self.sim.compass_bias_deg:+.2f} deg; mode {self._mode}"
            + (f", lockstep with {', '.join(self._participants + self._start_participants)}"
               if self._lockstep else "")
        )

    # -- inputs ---------------------------------------------------------------------------

    def _on_cmd_vel(self, data: bytes) -> None:
        self._cmd_received += 1
        v, w = self._twist.decode(data)
        if not (math.isfinite(v) and math.isfinite(w)):
            self.get_logger().warning(f"ignored cmd_vel with non-finite values (linear.x={v}, angular.z={w})",
                                      throttle_duration_sec=1.0)
        else:
            self.sim.command_twist(v, w)
            self._last_cmd_ns = self.sim.time_ns
            if self._watchdog_tripped:
                self._watchdog_tripped = False
                self.get_logger().info("cmd_vel is back: watchdog released")
        if self._lockstep and self._mode == "fast":
            self._advance_if_acked()

    def _on_control_result(self, msg: String) -> None:
        self.finish_marks("the controller published its result")
        if self._stop_on_result and not self._finished:
            self._finished = True
            self._publish_status(self.sim.readings, force=True)
            self.get_logger().info(f"control result at t = {self.sim.time:.3f} s: stopped stepping")

    def finish_marks(self, why: str) -> None:
        """Freeze the marks (stop waypoints marked where the robot is now) and publish them."""
        if self.sim.marks.finalized:
            return
        self.sim.finish_marks()
        self._publish_marks(why)

    def _on_ack(self, data: bytes) -> None:
        stamp, frame_id = decode_header(data)
        try:
            ack = parse_ack(frame_id)
        except ProtocolError as exc:
            self._warn_once("bad-ack", f"ignored malformed lockstep ack: {exc}")
            return
        if ack.participant not in self._first_tick_participants:
            self._warn_once(f"who-{ack.participant}", f"ignored ack from unknown participant {ack.participant!r}")
            return
        self._acks[ack.participant] = (stamp, ack.commands_sent)
        if self._mode == "fast":
            self._advance_if_acked()

    # -- stepping ---------------------------------------------------------------------------

    def acked(self) -> bool:
        """True when every participant acknowledged the current tick and its commands arrived."""
        now = self.sim.time_ns
        expected = 0
        names = self._first_tick_participants if now == 0 else self._participants
        for name in names:
            ack = self._acks.get(name)
            if ack is None or ack[0] != now:
                return False
            expected += ack[1]
        return self._cmd_received >= expected

    def _advance_if_acked(self) -> None:
        if self.acked():
            self._advance()

    def _on_realtime_timer(self) -> None:
        if self._lockstep and not self.acked():
            self.stalls += 1
            return
        self._advance()

    def _advance(self) -> None:
        if self._finished:
            return
        sim = self.sim
        if self._duration_ns and sim.time_ns >= self._duration_ns:
            self._finished = True
            self.finish_marks("duration reached")
            self._publish_status(sim.readings, force=True)
            self.get_logger().info(f"duration reached at t = {sim.time:.3f} s: stopped stepping")
            return
        if (sim.time_ns - self._last_cmd_ns > self._cmd_timeout_ns and not self._watchdog_tripped
                and sim.wheel_command != (0.0, 0.0)):
            sim.stop()
            self._watchdog_tripped = True
            self.get_logger().warning(f"no cmd_vel for {self._cmd_timeout_ns / NS_PER_S:g} s: robot stopped")
        self._publish_tick(sim.step())

    @property
    def finished(self) -> bool:
        """True once ``duration`` was reached."""
        return self._finished

    def _maybe_resend(self) -> None:
        if self._finished or self.acked():
            return
        if time.monotonic() - self._published_at >= self._resend_after:
            for pub, msg in self._last_messages:
                pub.publish(msg)
            self._published_at = time.monotonic()

    # -- outputs ----------------------------------------------------------------------------

    def _range_template(self, spec) -> Range:
        msg = Range()
        msg.header.frame_id = f"sonar_{spec.name}"
        msg.radiation_type = Range.ULTRASOUND
        msg.field_of_view = float(spec.fov)
        msg.min_range = float(spec.min_range)
        msg.max_range = float(spec.max_range)
        msg.variance = float(spec.noise.sigma ** 2)
        return msg

    def _publish_tick(self, r: TickReadings) -> None:
        # Serialized templates (rob1a_interfaces.ros.serialized): each message is its
        # constant bytes with this tick's numbers written in, not a Python message that
        # rclpy would convert field by field.
        sec, nanosec = divmod(r.time_ns, NS_PER_S)
        t = self._templates
        out: list[tuple[object, bytes]] = []
        for name in r.fresh_sonars:
            out.append((self._sonar_pubs[name], self._sonar_templates[name].encode((sec, nanosec,
                                                                                     r.sonar_ranges[name]))))
        if self._heading_pub is not None and r.heading_fresh:
            _, _, z, w = yaw_to_quaternion(compass_to_yaw(r.heading_deg))
            out.append((self._heading_pub, t["imu"].encode((sec, nanosec, z, w))))
        out.append((self._ticks_pub, t["ticks"].encode((sec, nanosec, float(r.ticks[0]), float(r.ticks[1]),
                                                        r.wheel_speeds[0], r.wheel_speeds[1]))))
        o = self._odometry
        o.update(r.ticks, self.sim.tick_period)
        _, _, z, w = yaw_to_quaternion(o.yaw)
        out.append((self._odom_pub, t["odom"].encode((sec, nanosec, o.x, o.y, z, w, o.linear, o.angular))))
        if self._truth_pub is not None:
            _, _, z, w = yaw_to_quaternion(r.pose.yaw)
            out.append((self._truth_pub, t["truth"].encode((sec, nanosec, r.pose.x, r.pose.y, z, w))))
        # The manifest's topics depend only on which sensors were fresh: named once per set.
        key = (r.fresh_sonars, r.heading_fresh)
        topic_list = self._manifest_topics.get(key)
        if topic_list is None:
            topic_list = self._manifest_topics[key] = format_manifest(0, [self._topic_names[pub] for pub, _ in out])[1:]
        out.append((self._clock_pub, t["clock"].encode((sec, nanosec))))
        out.append((self._tick_pub, encode_header(r.time_ns, f"{r.tick}{topic_list}")))
        for pub, data in out:
            pub.publish(data)
        self._last_messages = out
        self._published_at = time.monotonic()
        self._publish_status(r)
        if self.sim.marks.waypoints and (r.tick == 0 or self.sim.has_mark_events):
            self._publish_marks()

    def _message_templates(self) -> dict[str, MessageTemplate]:
        """The messages published every tick: constant fields set once, the per-tick
        numbers (stamp, readings, pose) written into their serialized bytes each tick."""
        imu = Imu()
        imu.header.frame_id = "base_link"
        # A planar robot: roll and pitch are known to be zero; yaw has the compass noise.
        imu.orientation_covariance = [1e-9, 0.0, 0.0, 0.0, 1e-9, 0.0, 0.0, 0.0, max(self._heading_variance, 1e-9)]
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
        pose = ["pose.position.x", "pose.position.y", "pose.orientation.z", "pose.orientation.w"]
        return {
            "imu": MessageTemplate(imu, STAMP + ["orientation.z", "orientation.w"]),
            "ticks": MessageTemplate(ticks, STAMP + ["position[0]", "position[1]", "velocity[0]", "velocity[1]"]),
            "odom": MessageTemplate(odom, STAMP + ["pose." + f for f in pose] + ["twist.twist.linear.x",
                                                                                 "twist.twist.angular.z"]),
            "truth": MessageTemplate(truth, STAMP + pose),
            "clock": MessageTemplate(Clock(), ["clock.sec", "clock.nanosec"]),
        }

    def _publish_marks(self, why: str = "") -> None:
        events = self.sim.take_mark_events()
        if not events and not why and self._marks_published:
            return
        self._marks_published = True
        for event in events:
            self._events_pub.publish(String(data=f"t={event.time:.2f} s: {event.text}"))
        if why:
            self._events_pub.publish(String(data=f"t={self.sim.time:.2f} s: marks final ({why})"))
        marks = self.sim.marks
        msg = DiagnosticStatus()
        msg.name = "rob1a_marks"
        msg.hardware_id = self.sim.scene.name
        msg.message = "final" if marks.finalized else "running"
        values = [KeyValue(key=f"wp{i + 1}", value=f"{m:.4f}") for i, m in enumerate(marks.marks)]
        values += [KeyValue(key="total", value=f"{marks.total:.4f}"),
                   KeyValue(key="waypoints", value=str(len(marks.waypoints))),
                   KeyValue(key="points", value=f"{marks.points:g}"),
                   KeyValue(key="score", value=f"{marks.score:.4f}"),
                   KeyValue(key="challenge", value=self.sim.scene.challenge)]
        msg.values = values
        self._marks_pub.publish(msg)

    def _publish_status(self, r: TickReadings, force: bool = False) -> None:
        if not force and r.time_ns - self._last_status_ns < NS_PER_S and r.collisions == self._last_collisions:
            return
        self._last_status_ns = r.time_ns
        self._last_collisions = r.collisions
        msg = DiagnosticStatus()
        msg.level = DiagnosticStatus.WARN if r.in_contact else DiagnosticStatus.OK
        msg.name = "rob1a_sim"
        msg.hardware_id = self._robot.name
        msg.message = "finished" if self._finished else ("in contact with a wall" if r.in_contact else "running")
        values = {
            "sim_time": f"{r.time:.3f}",
            "tick": str(r.tick),
            "battery": f"{self.sim.battery:.6f}",
            "compass_bias_deg": f"{self.sim.compass_bias_deg:.6f}",
            "collisions": str(r.collisions),
            "in_contact": str(r.in_contact).lower(),
            "seed": str(self.sim.seed),
            "watchdog_stopped": str(self._watchdog_tripped).lower(),
        }
        msg.values = [KeyValue(key=k, value=v) for k, v in values.items()]
        self._status_pub.publish(msg)

    def _warn_once(self, key: str, text: str) -> None:
        if key not in self._warned:
            self._warned.add(key)
            self.get_logger().warning(text)


def main(args: list[str] | None = None) -> int:
    """Console script ``rob1a-sim``: ``rob1a-sim --ros-args -p scene:=basic -p seed:=3``."""
    return run_node("rob1a-sim", SimNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
