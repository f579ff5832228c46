"""The learner's node as the run engine sees it, either kind: :class:`LearnerNode` (the
runtime of a :class:`~rob1a_bringup.controllers.node.NodeController`).

Started before the sim, it decides whether the run goes in lockstep with the node (the node
declares the parameter ``participant`` and leaves ``lockstep`` true) or realtime without
it, watches for the node's end, and publishes that end as the run's result. Its two kinds
start the node: :class:`~rob1a_bringup.controllers.node_in_process.InProcessNode` and
:class:`~rob1a_bringup.controllers.node_command.NodeProcess`.
"""

from __future__ import annotations

import dataclasses
import json
import time
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Mapping, Sequence

import yaml

from rob1a_bringup.run.controller import ControllerEnd, ControllerStart, RunContext, Summary, Turn
from rob1a_bringup.run.description import NodeDescription, RunDescription

if TYPE_CHECKING:
    from rclpy.node import Node

    from rob1a_interfaces.ros.spinning import SpinSlices

__all__ = ["NO_TICK_TIMEOUT_S", "LearnerNode", "NodeRunSettings", "adapt_description"]

NO_TICK_TIMEOUT_S = 20.0
"""Wall seconds a lockstep node has, once the sim started, to acknowledge its first tick."""


@dataclass(frozen=True)
class NodeRunSettings:
    """What a learner's node's runtime needs of the run: the node's label and own
    parameters, whether its log shows, and whether the run was asked to be realtime."""

    label: str
    node_params: Mapping[str, Any]
    verbose: bool = False
    realtime: bool = False
    rtf: float = 1.0


class LearnerNode:
    """The learner's node as the runner sees it (either kind): started before the sim,
    checked each turn of the run loop, closed at the end."""

    def __init__(self, settings: NodeRunSettings) -> None:
        self.settings = settings
        self.lockstep = True
        self.participant = "control"
        self.names: list[str] = []
        self.closed = False   # the learner's node publishes from its own code
        self.realtime = settings.realtime
        self.decision = ""
        self._monitor: Any = None
        self._result_pub: Any = None
        self._sim_started = 0.0
        self.exit_code: int | None = None

    # -- the runner's side -----------------------------------------------------------------

    def start(self, start: RunContext) -> ControllerStart:
        """Start the node, decide lockstep or realtime; the description to run (and, for a
        node that leaves the lockstep, the realtime run's wall limit)."""
        from std_msgs.msg import String

        from rob1a_interfaces import topics
        from rob1a_interfaces.ros import qos

        self._monitor = start.monitor
        self._result_pub = start.monitor.create_publisher(String, topics.CONTROL_RESULT, qos.STATE)
        params_dir = start.out_dir / "params"
        params_dir.mkdir(parents=True, exist_ok=True)
        params_file = params_dir / "node.yaml"
        params = {"use_sim_time": True, "run_id": start.run_id, **self.settings.node_params}
        params_file.write_text(yaml.safe_dump({"/**": {"ros__parameters": params}}, sort_keys=False))
        found = self._launch(start, params_file)
        if found is None:
            return ControllerStart(start.description)   # stopped by the user while starting
        participant, lockstep = found
        self.lockstep = isinstance(participant, str) and bool(participant) and lockstep is not False
        if self.lockstep:
            self.participant = str(participant)
            self.decision = f"node {self.settings.label}: lockstep participant {self.participant!r}"
        else:
            self.realtime = True
            why = ("its parameter lockstep is false" if participant
                   else "it declares no 'participant' parameter; a LockstepController would")
            self.decision = (f"node {self.settings.label} does not take part in the lockstep ({why}): the run is "
                             f"realtime without lockstep at {self.settings.rtf:g}x (--rtf)")
            start.notice(self.decision)
            max_wall = start.realtime_max_wall
        from rob1a_bringup.run.monitor import LogLine

        start.monitor.log.append(LogLine(0.0, self.decision))
        self._sim_started = time.monotonic()
        return ControllerStart(adapt_description(start.description, lockstep=self.lockstep,
                                                 participant=self.participant),
                               max_wall=None if self.lockstep else max_wall)

    def check(self) -> ControllerEnd | None:
        """The end of the run when the node ended it (or the time limit came), else None."""
        end = self._ended()
        if end is not None:
            return end
        monitor = self._monitor
        if monitor.sim_finished_at is not None:
            return ControllerEnd("time limit", f"the run reached --max-time (t = {monitor.sim_time:g} s) without a "
                              "control/result from the node")
        if (self.lockstep and monitor.first_tick is None
                and time.monotonic() - self._sim_started > NO_TICK_TIMEOUT_S):
            return ControllerEnd("crashed", f"the node declares the lockstep participant {self.participant!r} but "
                              f"acknowledged no tick within {NO_TICK_TIMEOUT_S:g} s (does its LockstepController "
                              "get spun?)")
        return None

    def finish(self, end: ControllerEnd) -> None:
        """The node's end as the run's result: the sim freezes the marks there."""
        from std_msgs.msg import String

        from rob1a_bringup.run.monitor import LogLine

        for line in end.log_lines:
            self._monitor.log.append(LogLine(self._monitor.sim_time, line))
        self._result_pub.publish(String(data=json.dumps({"result": end.result, "reason": end.reason,
                                                         "sim_time_s": round(self._monitor.sim_time, 4)})))

    def attach(self, nodes: Sequence[Node], slices: SpinSlices) -> Turn | None:
        return None

    @property
    def mode(self) -> str:
        """``realtime`` (asked for, or the node is not in the lockstep) or ``fast``."""
        return "realtime" if self.realtime else "fast"

    def summary(self) -> dict[str, Any]:
        """What summary.json says about the node."""
        return {"node": self.settings.label, "names": self.names, "lockstep": self.lockstep,
                "participant": self.participant if self.lockstep else None, "mode": self.mode,
                "decision": self.decision, "exit_code": self.exit_code}

    def summarize(self, summary: Summary, control_result: Mapping[str, object] | None) -> None:
        summary["mode"] = self.mode
        summary["lockstep"] = self.lockstep
        summary["node"] = {**self.summary(), "result_message": control_result}

    # -- per kind ----------------------------------------------------------------------------

    def _launch(self, start: RunContext, params_file: Path) -> tuple[Any, Any] | None:
        raise NotImplementedError

    def _ended(self) -> ControllerEnd | None:
        raise NotImplementedError

    def close(self) -> None:
        raise NotImplementedError


def adapt_description(description: RunDescription, *, lockstep: bool, participant: str) -> RunDescription:
    """The sim waits for the node's participant, or (a plain node) runs realtime, unlocked."""
    nodes = []
    for node in description.nodes:
        params = dict(node.parameters)
        if "lockstep_participants" in params:
            if lockstep:
                params["lockstep_participants"] = [participant]
            else:
                params.update(lockstep=False, mode="realtime")
        nodes.append(NodeDescription(node.name, node.entry, params))
    return dataclasses.replace(description, nodes=tuple(nodes))
