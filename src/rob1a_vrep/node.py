"""ProgramBridge: a student's program drives the run's robot over ROS (a :class:`RobotLink`).

The bridge is the lockstep participant ``control`` of a run whose controller is a program
(``rob1a run --program``). It reads the sim's raw topics as the control node does
(``sonar/<name>``, ``heading``, ``wheel_ticks``, ``ground_truth``: serialized bytes, see
:mod:`rob1a_control.ros_inputs`) and offers them, tick by tick, as the
:class:`~rob1a_vrep.link.RobotLink` the V-REP front ends use (the object model, the ZMQ
remote API server). The runner serves the program's requests while the bridge holds a
complete tick (:attr:`ProgramBridge.holding`); a request that steps calls :meth:`step`,
which sends ``cmd_vel``, acknowledges the tick and spins the executor (through
:attr:`ProgramBridge.spin`, given by the runner: never from inside a callback) until the
next tick is complete. :meth:`publish_result` ends the run (``control/result``, latched):
the sim then freezes the marks. The points the program draws (``sim.addDrawingObjectItem``,
taken from :attr:`ProgramBridge.drawing_source` at each step) go out on ``vrep/drawing``
(``sensor_msgs/PointCloud2``, frame ``map``, fields x y z and ``drawing``, the drawing
object's handle; each message holds the points added during one tick).

With ``live`` (a program started by hand against a sim that paces itself) the bridge takes
every tick as it comes (the readings follow the sim, ``cmd_vel`` goes out at each tick, and
:meth:`step` waits for the next tick), except while :attr:`hold` says so (a client in
stepping mode): then it holds each tick until :meth:`step`, and a sim in lockstep waits.
"""

from __future__ import annotations

import functools
import json
import math
from typing import Any, Callable

from geometry_msgs.msg import PoseStamped, Twist
from rclpy.node import Node
from sensor_msgs.msg import Imu, JointState, PointCloud2, Range
from std_msgs.msg import String

from rob1a_control.ros_inputs import InputDecoders, wheel_position_fields
from rob1a_interfaces import topics
from rob1a_interfaces.errors import Rob1aError
from rob1a_interfaces.heading import quaternion_to_compass, quaternion_to_yaw
from rob1a_interfaces.robot import RobotSpec, load_robot
from rob1a_interfaces.ros import local_delivery, qos
from rob1a_interfaces.ros.lockstep import ParticipantEndpoint
from rob1a_interfaces.ros.node_log import NodeLog
from rob1a_interfaces.ros.params import ParamSpec, declare_parameters, one_word
from rob1a_interfaces.ros.serialized import MessageTemplate, header_stamp_ns
from rob1a_vrep.drawing_msg import drawing_cloud
from rob1a_vrep.link import LinkFinished, LinkReadings
from rob1a_vrep.stall import STALL_LIMIT_S, STALL_NOTICE_S

__all__ = ["PARAMETERS", "ProgramBridge", "wheel_values"]

NS_PER_S = 1_000_000_000

PARAMETERS = (
    ParamSpec("robot", "rob1a", "Robot name (robots/<name>.yaml) or path to a robot file: the sim's robot",
              read_only=True),
    ParamSpec("participant", "control", "Name in the lockstep acks (one of the sim's lockstep_participants)",
              read_only=True, validator=one_word),
    ParamSpec("run_id", "", "The run to take part in (one word); empty: the first run heard", read_only=True,
              validator=lambda v: v and one_word(v)),
    ParamSpec("time_limit", 0.0, "Sim seconds at which the run is over (the sim's duration); 0 = none",
              read_only=True, minimum=0.0, maximum=1e7),
    ParamSpec("stall_notice", STALL_NOTICE_S, "rob1a run --program: wall seconds the sim may wait for a program "
              "that computes without sleeping, stepping or reading before the run says so (once)", read_only=True,
              minimum=0.0, exclusive_minimum=True, maximum=1e6),
    ParamSpec("stall_limit", STALL_LIMIT_S, "rob1a run --program: wall seconds the sim may wait for such a program "
              "before the run ends 'stalled' (the program stopped)", read_only=True, minimum=0.0,
              exclusive_minimum=True, maximum=1e6),
    ParamSpec("live", False, "By hand: follow a sim that paces itself (no lockstep): take every tick as it "
              "comes, send cmd_vel at each tick", read_only=True),
)


def wheel_values(msg: JointState) -> tuple[float, ...] | str:
    """The left and right wheels' positions in ``wheel_ticks``, then their velocities when
    the message has them; else the reason there are none."""
    fields = wheel_position_fields(msg)
    if isinstance(fields, str):
        return fields
    indices = [int(f[len("position["):-1]) for f in fields]
    values = tuple(float(msg.position[i]) for i in indices)
    if max(indices) < len(msg.velocity):
        values += tuple(float(msg.velocity[i]) for i in indices)
    return values


class ProgramBridge(Node):
    """The run's robot as a :class:`~rob1a_vrep.link.RobotLink`, in lockstep as ``control``.

    Set :attr:`spin` (``spin(timeout_s)``: run the executor once) before the first
    :meth:`step`; :attr:`keep_waiting` (default: always) may end a step that waits for a
    tick that will not come (the run was stopped)."""

    parameters: tuple[ParamSpec, ...] = PARAMETERS

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(kwargs.pop("node_name", "control"), **kwargs)
        self._log = NodeLog(self.get_logger())
        p = declare_parameters(self, self.parameters)
        self._robot = load_robot(p["robot"] or "rob1a")
        self._limit_ns = round(p["time_limit"] * NS_PER_S)
        self.spin: Callable[[float], None] | None = None
        self.keep_waiting: Callable[[], bool] = lambda: True
        self.drawing_source: Callable[[], list[tuple[int, float, float, float]]] | None = None
        self.live = bool(p["live"])
        # Read by the runner (rob1a_bringup.controllers.program, rob1a_vrep.stall), not by the bridge.
        self.stall_notice, self.stall_limit = float(p["stall_notice"]), float(p["stall_limit"])
        self.hold: Callable[[], bool] | None = None   # live: hold the ticks while this says so (stepping)
        self._acked: int | None = None
        self.holding: int | None = None   # the complete tick the program sees, not yet acknowledged
        self.wake: Callable[[], None] | None = None   # told when a tick is held (ends the run loop's spin slice)
        self.result: dict[str, Any] | None = None
        self.steps = 0
        self._readings: LinkReadings | None = None
        self._twist_values = (0.0, 0.0)
        self._decode = InputDecoders()
        self._sonars: dict[str, float] = {}
        self._stamps: dict[str, int] = {}
        self._heading: float | None = None
        self._ticks = (0, 0)
        self._speeds = (0.0, 0.0)
        self._pose = (0.0, 0.0, 0.0)
        publisher = functools.partial(local_delivery.create_publisher, self)   # in-process too (speed_layers)
        self._cmd_pub = publisher(Twist, topics.CMD_VEL, qos.COMMAND)
        self._result_pub = publisher(String, topics.CONTROL_RESULT, qos.STATE)
        self._drawing_pub = publisher(PointCloud2, topics.VREP_DRAWING, qos.EVENTS)
        self._twist = MessageTemplate(Twist(), ["linear.x", "angular.z"])
        self.participant = ParticipantEndpoint(self, participant=p["participant"], on_complete=self._on_complete,
                                               run_id=p["run_id"], command_publisher=self._cmd_pub)
        subscribe = self.participant.subscribe
        for sonar in self._robot.sonars:
            subscribe(Range, topics.sonar(sonar.name), self._sonar_callback(sonar.name), raw=True)
        if self._robot.has_compass:
            subscribe(Imu, topics.HEADING, self._on_heading, raw=True)
        subscribe(JointState, topics.WHEEL_TICKS, self._on_ticks)
        subscribe(PoseStamped, topics.GROUND_TRUTH, self._on_pose, raw=True)
        self.participant.start()

    # -- inputs (bytes; only a newer stamp replaces a value) -------------------------------

    def _newest(self, key: str, data: bytes) -> bool:
        return self._newest_stamp(key, header_stamp_ns(data))

    def _newest_stamp(self, key: str, stamp: int) -> bool:
        if stamp < self._stamps.get(key, -1):
            return False
        self._stamps[key] = stamp
        return True

    def _sonar_callback(self, name: str) -> Callable[[bytes], None]:
        def on_sonar(data: bytes) -> None:
            if self._newest(name, data):
                self._sonars[name] = float(self._decode.range.decode(data)[0])
        return on_sonar

    def _on_heading(self, data: bytes) -> None:
        if self._newest("/heading", data):
            self._heading = quaternion_to_compass(*self._decode.orientation.decode(data))

    def _on_ticks(self, msg: JointState) -> bool:
        values = wheel_values(msg)
        if isinstance(values, str):
            self._log.warning(f"ignored wheel_ticks: {values}", every=5.0, key="wheel_ticks")
            return False
        stamp = msg.header.stamp
        if self._newest_stamp("/wheel_ticks", stamp.sec * 1_000_000_000 + stamp.nanosec) \
                and all(math.isfinite(v) for v in values):
            self._ticks = (round(values[0]), round(values[1]))
            self._speeds = (float(values[2]), float(values[3])) if len(values) >= 4 else (0.0, 0.0)
        return True

    def _on_pose(self, data: bytes) -> None:
        if self._newest("/ground_truth", data):
            x, y, qx, qy, qz, qw = self._decode.pose.decode(data)
            self._pose = (float(x), float(y), quaternion_to_yaw(qx, qy, qz, qw))

    def _on_complete(self, stamp: int) -> bool:
        """Tick ``stamp`` is complete: hold it for the program (pause until :meth:`step`);
        ``live``: take it, send the wheel command, acknowledge, go on."""
        self.holding = stamp
        if self.wake is not None:
            self.wake()
        self._readings = LinkReadings(stamp / NS_PER_S, dict(self._sonars), self._heading, self._ticks,
                                      self._pose, self._speeds)
        if self.live and not (self.hold is not None and self.hold()):
            self._publish_drawing(stamp)
            self.participant.send_command(self._twist.encode(self._twist_values))
            self.participant.ack(stamp)
            self._acked = stamp
            return True
        return False

    def release(self) -> None:
        """Live: take the held tick as if it came now (once :attr:`hold` no longer says so)."""
        stamp = self.holding
        if self.live and stamp is not None and self._acked != stamp:
            self._on_complete(stamp)
            self.participant.resume()

    def _publish_drawing(self, stamp: int) -> None:
        source = self.drawing_source
        points = source() if source is not None else None
        if points:
            self._drawing_pub.publish(drawing_cloud(points, stamp))

    # -- RobotLink ---------------------------------------------------------------------------

    @property
    def robot(self) -> RobotSpec:
        return self._robot

    @property
    def tick_period(self) -> float:
        # The sim's tick is 50 ms in every run description; the ticks themselves say it too.
        return 0.05

    @property
    def sim_time(self) -> float:
        """Sim time of the latest complete tick (0 before the first)."""
        return self._readings.time if self._readings is not None else 0.0

    @property
    def time_limit_reached(self) -> bool:
        """True once the held tick is at the run's time limit (the sim steps no further)."""
        return bool(self._limit_ns) and self.holding is not None and self.holding >= self._limit_ns

    @property
    def finished(self) -> bool:
        return self.result is not None or self.time_limit_reached

    def readings(self) -> LinkReadings:
        if self._readings is None:
            raise Rob1aError("no tick of the run has arrived yet")
        return self._readings

    def set_wheel_speeds(self, left: float, right: float) -> None:
        if not (math.isfinite(left) and math.isfinite(right)):
            raise Rob1aError(f"wheel speeds must be finite numbers, got ({left}, {right})")
        w = self._robot.wheels
        # The inverse of the sim's command_twist: left = (v - w t/2) / r, right = (v + w t/2) / r.
        self._twist_values = (w.radius * (left + right) / 2.0, w.radius * (right - left) / w.track)

    def step(self) -> None:
        stamp = self.holding
        if self.finished or stamp is None:
            raise LinkFinished(f"the run is over at t = {self.readings().time:.3f} s: no more steps")
        spin = self.spin
        if spin is None:
            raise Rob1aError("ProgramBridge.step: no spin function was given (set bridge.spin)")
        if self.live and self._acked == stamp:  # the sim goes on by itself: wait for its next tick
            while self.holding == stamp:
                if not self.keep_waiting():
                    raise LinkFinished("the bridge was stopped while the program waited for a tick")
                spin(0.01)
            self.steps += 1
            return
        self._publish_drawing(stamp)
        self.participant.send_command(self._twist.encode(self._twist_values))
        self.participant.ack(stamp)
        self.holding = None
        self.steps += 1
        self.participant.resume()
        spins = 0
        while self.holding is None:
            # A tick takes ~50 callbacks: asking keep_waiting at each cost 2 % of a Lua run.
            if spins % 16 == 0 and not self.keep_waiting():
                raise LinkFinished("the run was stopped while the program waited for a tick")
            spin(0.01)
            spins += 1

    # -- the end ---------------------------------------------------------------------------

    def publish_result(self, result: str, reason: str = "", **figures: Any) -> None:
        """End the run: ``control/result`` (JSON, latched) once, with the sim time of the
        held tick; the sim freezes the marks (``stop_on_result``)."""
        if self.result is not None:
            return
        if self.holding is not None:
            self._publish_drawing(self.holding)   # what was drawn after the last step
        time_s = self._readings.time if self._readings is not None else 0.0
        self.result = {"result": result, "reason": reason, "sim_time_s": round(time_s, 3), **figures}
        self._result_pub.publish(String(data=json.dumps(self.result)))
