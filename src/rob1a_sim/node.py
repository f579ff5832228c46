"""SimNode: the simulator core on ROS 2 topics, owning /clock and the lockstep.

This module only converts: parameters -> :class:`~rob1a_sim.session.SimSession`, its
readings -> messages, ``cmd_vel`` -> commands. The run rules are in the session, the
lockstep protocol in :mod:`rob1a_interfaces.lockstep` (docs/lockstep.md), the topics in
docs/topics.md. The per-tick messages are serialized templates with this tick's numbers
written in (:mod:`rob1a_interfaces.ros.serialized`), not Python messages that rclpy would
convert field by field.
"""

from __future__ import annotations

import functools
import json
import time
from typing import Any

from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import Twist
from rclpy.node import Node
from rclpy.parameter import Parameter
from std_msgs.msg import String

from rob1a_interfaces import topics
from rob1a_interfaces.lockstep import LockstepServer, new_run_id
from rob1a_interfaces.ros import local_delivery, qos
from rob1a_interfaces.ros.entry import run_node
from rob1a_interfaces.ros.lockstep import ServerEndpoint
from rob1a_interfaces.ros.node_log import NodeLog
from rob1a_interfaces.ros.params import ParamSpec, declare_parameters, one_word
from rob1a_interfaces.ros.serialized import MessageTemplate
from rob1a_interfaces.robot import load_robot
from rob1a_sim.engine import Simulation, SimulationError, TickReadings
from rob1a_sim.ros_markers import SimMarkers
from rob1a_sim.ros_messages import SimTemplates, compass_yaw_quaternion, diagnostic
from rob1a_sim.odometry import TickOdometry
from rob1a_sim.scene import load_scene
from rob1a_sim.scene_description import describe_scene
from rob1a_sim.session import SimSession

__all__ = ["PARAMETERS", "SimNode", "main"]

REPEAT_EVERY = 5.0
"""Wall seconds between two log lines of one kind that a flood of messages can repeat."""

PARAMETERS = (
    ParamSpec("scene", "basic", "Scene name (scenes/<name>.yaml) or path to a scene file", read_only=True),
    ParamSpec("robot", "", "Robot name (robots/<name>.yaml) or path to a robot file; empty: the scene's "
              "robot (rob1a when the scene names none)", read_only=True),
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
    ParamSpec("lockstep_start_participants", [""], "Names whose ack only the first tick waits for, with or "
              "without lockstep (a recorder: the run starts once it listens, then it never slows it)", read_only=True),
    ParamSpec("lockstep_resend", 0.25, "Wall seconds after which an unacknowledged tick is published again",
              minimum=0.01, maximum=60.0),
    ParamSpec("run_id", "", "This run's identity in every tick (one word); empty: a fresh random one. "
              "Acks of another run are ignored", read_only=True, validator=lambda v: v and one_word(v)),
    ParamSpec("cmd_timeout", 1.0, "Sim seconds without cmd_vel after which the robot is stopped (watchdog)",
              minimum=0.0, maximum=3600.0, exclusive_minimum=True),
    ParamSpec("duration", 0.0, "Sim seconds after which the simulation stops stepping (0 = never)",
              minimum=0.0, maximum=1e7),
    ParamSpec("publish_ground_truth", True, "Publish the true pose on ground_truth", read_only=True),
    ParamSpec("markers", True, "Publish markers/world and markers/robot (visualization_msgs/MarkerArray, frame "
              "map) for ROS viewers; false: neither topic exists", read_only=True),
    ParamSpec("markers_rate", 10.0, "Robot markers (footprint, heading, sonar cones) per sim second; at most one "
              "per tick", read_only=True, minimum=0.0, maximum=1000.0, exclusive_minimum=True),
    ParamSpec("stop_on_result", False, "Stop stepping once a controller publishes control/result (the end "
              "of a run); a fast sim always does", read_only=True),
)


class SimNode(Node):
    """Publishes the robot's sensors, odometry, ground truth and /clock; drives on cmd_vel.

    In lockstep the node steps from tick T to the next only after an ack for T from every
    participant (see :mod:`rob1a_interfaces.lockstep`); ``fast`` mode then runs as fast as
    the acks come, ``realtime`` mode paces the ticks by the wall clock.
    """

    def __init__(self, **kwargs) -> None:
        super().__init__(kwargs.pop("node_name", "sim"), **kwargs)
        # The sim owns time: its own clock is the wall clock, whatever was passed.
        self.set_parameters([Parameter("use_sim_time", value=False)])
        self._log = NodeLog(self.get_logger())
        p = declare_parameters(self, PARAMETERS)
        scene = load_scene(p["scene"])
        robot = load_robot(p["robot"] or scene.robot or "rob1a")
        try:
            self.sim = Simulation(robot, scene, p["seed"], tick_period=p["tick_period"],
                                  physics_step=p["physics_step"])
        except SimulationError as exc:
            raise SimulationError(f"robot {robot.file}, scene {scene.file}: {exc}") from None
        self._fast = p["mode"] == "fast"
        # A fast sim's time would only run on after the result (nobody drives, nobody
        # watches): it always stops there; a realtime one goes on, as V-REP does.
        self.session = SimSession(self.sim, cmd_timeout=p["cmd_timeout"], duration=p["duration"],
                                  stop_on_result=p["stop_on_result"] or self._fast)
        # The sim always announces its ticks (a participant can follow them); with
        # ``lockstep`` it also waits for the participants' acks.
        self.waits = p["lockstep"]
        self.lockstep = LockstepServer(
            run_id=p["run_id"] or new_run_id(), participants=p["lockstep_participants"],
            start_participants=[n for n in p["lockstep_start_participants"] if n], resend_after=p["lockstep_resend"])
        self._endpoint = ServerEndpoint(self, self.lockstep,
                                        on_ack=self._advance_if_acked if self._fast else None)
        self._messages = SimTemplates(self, self.sim, ground_truth=p["publish_ground_truth"])
        # Latched, in-process too (speed_layers' local_delivery): the recorder stamps them with
        # the tick's /clock, published before them, in every layout.
        latched = functools.partial(local_delivery.create_publisher, self)
        self._status_pub = latched(DiagnosticStatus, topics.SIM_STATUS, qos.STATE)
        self._marks_pub = latched(DiagnosticStatus, topics.SIM_MARKS, qos.STATE)
        self._events_pub = latched(String, topics.SIM_EVENTS, qos.EVENTS)
        # The scene and robot geometry, once and latched, for viewers (rob1a view).
        self._scene_pub = latched(String, topics.SIM_SCENE, qos.STATE)
        self._scene_pub.publish(String(data=json.dumps(describe_scene(scene, robot))))
        # The same world as markers any ROS viewer draws, and the robot at markers_rate.
        self._markers = SimMarkers(self, self.sim, rate=p["markers_rate"]) if p["markers"] else None
        # The end of a run (the controller's result) freezes the marks.
        qos.subscribe_any_publisher(self, String, topics.CONTROL_RESULT, self._on_control_result)  # any QoS
        local_delivery.create_subscription(self, Twist, topics.CMD_VEL, self._on_cmd_vel, qos.COMMAND, raw=True)
        self._twist, self._odometry = MessageTemplate(Twist(), ["linear.x", "angular.z"]), TickOdometry(robot.wheels)
        self._last_messages: list[tuple[Any, bytes]] = []
        self._marks_published = False
        self.stalls = 0

        self._publish_tick(self.sim.readings)
        self._step_timer = None
        if not self._fast:
            self._step_timer = self.create_timer(self.sim.tick_period / p["real_time_factor"],
                                                 self._on_realtime_timer)
        elif not self.waits:
            self._step_timer = self.create_timer(0.0, self._advance_if_acked)
        if self.waits or self.lockstep.start_participants:
            self.create_timer(min(p["lockstep_resend"], 0.05), self._maybe_resend)
        self.get_logger().info(
            f"{robot.name} in scene {scene.name!r}, seed {self.sim.seed}: battery {self.sim.battery:.3f}, "
            f"compass bias {self.sim.compass_bias_deg:+.2f} deg; mode {p['mode']}"
            + (f", lockstep as run {self.lockstep.run_id!r} with "
               f"{', '.join(self.lockstep.first_tick_participants) or 'nobody'}" if self.waits else ""))

    # -- inputs ---------------------------------------------------------------------------

    def _on_cmd_vel(self, data: bytes) -> None:
        self.lockstep.take_command()
        try:
            linear, angular = self._twist.decode(data)
        except Exception as exc:  # bytes of another layout: nothing a topic carries stops the sim
            self._log.warning(f"ignored an undecodable cmd_vel ({exc})", every=REPEAT_EVERY, key="undecodable cmd_vel")
        else:
            self.session.command(linear, angular)
            self._log_notes()
        if self.waits and self._fast:
            self._advance_if_acked()

    def _on_control_result(self, msg: String) -> None:
        stopped = self.session.result_arrived(msg.data)
        self.finish_marks("the controller published its result")
        if stopped:
            self._stop_timers()
            self._publish_status(self.sim.readings, force=True)
        self._log_notes()

    def finish_marks(self, why: str) -> None:
        """Freeze the marks (stop waypoints marked where the robot is now) and publish them."""
        if self.session.finish_marks():
            self._publish_marks(why)
            if self._markers is not None:
                self._markers.check_marks()

    @property
    def finished(self) -> bool:
        """True once the run is over (duration reached, or the result with stop_on_result)."""
        return self.session.finished

    # -- stepping ---------------------------------------------------------------------------

    def acked(self) -> bool:
        """True when every participant acknowledged the current tick and its commands arrived."""
        if not self.waits:  # only the start participants hold tick 0 (a recorder started by hand)
            return self.sim.time_ns > 0 or self.lockstep.started()
        return self.lockstep.acked(self.sim.time_ns)

    def _advance_if_acked(self) -> None:
        if self.acked():
            self._advance()

    def _on_realtime_timer(self) -> None:
        if not self.acked():
            self.stalls += 1
            return
        self._advance()

    def _advance(self) -> None:
        was_finished = self.session.finished
        readings = self.session.advance()
        if readings is None:
            if not was_finished:  # the duration ended the run at this call
                self.finish_marks("duration reached")
                self._stop_timers()
                self._publish_status(self.sim.readings, force=True)
                self._log_notes()
            return
        self._log_notes()
        self._publish_tick(readings)

    def _stop_timers(self) -> None:
        """The run is over: the sim holds still, idle (no timer spins on a finished run)."""
        if self._step_timer is not None:
            self._step_timer.cancel()

    def _maybe_resend(self) -> None:
        now = time.monotonic()
        if self.session.finished or self.acked() or not self.lockstep.resend_due(now):
            return
        for pub, msg in self._last_messages:
            pub.publish(msg)
        self.lockstep.sent(now)

    # -- outputs ----------------------------------------------------------------------------

    def _publish_tick(self, r: TickReadings) -> None:
        o = self._odometry
        o.update(r.ticks, self.sim.tick_period)
        out, topic_text = self._messages.tick(r, o, compass_yaw_quaternion(r))
        robot = self._markers.tick(r) if self._markers is not None else None
        if robot is not None and self._markers is not None:  # with the tick's data, before /clock
            out.insert(len(out) - 1, robot)                     # (last), and named in the manifest
            topic_text += self._markers.manifest_text
        out.append((self._endpoint.publisher, self._endpoint.tick_message(r.time_ns, r.tick, topic_text)))
        for pub, data in out:
            pub.publish(data)
        self._last_messages = out
        self.lockstep.sent(time.monotonic())
        self._publish_status(r)
        if self.sim.marks.waypoints and (r.tick == 0 or self.sim.has_mark_events):
            self._publish_marks()

    def _publish_marks(self, why: str = "") -> None:
        events = self.sim.take_mark_events()
        if not events and not why and self._marks_published:
            return
        self._marks_published = True
        for event in events:
            self._events_pub.publish(String(data=f"t={event.time:.2f} s: {event.text}"))
        if why:
            self._events_pub.publish(String(data=f"t={self.sim.time:.2f} s: marks final ({why})"))
        text, values = self.session.marks_values()
        self._marks_pub.publish(diagnostic("rob1a_marks", self.sim.scene.name, text, values))

    def _publish_status(self, r: TickReadings, force: bool = False) -> None:
        if not (force or self.session.status_due(r)):
            return
        text, values = self.session.status(r)
        msg = diagnostic("rob1a_sim", self.sim.robot.name, text, values)
        msg.level = DiagnosticStatus.WARN if r.in_contact else DiagnosticStatus.OK
        self._status_pub.publish(msg)

    def _log_notes(self) -> None:
        for note in self.session.take_notes():
            self._log.at(note.level, note.text, every=REPEAT_EVERY if note.key else 0.0, key=note.key)


def main(args: list[str] | None = None) -> int:
    """Console script ``rob1a-sim``: ``rob1a-sim --ros-args -p scene:=basic -p seed:=3``."""
    return run_node("rob1a-sim", SimNode, args, parameters=PARAMETERS,
                    description="The rob1a simulator node: the robot's sensors, odometry, ground truth and "
                                "/clock on ROS 2 topics, driven by cmd_vel.")


if __name__ == "__main__":
    raise SystemExit(main())
