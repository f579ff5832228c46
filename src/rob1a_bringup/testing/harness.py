"""Real rob1a nodes inside a test: a sim, the whole stack, a driver that steps ticks by hand.

What the pytest plugin's fixtures hand out (:mod:`rob1a.pytest_plugin`, docs/testing.md),
usable without pytest too. Everything runs in the caller's rclpy ``Context`` on one
executor the caller spins through these objects; every wait is bounded and ends in
:class:`WaitTimeout` (an AssertionError: a test fails, with what was waited for and where
the run was) instead of hanging.

- :class:`SimHarness`: a ``SimNode`` for a scene, in lockstep, with a :class:`LockstepDriver`
  as its control participant (or none: your node takes part).
- :class:`LockstepDriver`: a lockstep participant the test steps tick by tick, keeping the
  latest message of every sensor topic and the true pose of every tick.
- :class:`StackHarness`: sim, filters and rob1a's control node with a scenario, or your
  own controller node in place of the control node; :meth:`StackHarness.run_to_end`
  returns the same :class:`~rob1a_bringup.api.Outcome` as :func:`rob1a.run`.
"""

from __future__ import annotations

import math
import time
from typing import Any, Callable, TypeVar

from rclpy.node import Node
from rclpy.parameter import Parameter

from rob1a_bringup.api import LogEntry, Marks, Outcome, Pose, Waypoint

__all__ = ["LockstepDriver", "SimHarness", "StackHarness", "WaitTimeout", "spin_until"]

NS_PER_S = 1_000_000_000
NodeT = TypeVar("NodeT", bound=Node)
"""A node given to a harness: the same node comes back."""


class WaitTimeout(AssertionError):
    """A bounded wait ran out: what was waited for, and how far the run had come."""


def spin_until(executor: Any, condition: Callable[[], bool], *, timeout: float, what: str,
               where: Callable[[], str] = lambda: "") -> None:
    """Spin ``executor`` until ``condition()`` holds; after ``timeout`` wall seconds raise
    :class:`WaitTimeout` naming ``what`` was waited for and ``where()`` the run was."""
    deadline = time.monotonic() + timeout
    while not condition():
        if time.monotonic() >= deadline:
            state = where()
            raise WaitTimeout(f"timed out after {timeout:g} s wall waiting for {what}" + (f" ({state})" if state else ""))
        executor.spin_once(timeout_sec=0.01)


def _stamp_ns(msg: Any) -> int:
    return msg.header.stamp.sec * NS_PER_S + msg.header.stamp.nanosec


def _yaw(q: Any) -> float:
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


class LockstepDriver:
    """A lockstep participant stepped by the test: :meth:`step` sends one command, acks
    the tick and waits (bounded) for the next complete tick.

    It subscribes the robot's sonars, ``heading``, ``wheel_ticks``, ``odom`` and
    ``ground_truth`` as inputs of their ticks, so after :meth:`wait_first_tick` or
    :meth:`step` every reading of the current tick is in :attr:`latest` (by topic, e.g.
    ``"sonar/front"``). :attr:`trajectory` holds the true pose of every tick seen,
    :meth:`stamps` the sim times of a topic's messages."""

    def __init__(self, context: Any, executor: Any, *, sonars: tuple[str, ...], participant: str = "control",
                 run_id: str = "", node_name: str = "rob1a_test_driver") -> None:
        from geometry_msgs.msg import PoseStamped, Twist
        from nav_msgs.msg import Odometry
        from sensor_msgs.msg import Imu, JointState, Range

        from rob1a_interfaces import topics
        from rob1a_interfaces.ros import qos
        from rob1a_interfaces.ros.lockstep import ParticipantEndpoint

        self._Twist = Twist
        self.node = Node(node_name, context=context)
        self.executor = executor
        self.latest: dict[str, Any] = {}
        self.trajectory: list[Pose] = []
        self._stamps: dict[str, list[float]] = {}
        self._ready: list[int] = []
        self.current_ns: int | None = None
        cmd_pub = self.node.create_publisher(Twist, topics.CMD_VEL, qos.COMMAND)
        self.endpoint = ParticipantEndpoint(self.node, participant=participant, on_complete=self._on_complete,
                                            run_id=run_id, command_publisher=cmd_pub)
        inputs = [(Range, topics.sonar(name)) for name in sonars]
        inputs += [(Imu, topics.HEADING), (JointState, topics.WHEEL_TICKS), (Odometry, topics.ODOM),
                   (PoseStamped, topics.GROUND_TRUTH)]
        for msg_type, topic in inputs:
            self.endpoint.subscribe(msg_type, topic, lambda msg, t=topic: self._on_input(t, msg))
        self.endpoint.start()
        executor.add_node(self.node)

    def _on_input(self, topic: str, msg: Any) -> None:
        self.latest[topic] = msg
        stamp = _stamp_ns(msg)
        seen = self._stamps.setdefault(topic, [])
        t = stamp / NS_PER_S
        if seen and seen[-1] >= t:
            return  # a re-sent tick repeats its messages
        seen.append(t)
        if topic == "ground_truth":
            p = msg.pose
            self.trajectory.append(Pose(t, p.position.x, p.position.y, _yaw(p.orientation)))

    def _on_complete(self, stamp_ns: int) -> bool:
        self._ready.append(stamp_ns)
        return False  # pause: the test decides when this tick is acknowledged

    @property
    def time_s(self) -> float:
        """Sim time of the current (complete, not yet acknowledged) tick; -1 before the first."""
        return -1.0 if self.current_ns is None else self.current_ns / NS_PER_S

    @property
    def pose(self) -> Pose:
        """The true pose at the current tick."""
        if not self.trajectory:
            raise WaitTimeout("no ground_truth yet: call wait_first_tick() or step() first")
        return self.trajectory[-1]

    def sonar(self, name: str) -> float:
        """The current tick's range of sonar ``name`` (m; +inf: nothing within range)."""
        msg = self.latest.get(f"sonar/{name}")
        if msg is None:
            known = ", ".join(sorted(t.removeprefix("sonar/") for t in self.latest if t.startswith("sonar/")))
            raise KeyError(f"no reading of sonar {name!r} (sonars heard: {known or 'none'})")
        return float(msg.range)

    def stamps(self, topic: str) -> list[float]:
        """Sim times (s) of the messages of ``topic`` taken so far (e.g. ``"sonar/front"``)."""
        return list(self._stamps.get(topic.lstrip("/"), []))

    def _where(self) -> str:
        return f"last complete tick at t = {self.time_s:.2f} s" if self.current_ns is not None else \
            "no tick complete yet: is a SimNode in lockstep with this participant, on this domain and context?"

    def wait_first_tick(self, timeout: float = 10.0) -> float:
        """Wait for the first complete tick; returns its sim time."""
        if self.current_ns is None:
            self._next(timeout)
        return self.time_s

    def _next(self, timeout: float) -> None:
        self.endpoint.resume()
        spin_until(self.executor, lambda: bool(self._ready), timeout=timeout,
                   what="the next complete lockstep tick", where=self._where)
        self.current_ns = self._ready.pop(0)

    def step(self, linear: float | None = 0.0, angular: float = 0.0, *, ticks: int = 1,
             timeout: float = 10.0) -> float:
        """Command ``(linear m/s, angular rad/s)`` for ``ticks`` ticks (None: send no command,
        the sim's watchdog then stops the robot), each acknowledged in turn; returns the sim
        time of the tick reached."""
        self.wait_first_tick(timeout)
        for _ in range(ticks):
            assert self.current_ns is not None
            if linear is not None:
                twist = self._Twist()
                twist.linear.x, twist.angular.z = float(linear), float(angular)
                self.endpoint.send_command(twist)
            self.endpoint.ack(self.current_ns)
            self._next(timeout)
        return self.time_s

    def close(self) -> None:
        """Leave the executor and destroy the node."""
        try:
            self.executor.remove_node(self.node)
        except Exception:  # the executor was shut down first
            pass
        self.node.destroy_node()


class SimHarness:
    """A ``SimNode`` for a scene in fast lockstep, with a :class:`LockstepDriver` as the
    participant ``control`` (``driver=False``: no driver, your own node takes part).
    ``params`` are further SimNode parameters (docs/topics.md)."""

    def __init__(self, context: Any, *, scene: str = "basic", seed: int = 0, robot: str = "",
                 driver: bool = True, params: dict[str, Any] | None = None) -> None:
        from rob1a_interfaces.ros.entry import events_executor
        from rob1a_sim.node import SimNode

        values: dict[str, Any] = {"scene": scene, "seed": seed, "robot": robot, "mode": "fast", "lockstep": True,
                                  "lockstep_resend": 0.05, **(params or {})}
        self.context = context
        self.executor = events_executor(context=context)
        self.node = SimNode(context=context, parameter_overrides=[Parameter(k, value=v) for k, v in values.items()])
        self.executor.add_node(self.node)
        self.driver = (LockstepDriver(context, self.executor, sonars=tuple(self.node.sim.robot.sonar_names),
                                      run_id=self.node.lockstep.run_id) if driver else None)
        self._nodes: list[Any] = []
        self._closed = False

    @property
    def time_s(self) -> float:
        """The sim's own time (s)."""
        return float(self.node.sim.time)

    @property
    def collisions(self) -> int:
        """Wall contacts so far."""
        return int(self.node.sim.readings.collisions)

    def add_node(self, node: NodeT) -> NodeT:
        """Spin ``node`` (made in this harness's context) with the sim; destroyed at close."""
        self.executor.add_node(node)
        self._nodes.append(node)
        return node

    def spin_until(self, condition: Callable[[], bool], *, timeout: float = 30.0, what: str = "the condition") -> None:
        """Spin until ``condition()`` holds, at most ``timeout`` wall seconds (else WaitTimeout)."""
        spin_until(self.executor, condition, timeout=timeout, what=what,
                   where=lambda: f"sim time {self.time_s:.2f} s")

    def close(self) -> None:
        """Destroy every node and shut the executor down (once; later calls do nothing)."""
        if self._closed:
            return
        self._closed = True
        if self.driver is not None:
            self.driver.close()
        for node in [*self._nodes, self.node]:
            try:
                self.executor.remove_node(node)
            except Exception:
                pass
            node.destroy_node()
        self.executor.shutdown()


class StackHarness:
    """Sim, filters and control of the run description ``lab`` in the caller's context
    (what ``rob1a run`` starts, minus the recorder), watched by the run monitor.

    ``controller``: a node class (or a function ``(context, parameter_overrides) -> Node``)
    in place of rob1a's control node; it is given ``use_sim_time``, the run's ``run_id``
    and ``controller_params`` (your node declares what it uses, e.g. through
    :class:`~rob1a_interfaces.ros.controller.LockstepController`). Without it the control
    node runs ``scenario``. ``params`` are ``node.param=value`` overrides as ``-p``."""

    def __init__(self, context: Any, *, scene: str = "basic", scenario: str | None = None, seed: int = 0,
                 robot: str | None = None, controller: Any = None, controller_params: dict[str, Any] | None = None,
                 params: dict[str, Any] | None = None, max_time: float = 600.0) -> None:
        from rob1a_bringup.api import RunError
        from rob1a_bringup.controllers.scenario import ScenarioController
        from rob1a_bringup.run.inputs import check_inputs, run_variables
        from rob1a_bringup.run.monitor import RunMonitorNode
        from rob1a_bringup.run.checks import check_overrides
        from rob1a_bringup.run.description import load_run_description
        from rob1a_interfaces.errors import Rob1aError
        from rob1a_interfaces.lockstep import new_run_id
        from rob1a_interfaces.ros.entry import events_executor

        if controller is not None and scenario is not None:
            raise RunError("give a scenario or a controller node, not both")
        try:
            self.inputs = check_inputs(scene, robot, ScenarioController(scenario) if scenario else ScenarioController())
            overrides: dict[str, dict[str, Any]] = {}
            for key, value in (params or {}).items():
                node_name, _, param = key.partition(".")
                overrides.setdefault(node_name, {})[param] = value
            description = load_run_description("lab", run_variables(self.inputs, seed=seed, max_sim_time=max_time),
                                               overrides)
            check_overrides(description, overrides)   # an unknown node or parameter: one line, as -p
        except Rob1aError as exc:
            raise RunError(str(exc)) from None
        self.seed = seed
        self._own_controller = controller
        self.run_id = new_run_id()
        self.context = context
        self._closed = False
        self.executor = events_executor(context=context)
        self.monitor = RunMonitorNode(context=context)
        self.executor.add_node(self.monitor)
        self.nodes: dict[str, Any] = {}
        self.trajectory: list[Pose] = []
        try:
            for node in description.nodes:
                values = {**node.parameters, "run_id": self.run_id}
                if node.name == "control" and controller is not None:
                    values = {"use_sim_time": True, "run_id": self.run_id, **(controller_params or {})}
                    made = controller(context=context,
                                      parameter_overrides=[Parameter(k, value=v) for k, v in values.items()])
                else:
                    cls = node.load_class()
                    declared = _declared(node.module)
                    made = cls(context=context, parameter_overrides=[
                        Parameter(k, value=v) for k, v in values.items() if k != "run_id" or "run_id" in declared])
                self.nodes[node.name] = made
                self.executor.add_node(made)
        except BaseException:
            self.close()
            raise
        from geometry_msgs.msg import PoseStamped

        from rob1a_interfaces import topics
        from rob1a_interfaces.ros import qos

        self.monitor.create_subscription(PoseStamped, topics.GROUND_TRUTH, self._on_truth, qos.SENSOR)

    def _on_truth(self, msg: Any) -> None:
        t = _stamp_ns(msg) / NS_PER_S
        if self.trajectory and self.trajectory[-1].t >= t:
            return  # a re-sent tick
        p = msg.pose
        self.trajectory.append(Pose(t, p.position.x, p.position.y, _yaw(p.orientation)))

    @property
    def sim(self) -> Any:
        """The SimNode."""
        return self.nodes["sim"]

    @property
    def controller(self) -> Any:
        """The control node: rob1a's, or yours."""
        return self.nodes["control"]

    @property
    def time_s(self) -> float:
        """The sim's own time (s)."""
        return float(self.sim.sim.time)

    @property
    def controller_name(self) -> str:
        """The scenario's name, or your controller node's."""
        return self.inputs.name if self._own_controller is None else self.controller.get_name()

    def spin_until(self, condition: Callable[[], bool], *, timeout: float = 60.0, what: str = "the condition") -> None:
        """Spin the stack until ``condition()`` holds, at most ``timeout`` wall seconds."""
        spin_until(self.executor, condition, timeout=timeout, what=what,
                   where=lambda: f"sim time {self.time_s:.2f} s, control: {self.monitor.state_text or 'no state yet'}")

    def run_to_end(self, *, timeout: float = 120.0) -> Outcome:
        """Spin until the controller's result and the sim's final marks (or the sim's time
        limit), at most ``timeout`` wall seconds; the run as an :class:`Outcome`."""
        monitor = self.monitor
        self.spin_until(lambda: (monitor.result is not None and (monitor.marks.final or not monitor.marks.values))
                        or self.sim.finished, timeout=timeout, what="the controller's result (control/result)")
        end = time.monotonic() + 0.2
        while time.monotonic() < end:  # the last messages in flight
            self.executor.spin_once(timeout_sec=0.01)
        result = monitor.result or {"result": "timeout", "reason": f"no result within the sim time limit "
                                                                   f"({self.time_s:g} s)"}
        values = monitor.marks.values
        per = {k: float(v) for k, v in values.items() if k.startswith("wp")}
        marks = Marks(per_waypoint=per, total=_float(values.get("total")), score=_float(values.get("score")),
                      points=_float(values.get("points")), final=monitor.marks.final)
        waypoints = tuple(Waypoint(wp.name or f"wp{i + 1}", wp.x, wp.y, wp.green_radius, wp.red_radius, wp.kind,
                                   per.get(f"wp{i + 1}")) for i, wp in enumerate(self.inputs.scene.waypoints))
        log = tuple(LogEntry(line.sim_time, line.text) for line in monitor.log)
        contacts = tuple(e.t for e in log if e.text.startswith("sim: wall contact"))
        collisions = int(monitor.status.get("collisions", "0") or 0)
        distance = sum(math.hypot(b.x - a.x, b.y - a.y) for a, b in zip(self.trajectory, self.trajectory[1:]))
        summary = {"result": str(result.get("result")), "reason": str(result.get("reason", "")),
                   "sim_time_s": round(self.time_s, 3), "collisions": collisions, "distance_m": round(distance, 3),
                   "control_result": result}
        return Outcome(result=summary["result"], reason=summary["reason"], scene=self.inputs.scene.name,
                       robot=self.inputs.robot.name, scenario=self.controller_name,
                       seed=self.seed, marks=marks, waypoints=waypoints, trajectory=tuple(self.trajectory), log=log,
                       sim_time_s=self.time_s, wall_time_s=time.monotonic() - monitor.started,
                       distance_m=round(distance, 3), collisions=collisions, collision_times_s=contacts,
                       summary=summary)

    def close(self) -> None:
        """Destroy every node and shut the executor down (once; later calls do nothing).
        Close a stack before another run in the same domain: its control node's latched
        result would otherwise reach that run's sim."""
        if self._closed:
            return
        self._closed = True
        for node in [*self.nodes.values(), self.monitor]:
            try:
                self.executor.remove_node(node)
            except Exception:
                pass
            node.destroy_node()
        self.nodes.clear()
        self.executor.shutdown()


def _declared(module: str) -> set[str]:
    import importlib

    specs = getattr(importlib.import_module(module), "PARAMETERS", ())
    return {spec.name for spec in specs}


def _float(text: Any) -> float | None:
    try:
        return float(text)
    except (TypeError, ValueError):
        return None
