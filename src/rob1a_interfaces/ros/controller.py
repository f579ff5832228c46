"""Make your own rclpy node a lockstep participant in three lines.

A learner's controller reads the sim's topics and publishes ``cmd_vel``. With
:class:`LockstepController` it takes part in the lockstep (the sim waits for it, runs are
exact and faster than real time) without knowing the protocol::

    class StopAtWall(Node):
        def __init__(self, **kwargs):
            super().__init__("stop_at_wall", **kwargs)
            self.front = math.inf
            self.lockstep = LockstepController(self, self.step)
            self.lockstep.subscribe(Range, "sonar/front", self.on_front)

        def on_front(self, msg: Range) -> None:
            self.front = msg.range

        def step(self, time_s: float) -> Twist:
            if self.front < 0.3:
                self.lockstep.publish_result("succeeded", "stopped at the wall")
                return Twist()
            return Twist(linear=Vector3(x=0.2))

``step(time_s)`` is called once per control period, after every input of that tick
arrived; what it returns (a ``Twist``, or None for no command) is published on
``cmd_vel``, then the tick is acknowledged. It declares the parameters ``participant``
(default ``control``), ``run_id``, ``period`` (0.05 s) and ``lockstep`` (true); with
``lockstep:=false`` ``step`` runs on a timer at the period instead (the node's clock: sim
time with ``use_sim_time:=true``). See docs/lockstep.md.
"""

from __future__ import annotations

import json
from typing import Any, Callable

from geometry_msgs.msg import Twist
from rclpy.node import Node
from rclpy.qos import QoSProfile
from std_msgs.msg import String

from rob1a_interfaces import topics
from rob1a_interfaces.ros import local_delivery, qos
from rob1a_interfaces.ros.lockstep import ParticipantEndpoint
from rob1a_interfaces.ros.params import ParamSpec, declare_parameters, one_word

__all__ = ["CONTROLLER_PARAMETERS", "LockstepController"]

NS_PER_S = 1_000_000_000

CONTROLLER_PARAMETERS = (
    ParamSpec("participant", "control", "Name in the lockstep acks (one of the sim's lockstep_participants)",
              read_only=True, validator=one_word),
    ParamSpec("run_id", "", "The run to take part in (one word); empty: the first run heard", read_only=True,
              validator=lambda v: v and one_word(v)),
    ParamSpec("period", 0.05, "Control period in sim seconds (a multiple of the sim's tick)", read_only=True,
              minimum=0.001, maximum=1.0),
    ParamSpec("lockstep", True, "Take part in the sim's lockstep (otherwise a timer at the period)",
              read_only=True),
)


class LockstepController:
    """Runs ``step(time_s) -> Twist | None`` once per control period of ``node``, in lockstep.

    Subscribe the inputs ``step`` needs with :meth:`subscribe` (before the node spins);
    end the run with :meth:`publish_result`."""

    def __init__(self, node: Node, step: Callable[[float], Twist | None], *, filtered: bool = False) -> None:
        self.node = node
        self._step = step
        p = declare_parameters(node, CONTROLLER_PARAMETERS)
        self.period = p["period"]
        self.lockstep = p["lockstep"]
        self._cmd_pub = local_delivery.create_publisher(node, Twist, topics.CMD_VEL, qos.COMMAND)
        self._result_pub = local_delivery.create_publisher(node, String, topics.CONTROL_RESULT, qos.STATE)
        self.result: dict[str, Any] | None = None
        self._endpoint = ParticipantEndpoint(
            node, participant=p["participant"], on_complete=self._on_tick, run_id=p["run_id"],
            sources=[topics.LOCKSTEP_TICK] + ([topics.FILTERS_TICK] if filtered else []),
            period_ns=round(self.period * NS_PER_S), command_publisher=self._cmd_pub)
        if self.lockstep:
            # The tick subscriptions come after the inputs': once the node spins.
            self._starter = node.create_timer(0.0, self.start)
        else:
            node.create_timer(self.period, self._on_timer)

    def subscribe(self, msg_type: Any, topic: str, callback: Callable[[Any], Any],
                  qos_profile: QoSProfile = qos.SENSOR) -> Any:
        """Subscribe an input: ``callback(msg)`` runs before the tick it belongs to is stepped."""
        if not self.lockstep:
            return self.node.create_subscription(msg_type, topic, callback, qos_profile)
        return self._endpoint.subscribe(msg_type, topic, callback, qos_profile)

    def _on_tick(self, stamp_ns: int) -> bool:
        if not self._endpoint.core.due(stamp_ns):
            self._endpoint.ack(stamp_ns)
            return True
        command = self._step(stamp_ns / NS_PER_S)
        if command is not None:
            self._endpoint.send_command(command)
        self._endpoint.ack(stamp_ns)
        return True

    def _on_timer(self) -> None:
        command = self._step(self.node.get_clock().now().nanoseconds / NS_PER_S)
        if command is not None:
            self._cmd_pub.publish(command)

    def start(self) -> None:
        """Listen to the sim's ticks (called for you when the node first spins)."""
        self._starter.cancel()
        self._endpoint.start()

    def publish_result(self, result: str = "succeeded", reason: str = "", **figures: Any) -> None:
        """End the run: publish ``control/result`` once (``result`` is ``succeeded`` or
        ``failed``; ``figures`` are extra JSON fields, e.g. ``distance_m``)."""
        if result not in ("succeeded", "failed"):
            raise ValueError(f"result must be 'succeeded' or 'failed', got {result!r}")
        if self.result is None:
            self.result = {"result": result, "reason": reason, **figures}
            self._result_pub.publish(String(data=json.dumps(self.result)))
