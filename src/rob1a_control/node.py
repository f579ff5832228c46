"""ControlNode: runs a scenario's task list on ROS 2 topics. Thin: messages and parameters only.

Inputs: ``filtered/sonar/<name>`` (or ``sonar/<name>`` with ``use_filtered:=false``),
``filtered/heading`` (or ``heading``), ``wheel_ticks``. Outputs: ``cmd_vel``,
``control/state`` ("<index> <task> <state>", on change), ``control/result`` (JSON, once),
and in lockstep ``lockstep/ack``. Everything else happens in the pure core
(:class:`~rob1a_control.runner.ScenarioRunner`, :class:`~rob1a_control.timed_loop.TimedLoop`)
and in the lockstep participant (:class:`~rob1a_interfaces.ros.lockstep.ParticipantEndpoint`).

In lockstep the node runs one loop iteration per complete tick that is due (one per
control period; the ticks between are acknowledged without a command). In ``realtime``
mode each iteration runs at its moment on the sim's wall-clock tick grid
(:class:`~rob1a_control.realtime_pacing.RealtimeSchedule`), so the data's varying latency
does not reach the loop's period. Without lockstep a timer runs the loop at the period.
"""

from __future__ import annotations

import functools
import time
from typing import Any

from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import PoseStamped, Twist
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from sensor_msgs.msg import Imu, JointState, Range
from std_msgs.msg import String

from rob1a_control.kinematics import DiffDrive
from rob1a_control.observation import Observation
from rob1a_control.realtime_pacing import RealtimeSchedule
from rob1a_control.ros_inputs import ControlInputs
from rob1a_control.parameters import PARAMETERS
from rob1a_control.runner import ProgressLog, RunnerStep, ScenarioRunner, result_document
from rob1a_control.scenario import load_scenario
from rob1a_control.timed_loop import IterationReport, TimedLoop
from rob1a_interfaces import topics
from rob1a_interfaces.config import resolve_config
from rob1a_interfaces.robot import load_robot
from rob1a_interfaces.ros import local_delivery, qos
from rob1a_interfaces.ros.entry import run_node
from rob1a_interfaces.ros.lockstep import ParticipantEndpoint
from rob1a_interfaces.ros.node_log import NodeLog
from rob1a_interfaces.ros.params import ParameterError, declare_parameters
from rob1a_interfaces.ros.serialized import MessageTemplate

__all__ = ["ControlNode", "PARAMETERS", "main"]

NS_PER_S = 1_000_000_000

class ControlNode(Node):
    """Runs a scenario: one :class:`ScenarioRunner` step per control tick."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(kwargs.pop("node_name", "control"), **kwargs)
        self._log = NodeLog(self.get_logger())
        try:
            self._setup(declare_parameters(self, PARAMETERS))
        except BaseException:
            self.destroy_node()
            raise

    def _setup(self, p: dict[str, Any]) -> None:
        if not p["scenario"]:
            raise ParameterError("parameter 'scenario': required: a scenario name or a path to a scenario file")
        self.scenario = scenario = load_scenario(resolve_config("scenarios", p["scenario"]))
        self.robot = robot = load_robot(p["robot"] or scenario.robot_path() or "rob1a")
        if scenario.robot is not None and p["robot"] and load_robot(scenario.robot_path() or "").name != robot.name:
            self.get_logger().warning(f"scenario {scenario.source} is written for robot {scenario.robot!r}, "
                                      f"running it on {robot.name!r}")
        self.runner = ScenarioRunner(scenario, robot)
        self.drive = DiffDrive.from_robot(robot)
        self.period = p["period"] or scenario.period
        self.lockstep: bool = p["lockstep"]
        self.use_filtered: bool = p["use_filtered"]
        self.realtime: bool = p["mode"] == "realtime"
        # In realtime the loop's period is wall time; in fast mode there is no wall period
        # (as fast as the ticks come) and the loop only counts work longer than the period.
        wall_period = self.period / p["real_time_factor"] if self.realtime else self.period
        self.loop = TimedLoop(wall_period, clock=time.perf_counter, pace=False, on_overrun=self._on_overrun)
        self.schedule = (RealtimeSchedule(real_time_factor=p["real_time_factor"], period=self.period,
                                          offset=p["realtime_offset"]) if self.realtime and self.lockstep else None)
        self._cmd_pub = local_delivery.create_publisher(self, Twist, topics.CMD_VEL, qos.COMMAND)
        self._twist = MessageTemplate(Twist(), ["linear.x", "angular.z"])
        self._state_pub = local_delivery.create_publisher(self, String, topics.CONTROL_STATE, qos.STATE)
        self._result_pub = local_delivery.create_publisher(self, String, topics.CONTROL_RESULT, qos.STATE)
        self.participant = ParticipantEndpoint(
            self, participant=p["participant"], on_complete=self._on_complete, run_id=p["run_id"],
            sources=[topics.LOCKSTEP_TICK] + ([topics.FILTERS_TICK] if self.use_filtered else []),
            period_ns=round(self.period * NS_PER_S), command_publisher=self._cmd_pub)
        self.inputs = inputs = ControlInputs(self._log)
        source = topics.filtered if self.use_filtered else (lambda raw: raw)
        subscribe = self.participant.subscribe if self.lockstep else functools.partial(self._plain_subscription)
        self._sonar_topic = {m.name: subscribe(Range, source(topics.sonar(m.name)),
                                               functools.partial(inputs.on_sonar, m.name), raw=True).topic_name
                             for m in robot.sonars}
        self._heading_topic = (subscribe(Imu, source(topics.HEADING), inputs.on_heading, raw=True).topic_name
                               if robot.has_compass else "")
        self._ticks_topic = subscribe(JointState, topics.WHEEL_TICKS, inputs.on_ticks, raw=False).topic_name
        # Tasks that read the ground truth (report 003's loop closes on the true position).
        if self.runner.needs_ground_truth:
            subscribe(PoseStamped, topics.GROUND_TRUTH, inputs.on_pose, raw=True)
            self.create_subscription(DiagnosticStatus, topics.SIM_STATUS, inputs.on_status, qos.STATUS)
        self.result_json: str | None = None
        self.last_step: RunnerStep | None = None
        self.iterations = 0
        self._check_inputs_at = max(1, round(2.0 / self.period))  # iterations: two seconds in
        self._last_state = ""
        self._progress = ProgressLog(self.runner)
        self._pending_ns: int | None = None  # a tick whose iteration waits for its moment (realtime)
        # Wall-clock timers: the node's own clock is sim time, which stands still while the sim waits.
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        if self.lockstep:
            self.participant.start()
            if self.schedule is not None:
                self._pace_timer = self.create_timer(1.0, self._on_pace_timer, clock=steady, autostart=False)
        else:
            self.create_timer(wall_period, self._on_timer, clock=steady) if self.realtime else \
                self.create_timer(self.period, self._on_timer)
        self._publish_state(f"0 {self.runner.tasks[0].name} waiting")
        self.get_logger().info(
            f"scenario {scenario.name!r} ({len(self.runner.tasks)} tasks) on robot {robot.name!r}, period "
            f"{self.period:g} s, {'filtered' if self.use_filtered else 'raw'} inputs, "
            + (f"lockstep as {p['participant']!r}" if self.lockstep else "timer-driven")
            + (f", realtime x{p['real_time_factor']:g}" if self.realtime else ""))

    @property
    def commands_sent(self) -> int:
        """``cmd_vel`` messages published so far."""
        return self.participant.core.commands_sent

    def _plain_subscription(self, msg_type: Any, topic: str, callback: Any, raw: bool = True) -> Any:
        return local_delivery.create_subscription(self, msg_type, topic, callback, qos.SENSOR, raw=raw)

    # --- inputs (bytes; only the newest stamp counts) -----------------------------------
    # --- the loop ----------------------------------------------------------------------
    def _on_complete(self, stamp: int) -> bool:
        """A tick is complete: iterate if it is due (now, or at its moment in realtime), ack."""
        if not self.participant.core.due(stamp):
            self.participant.ack(stamp)
            return True
        if self.schedule is not None:
            now = time.monotonic()
            was_locked = self.schedule.locked
            wait = self.schedule.due(stamp / NS_PER_S, now) - now
            if self.schedule.locked and not was_locked:
                self.loop.restart()  # tick 0 to tick 1 is start-up, not a period
            if wait > 50e-6:  # the lockstep holds the sim until then; nothing else is ready
                self._pending_ns = stamp
                self._pace_timer.timer_period_ns = round(wait * NS_PER_S)
                self._pace_timer.reset()
                return False
        self._iterate(stamp / NS_PER_S)
        self.participant.ack(stamp)
        return True

    def _on_pace_timer(self) -> None:
        self._pace_timer.cancel()
        stamp, self._pending_ns = self._pending_ns, None
        if stamp is not None:
            self._iterate(stamp / NS_PER_S)
            self.participant.ack(stamp)
            self.participant.resume()

    def _on_timer(self) -> None:
        self._iterate(self.get_clock().now().nanoseconds / NS_PER_S)

    def observation(self, time_s: float) -> Observation | None:
        """The latest data as an Observation, or None before the first wheel ticks."""
        return self.inputs.observation(time_s)

    def _iterate(self, time_s: float) -> None:
        obs = self.observation(time_s)
        self.loop.begin()
        v = omega = 0.0
        step = None
        if obs is not None:
            step = self.last_step = self.runner.step(obs)
            v, omega = self.drive.percent_to_twist(step.command.left, step.command.right)
        self.participant.send_command(self._twist.encode((float(v), float(omega))))
        self.loop.end()
        self.iterations += 1
        if step is not None:
            self._report(step)
        if self.iterations == self._check_inputs_at:
            self._warn_missing_inputs()

    def _warn_missing_inputs(self) -> None:
        """Two seconds in, say which inputs never delivered (e.g. a sonar the filter node skips)."""
        inputs = self.inputs
        missing = [self._sonar_topic[m.name] for m in self.robot.sonars if m.name not in inputs.sonars]
        missing += [self._heading_topic] if self.robot.has_compass and inputs.heading is None else []
        missing += [self._ticks_topic] if inputs.ticks is None else []
        if missing:
            hint = " (is the filter node filtering them? see its 'sonars' parameter)" if self.use_filtered else ""
            self._log.warning(f"no message yet on {', '.join(missing)}{hint}")

    def _report(self, step: RunnerStep) -> None:
        for level, text in self._progress.update(step):
            self._log.at(level, text)
        self._publish_state(step.state_text)
        result = self.runner.result
        if result is not None and self.result_json is None:
            self.result_json = result_document(result, robot=self.robot.name, loop=self.loop, period=self.period,
                                               schedule=self.schedule)
            self._result_pub.publish(String(data=self.result_json))

    def _publish_state(self, text: str) -> None:
        if text != self._last_state:
            self._last_state = text
            self._state_pub.publish(String(data=text))

    def _on_overrun(self, report: IterationReport) -> None:
        self._log.warning(
            f"control iteration {report.index} took {report.exec_time * 1000:.1f} ms, "
            f"{report.overrun * 1000:.1f} ms over the {self.period * 1000:.0f} ms period", every=5.0, key="overrun")


def main(args: list[str] | None = None) -> int:
    """``rob1a-control``: init, construct, spin, clean shutdown; a bad parameter, scenario or
    robot file prints one line and exits 2."""
    return run_node("rob1a-control", ControlNode, args, parameters=PARAMETERS,
                    description="The rob1a control node: runs a scenario's task list on the robot's topics.")


if __name__ == "__main__":
    raise SystemExit(main())
