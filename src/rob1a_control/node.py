"""ControlNode: runs a scenario's task list on ROS 2 topics. Thin: messages and parameters only.

Inputs: ``filtered/sonar/<name>`` (or ``sonar/<name>`` with ``use_filtered:=false``),
``filtered/heading`` (or ``heading``), ``wheel_ticks``. Outputs: ``cmd_vel``,
``control/state`` ("<index> <task> <state>", on change), ``control/result`` (JSON, once),
and in lockstep ``lockstep/ack``. Everything else happens in the pure core
(:class:`~rob1a_control.runner.ScenarioRunner`, :class:`~rob1a_control.timed_loop.TimedLoop`).

Lockstep (docs/lockstep.md): the node waits for tick T from ``lockstep/tick`` (and
``filters/tick`` when it reads filtered data) and for every announced input stamped T,
then runs one loop iteration on the latest data, publishes ``cmd_vel`` and then its ack.
When the control period is longer than the sim tick, ticks between two iterations are
acknowledged without a command. In ``realtime`` mode each iteration runs at its moment on
the sim's wall-clock tick grid (:class:`~rob1a_control.realtime_pacing.RealtimeSchedule`),
so the data's varying latency does not reach the loop's period. Without lockstep a timer
runs the loop at the period (on the node's clock: sim time with ``use_sim_time:=true``;
the wall clock in ``realtime`` mode).

The per-tick messages are read and written as serialized bytes
(:mod:`rob1a_interfaces.ros.serialized`): rclpy's field-by-field Python conversion of
them costs more than their delivery. The topics and types are the ordinary ones.
"""

from __future__ import annotations

import functools
import json
import math
import time
from typing import Any

from geometry_msgs.msg import Twist
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from sensor_msgs.msg import Imu, JointState, Range
from std_msgs.msg import Header, String

from rob1a_interfaces import topics
from rob1a_interfaces.config import resolve_config
from rob1a_interfaces.lockstep import ProtocolError, TickBarrier, format_ack, parse_manifest
from rob1a_interfaces.ros import qos
from rob1a_interfaces.ros.entry import run_node
from rob1a_interfaces.ros.params import ParameterError, ParamSpec, declare_parameters
from rob1a_interfaces.ros.serialized import (LearnedLayout, MessageLayout, MessageTemplate, decode_header,
                                             encode_header, header_stamp_ns)
from rob1a_interfaces.ros.sim_clock import take_clock_raw

from rob1a_control.angles import compass_from_quaternion
from rob1a_control.kinematics import DiffDrive
from rob1a_control.observation import Observation
from rob1a_control.realtime_pacing import RealtimeSchedule
from rob1a_interfaces.robot import RobotSpec, load_robot
from rob1a_control.runner import RunnerStep, ScenarioRunner
from rob1a_control.scenario import Scenario, load_scenario
from rob1a_control.tasks import TaskResult
from rob1a_control.timed_loop import IterationReport, TimedLoop

__all__ = ["ControlNode", "PARAMETERS", "main"]

NS_PER_S = 1_000_000_000


def _one_word(value: Any) -> str | None:
    if not value or any(c.isspace() for c in str(value)):
        return f"must be one word (no spaces), got {value!r}"
    return None


PARAMETERS = (
    ParamSpec("scenario", "", "Scenario name (config/scenarios/<name>.yaml) or path to a scenario file "
              "(required)", read_only=True),
    ParamSpec("robot", "", "Robot name (config/robots/<name>.yaml) or path; empty = the scenario's robot",
              read_only=True),
    ParamSpec("period", 0.0, "Control period in sim seconds; 0 = the scenario's period", read_only=True,
              minimum=0.0, maximum=1.0),
    ParamSpec("participant", "control", "Name in the lockstep acks (one of the sim's lockstep_participants)",
              read_only=True, validator=_one_word),
    ParamSpec("lockstep", True, "Run one iteration per completed sim tick and acknowledge it (otherwise "
              "a timer at the period)", read_only=True),
    ParamSpec("mode", "fast", "fast: each lockstep iteration runs as soon as its tick's data are complete; "
              "realtime: a timed loop on the wall clock (period / real_time_factor), each iteration at a "
              "fixed phase of the sim's tick grid (set it like the sim's mode)", read_only=True,
              choices=("fast", "realtime")),
    ParamSpec("real_time_factor", 1.0, "The sim's real_time_factor in realtime mode (sim seconds per wall "
              "second)", read_only=True, minimum=0.001, maximum=1000.0),
    ParamSpec("realtime_offset", 0.01, "Realtime lockstep: wall seconds between a tick's expected arrival "
              "and its iteration, the room the data's latency has (at most a quarter of the wall period)",
              read_only=True, minimum=0.0, maximum=1.0),
    ParamSpec("use_filtered", True, "Read filtered/sonar/* and filtered/heading (and wait for filters/tick "
              "in lockstep) instead of the raw sonar/* and heading", read_only=True),
)


def _wheel_position_fields(msg: JointState) -> list[str] | str:
    """The fields of ``wheel_ticks`` holding the left and right wheel's ticks: by joint name,
    or the first two positions of a message without names."""
    names = list(msg.name)
    if not names:
        if len(msg.position) < 2:
            return f"no names and {len(msg.position)} position(s); need left and right"
        return ["position[0]", "position[1]"]
    try:
        indices = [names.index("left_wheel"), names.index("right_wheel")]
    except ValueError:
        return f"no left_wheel/right_wheel among names {names}"
    if max(indices) >= len(msg.position):
        return f"{len(msg.position)} position(s) for names {names}"
    return [f"position[{i}]" for i in indices]


def _joint_state_numbers(msg: JointState) -> list[str]:
    """Every number of a JointState that may change from one message to the next."""
    return [f"{array}[{i}]" for array in ("position", "velocity", "effort") for i in range(len(getattr(msg, array)))]


class ControlNode(Node):
    """Runs a scenario: one :class:`ScenarioRunner` step per control tick."""

    def __init__(self, **kwargs: Any) -> None:
        name = kwargs.pop("node_name", "control")
        super().__init__(name, **kwargs)
        take_clock_raw(self)  # /clock comes every tick in lockstep
        try:
            self._setup()
        except BaseException:
            self.destroy_node()
            raise

    # --- set-up ------------------------------------------------------------------------
    def _setup(self) -> None:
        p = declare_parameters(self, PARAMETERS)
        if not p["scenario"]:
            raise ParameterError("parameter 'scenario': required: a scenario name under config/scenarios "
                                 "or a path to a scenario file")
        scenario = load_scenario(resolve_config("scenarios", p["scenario"]))
        robot = load_robot(p["robot"] or scenario.robot_path() or "rob1a")
        if scenario.robot is not None and p["robot"]:
            scenario_robot = load_robot(scenario.robot_path())
            if scenario_robot.name != robot.name:
                self.get_logger().warning(
                    f"scenario {scenario.source} is written for robot {scenario_robot.name!r}, "
                    f"running it on {robot.name!r}")
        self.scenario: Scenario = scenario
        self.robot: RobotSpec = robot
        self.runner = ScenarioRunner(scenario, robot)
        self.drive = DiffDrive.from_robot(robot)
        self.period = p["period"] or scenario.period
        self._period_ns = round(self.period * NS_PER_S)
        self.participant: str = p["participant"]
        self._ack_prefix = format_ack(self.participant, 0)[:-1]  # "<participant> ", checked once
        self.lockstep: bool = p["lockstep"]
        self.use_filtered: bool = p["use_filtered"]
        self.realtime: bool = p["mode"] == "realtime"
        # In realtime the loop's period is wall time; in fast mode there is no wall period
        # (as fast as the ticks come) and the loop only counts work longer than the period.
        wall_period = self.period / p["real_time_factor"] if self.realtime else self.period
        self.loop = TimedLoop(wall_period, clock=time.perf_counter, pace=False, on_overrun=self._on_overrun)
        self.schedule: RealtimeSchedule | None = None
        if self.realtime and self.lockstep:
            self.schedule = RealtimeSchedule(real_time_factor=p["real_time_factor"], period=self.period,
                                             offset=p["realtime_offset"])

        def source(raw: str) -> str:
            return topics.filtered(raw) if self.use_filtered else raw

        self._sonars: dict[str, float] = {}
        self._sonar_stamp: dict[str, int] = {}
        self._heading: float | None = None
        self._heading_stamp = -1
        self._ticks: tuple[int, int] | None = None
        self._ticks_stamp = -1
        inputs: list[str] = []
        self._input_subs = []
        self._range_layout = MessageLayout(Range, ["range"])
        self._orientation_layout = MessageLayout(Imu, ["orientation.x", "orientation.y", "orientation.z",
                                                       "orientation.w"])
        for mount in robot.sonars:
            sub = self.create_subscription(
                Range, source(topics.sonar(mount.name)),
                functools.partial(self._on_sonar, mount.name), qos.SENSOR, raw=True)
            self._input_subs.append(sub)
            inputs.append(sub.topic_name)
        self._sonar_topic = {m.name: s.topic_name for m, s in zip(robot.sonars, self._input_subs)}
        if robot.has_compass:
            sub = self.create_subscription(Imu, source(topics.HEADING), self._on_heading, qos.SENSOR, raw=True)
            self._input_subs.append(sub)
            self._heading_topic = sub.topic_name
            inputs.append(sub.topic_name)
        self._wheel_positions = LearnedLayout(JointState, _wheel_position_fields, varying=_joint_state_numbers)
        sub = self.create_subscription(JointState, topics.WHEEL_TICKS, self._on_ticks, qos.SENSOR, raw=True)
        self._input_subs.append(sub)
        self._ticks_topic = sub.topic_name
        inputs.append(sub.topic_name)

        self._cmd_pub = self.create_publisher(Twist, topics.CMD_VEL, qos.COMMAND)
        self._twist = MessageTemplate(Twist(), ["linear.x", "angular.z"])
        self._state_pub = self.create_publisher(String, topics.CONTROL_STATE, qos.STATUS)
        self._result_pub = self.create_publisher(String, topics.CONTROL_RESULT, qos.STATUS)
        self.commands_sent = 0
        self.iterations = 0
        self._check_inputs_at = max(1, round(2.0 / self.period))  # iterations: two seconds in
        self.result_json: str | None = None
        self.last_step: RunnerStep | None = None
        self._last_state = ""
        self._last_task_index = -1
        self._logged_tasks: set[int] = set()

        self._barrier: TickBarrier | None = None
        self._last_ack: bytes | None = None
        self._next_due_ns: int | None = None
        self._pending_ns: int | None = None  # a tick whose iteration waits for its moment (realtime)
        # Wall-clock timers: the node's own clock is sim time (use_sim_time), which stands
        # still while the sim waits for this node.
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)
        if self.schedule is not None:
            self._pace_timer = self.create_timer(1.0, self._on_pace_timer, clock=self._steady, autostart=False)
        if self.lockstep:
            self._ack_pub = self.create_publisher(Header, topics.LOCKSTEP_ACK, qos.LOCKSTEP)
            tick_topics = [topics.LOCKSTEP_TICK] + ([topics.FILTERS_TICK] if self.use_filtered else [])
            self._tick_sources: list[str] = []
            for topic in tick_topics:
                resolved = self.resolve_topic_name(topic)
                self.create_subscription(Header, topic, functools.partial(self._on_tick, resolved), qos.LOCKSTEP,
                                         raw=True)
                self._tick_sources.append(resolved)
            self._barrier = TickBarrier(sources=self._tick_sources, inputs=inputs)
        elif self.realtime:
            self._loop_timer = self.create_timer(wall_period, self._on_timer, clock=self._steady)
        else:
            self._loop_timer = self.create_timer(self.period, self._on_timer)
        self._publish_state(f"0 {self.runner.tasks[0].name} waiting")
        self.get_logger().info(
            f"scenario {scenario.name!r} ({len(self.runner.tasks)} tasks) on robot {robot.name!r}, period "
            f"{self.period:g} s, {'filtered' if self.use_filtered else 'raw'} inputs, "
            + (f"lockstep as {self.participant!r}" if self.lockstep else "timer-driven")
            + (f", realtime x{p['real_time_factor']:g}" if self.realtime else ""))

    # --- inputs ------------------------------------------------------------------------
    def _on_sonar(self, name: str, data: bytes) -> None:
        stamp = header_stamp_ns(data)
        if stamp >= self._sonar_stamp.get(name, -1):
            self._sonar_stamp[name] = stamp
            self._sonars[name] = self._range_layout.decode(data)[0]
        if self._barrier is not None:
            if self._barrier.add_message(self._sonar_topic[name], stamp):  # its tick is announced: maybe complete
                self._run_complete_ticks()

    def _on_heading(self, data: bytes) -> None:
        stamp = header_stamp_ns(data)
        if stamp >= self._heading_stamp:
            self._heading_stamp = stamp
            self._heading = compass_from_quaternion(*self._orientation_layout.decode(data))
        if self._barrier is not None:
            if self._barrier.add_message(self._heading_topic, stamp):  # its tick is announced: maybe complete
                self._run_complete_ticks()

    def _on_ticks(self, data: bytes) -> None:
        stamp = header_stamp_ns(data)
        positions = self._wheel_positions.decode(data)
        if isinstance(positions, str):
            self.get_logger().warning(f"ignored wheel_ticks: {positions}", throttle_duration_sec=5.0)
            return
        left, right = positions
        if stamp >= self._ticks_stamp and math.isfinite(left) and math.isfinite(right):
            self._ticks_stamp = stamp
            self._ticks = (round(left), round(right))
        if self._barrier is not None:
            if self._barrier.add_message(self._ticks_topic, stamp):  # its tick is announced: maybe complete
                self._run_complete_ticks()

    def _on_tick(self, topic: str, data: bytes) -> None:
        assert self._barrier is not None
        stamp, frame_id = decode_header(data)
        if self._barrier.is_stale(stamp):
            if self._last_ack is not None and stamp == decode_header(self._last_ack)[0]:
                self._ack_pub.publish(self._last_ack)  # the tick was re-sent: answer again
            return
        try:
            manifest = parse_manifest(frame_id)
        except ProtocolError as exc:
            self.get_logger().warning(f"ignored malformed tick on {topic}: {exc}", throttle_duration_sec=5.0)
            return
        if self._barrier.add_tick(topic, stamp, manifest.topics):
            self._run_complete_ticks()

    # --- the loop ----------------------------------------------------------------------
    def _run_complete_ticks(self) -> None:
        assert self._barrier is not None
        while self._pending_ns is None and (stamp := self._barrier.pop_complete()) is not None:
            due = self._next_due_ns is None or stamp >= self._next_due_ns - self._period_ns // 100
            if not due:
                self._acknowledge(stamp)
                continue
            if self._next_due_ns is None:
                self._next_due_ns = stamp
            while self._next_due_ns <= stamp:
                self._next_due_ns += self._period_ns
            if self.schedule is not None:
                now = time.monotonic()
                was_locked = self.schedule.locked
                wait = self.schedule.due(stamp / NS_PER_S, now) - now
                if self.schedule.locked and not was_locked:
                    self.loop.restart()  # tick 0 to tick 1 is start-up, not a period
                if wait > 50e-6:
                    # Realtime: the iteration runs at its moment on the tick grid (the
                    # lockstep holds the sim until then; nothing else is ready meanwhile).
                    self._pending_ns = stamp
                    self._pace_timer.timer_period_ns = round(wait * NS_PER_S)
                    self._pace_timer.reset()
                    return
            self._iterate(stamp / NS_PER_S)
            self._acknowledge(stamp)

    def _on_pace_timer(self) -> None:
        self._pace_timer.cancel()
        stamp, self._pending_ns = self._pending_ns, None
        if stamp is None:
            return
        self._iterate(stamp / NS_PER_S)
        self._acknowledge(stamp)
        self._run_complete_ticks()

    def _acknowledge(self, stamp: int) -> None:
        self._last_ack = encode_header(stamp, f"{self._ack_prefix}{self.commands_sent}")
        self._ack_pub.publish(self._last_ack)

    def _on_timer(self) -> None:
        now = self.get_clock().now().nanoseconds / NS_PER_S
        self._iterate(now)

    def observation(self, time_s: float) -> Observation | None:
        """The latest data as an Observation, or None before the first wheel ticks."""
        if self._ticks is None:
            return None
        return Observation(time=time_s, sonars=dict(self._sonars), heading=self._heading,
                           ticks_left=self._ticks[0], ticks_right=self._ticks[1])

    def _iterate(self, time_s: float) -> None:
        obs = self.observation(time_s)
        self.loop.begin()
        v = omega = 0.0
        if obs is not None:
            step = self.runner.step(obs)
            self.last_step = step
            v, omega = self.drive.percent_to_twist(step.command.left, step.command.right)
        self._cmd_pub.publish(self._twist.encode((float(v), float(omega))))
        self.commands_sent += 1
        self.loop.end()
        self.iterations += 1
        if obs is not None:
            self._report(step)
        if self.iterations == self._check_inputs_at:
            self._warn_missing_inputs()

    def _warn_missing_inputs(self) -> None:
        """Two seconds in, say which inputs never delivered (e.g. a sonar the filter node skips)."""
        missing = [self._sonar_topic[m.name] for m in self.robot.sonars if m.name not in self._sonars]
        if self.robot.has_compass and self._heading is None:
            missing.append(self._heading_topic)
        if self._ticks is None:
            missing.append(self._ticks_topic)
        if missing:
            hint = " (is the filter node filtering them? see its 'sonars' parameter)" if self.use_filtered else ""
            self.get_logger().warning(f"no message yet on {', '.join(missing)}{hint}")

    def _report(self, step: RunnerStep) -> None:
        if step.index != self._last_task_index and step.result is TaskResult.RUNNING:
            self._log_finished_before(step.index)
            self._last_task_index = step.index
            self.get_logger().info(f"task {step.index} ({step.task}) started")
        self._publish_state(step.state_text)
        if self.runner.done and self.result_json is None:
            self._log_finished_before(len(self.runner.tasks))
            result = self.runner.result
            assert result is not None
            data = result.as_dict()
            data["robot"] = self.robot.name
            data["loop"] = self.loop.stats.as_dict()
            data["loop"]["period_s"] = self.period
            if self.schedule is not None:
                data["loop"]["realtime_late"] = self.schedule.late
                data["loop"]["realtime_relocks"] = self.schedule.relocks
            self.result_json = json.dumps(data)
            self._result_pub.publish(String(data=self.result_json))
            log = self.get_logger().info if result.result is TaskResult.SUCCEEDED else self.get_logger().error
            log(f"scenario {result.result.value}: {result.reason} ({result.time_taken:.2f} s sim time, "
                f"{result.distance_m:.2f} m)")

    def _log_finished_before(self, index: int) -> None:
        """Log the end of every task before ``index`` not logged yet (the run log)."""
        for i in range(min(index, len(self.runner.tasks))):
            task = self.runner.tasks[i]
            if task.final is not None and i not in self._logged_tasks:
                self._logged_tasks.add(i)
                self.get_logger().info(f"task {i} ({task.name}) {task.final.result.value}: {task.final.reason}")

    def _publish_state(self, text: str) -> None:
        if text != self._last_state:
            self._last_state = text
            self._state_pub.publish(String(data=text))

    def _on_overrun(self, report: IterationReport) -> None:
        self.get_logger().warning(
            f"control iteration {report.index} took {report.exec_time * 1000:.1f} ms, "
            f"{report.overrun * 1000:.1f} ms over the {self.period * 1000:.0f} ms period",
            throttle_duration_sec=5.0)


PROG = "rob1a-control"


def main(args: list[str] | None = None) -> int:
    """``rob1a-control``: init, construct, spin, clean shutdown (the Jazzy way, in
    :func:`rob1a_interfaces.ros.entry.run_node`); a bad parameter, scenario or robot file
    prints one line and exits 2."""
    return run_node(PROG, ControlNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
