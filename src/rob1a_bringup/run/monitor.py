"""RunMonitorNode: watches a run from the outside (clock, control state and result,
simulator status, marks and events) for the live status line, the run log and the end."""

from __future__ import annotations

import functools
import json
import time
from dataclasses import dataclass, field
from typing import Callable

from diagnostic_msgs.msg import DiagnosticStatus
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from std_msgs.msg import String

from rob1a_interfaces import topics
from rob1a_interfaces.ros import local_delivery, qos
from rob1a_interfaces.ros.serialized import header_stamp_ns

__all__ = ["LogLine", "RunMonitorNode"]


@dataclass(frozen=True)
class LogLine:
    """One line of the run log, at a sim time."""

    sim_time: float
    text: str


@dataclass
class _Marks:
    values: dict[str, str] = field(default_factory=dict)
    final: bool = False


class RunMonitorNode(Node):
    """Subscribes what a run reports and keeps the latest of each, plus the run log."""

    def __init__(self, **kwargs) -> None:
        super().__init__("run_monitor", **kwargs)
        self.sim_time = 0.0
        self.state_text = ""
        self.result: dict | None = None
        self.status: dict[str, str] = {}
        self.marks = _Marks()
        self.log: list[LogLine] = []
        self.started = time.monotonic()
        # Wall and sim time of the first tick after 0 and of the result: the steady run's pace.
        self.first_tick: tuple[float, float] | None = None
        self.sim_finished_at: float | None = None
        self.result_at: tuple[float, float] | None = None
        self._last_state = ""
        self.on_result: Callable[[], None] | None = None
        """Called once the result came (the run loop's wake-up)."""
        # /clock comes every tick: read raw, its time straight out of the bytes.
        # In-process where the run's nodes publish them (speed_layers' local_delivery).
        subscribe = functools.partial(local_delivery.create_subscription, self)
        subscribe(Clock, topics.CLOCK, self._on_clock, qos.CLOCK, raw=True)
        subscribe(String, topics.CONTROL_STATE, self._on_state, qos.STATUS)
        qos.subscribe_any_publisher(self, String, topics.CONTROL_RESULT, self._on_result)  # any publisher QoS
        subscribe(DiagnosticStatus, topics.SIM_STATUS, self._on_status, qos.STATUS)
        subscribe(DiagnosticStatus, topics.SIM_MARKS, self._on_marks, qos.STATUS)
        subscribe(String, topics.SIM_EVENTS, self._on_event, qos.EVENTS)

    def _on_clock(self, data: bytes) -> None:
        self.sim_time = header_stamp_ns(data) * 1e-9
        if self.first_tick is None and self.sim_time > 0:
            self.first_tick = (time.monotonic(), self.sim_time)

    @property
    def running_real_time_factor(self) -> float | None:
        """Sim seconds per wall second from the first tick to the result (start-up and
        shutdown left out)."""
        if self.first_tick is None or self.result_at is None:
            return None
        wall = self.result_at[0] - self.first_tick[0]
        return (self.result_at[1] - self.first_tick[1]) / wall if wall > 0 else None

    def _on_state(self, msg: String) -> None:
        self.state_text = msg.data
        if msg.data != self._last_state:
            self._last_state = msg.data
            self.log.append(LogLine(self.sim_time, f"control: {msg.data}"))

    def _on_result(self, msg: String) -> None:
        if self.result is not None:
            return
        self.result_at = (time.monotonic(), self.sim_time)
        try:
            result = json.loads(msg.data)
        except json.JSONDecodeError:
            result = None
        if not isinstance(result, dict):
            result = {"result": "failed", "reason": f"unreadable control result {msg.data[:80]!r}"}
        self.result = result
        if self.on_result is not None:
            self.on_result()
        self.log.append(LogLine(self.sim_time, f"result: {result.get('result')}"
                                + (f" ({result['reason']})" if result.get("reason") else "")))

    def _on_status(self, msg: DiagnosticStatus) -> None:
        values = {kv.key: kv.value for kv in msg.values}
        before = int(self.status.get("collisions", "0"))
        after = int(values.get("collisions", "0"))
        if after > before:
            self.log.append(LogLine(self.sim_time, f"sim: wall contact ({after} so far)"))
        if values.get("watchdog_stopped") == "true" and self.status.get("watchdog_stopped") != "true":
            self.log.append(LogLine(self.sim_time, "sim: no cmd_vel any more, robot stopped by the watchdog"))
        self.status = values
        if msg.message == "finished" and self.sim_finished_at is None:
            self.sim_finished_at = time.monotonic()  # the sim reached its duration and stopped

    def _on_marks(self, msg: DiagnosticStatus) -> None:
        self.marks = _Marks(values={kv.key: kv.value for kv in msg.values}, final=msg.message == "final")

    def _on_event(self, msg: String) -> None:
        self.log.append(LogLine(self.sim_time, f"marks: {msg.data}"))
