"""The learner's node as the runner sees it, either kind (:mod:`rob1a_bringup.node_run`).

:class:`LearnerNode` is what :func:`rob1a_bringup.runner.execute_run` starts before the
sim (given a :class:`NodeStart`), checks each turn of its run loop and closes at the end:
it decides whether the run goes in lockstep with the node (the node declares the parameter
``participant``) or realtime without it, watches for the node's end, and publishes that
end as the run's result. Its two kinds start the node:
:class:`rob1a_bringup.node_in_process.InProcessNode` (``--node``) and
:class:`rob1a_bringup.node_command.NodeProcess` (``--node-cmd``).
"""

from __future__ import annotations

import dataclasses
import json
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from rob1a_bringup.node_request import NodeRunRequest
from rob1a_bringup.program_run import ProgramEnd
from rob1a_bringup.run_description import RunDescription
from rob1a_bringup.run_request import wall_limit

__all__ = ["NO_TICK_TIMEOUT_S", "LearnerNode", "NodeStart", "adapt_description"]

NO_TICK_TIMEOUT_S = 20.0
"""Wall seconds a lockstep node has, once the sim started, to acknowledge its first tick."""


@dataclass
class NodeStart:
    """What a learner's node needs from the runner when the run starts (before the sim)."""

    settings: Any                  # the run's RunSettings (max_wall is adjusted to the mode)
    description: RunDescription    # with the run's identity (the sim is adapted to the node)
    monitor: Any                   # the run's RunMonitorNode (graph queries, the end result, the run log)
    spin: Any                      # spin(timeout_s): one turn of the run's executor
    domain_id: int
    child_env: dict[str, str]      # environment of a node process (the run's domain)
    pass_fds: tuple[int, ...]      # descriptors a node process keeps (the domain's lock)
    run_id: str
    stop: Any                      # StopRequests


class LearnerNode:
    """The learner's node as the runner sees it (either kind): started before the sim,
    checked each turn of the run loop, closed at the end."""

    def __init__(self, request: NodeRunRequest) -> None:
        self.request = request
        self.lockstep = True
        self.participant = "control"
        self.names: list[str] = []
        self.mode = request.mode
        self.decision = ""
        self._monitor: Any = None
        self._result_pub: Any = None
        self._sim_started = 0.0
        self.exit_code: int | None = None

    # -- the runner's side -----------------------------------------------------------------

    def start(self, start: NodeStart) -> RunDescription:
        """Start the node, decide lockstep or realtime, return the description to run."""
        from std_msgs.msg import String

        from rob1a_interfaces import topics
        from rob1a_interfaces.ros import qos

        self._monitor = start.monitor
        self._result_pub = start.monitor.create_publisher(String, topics.CONTROL_RESULT, qos.STATE)
        params_dir = start.settings.out_dir / "params"
        params_dir.mkdir(parents=True, exist_ok=True)
        params_file = params_dir / "node.yaml"
        params = {"use_sim_time": True, "run_id": start.run_id, **self.request.node_params}
        params_file.write_text(yaml.safe_dump({"/**": {"ros__parameters": params}}, sort_keys=False))
        found = self._launch(start, params_file)
        if found is None:
            return start.description   # stopped by the user while starting
        participant, lockstep = found
        self.lockstep = isinstance(participant, str) and bool(participant) and lockstep is not False
        if self.lockstep:
            self.participant = str(participant)
            self.decision = f"node {self.request.label}: lockstep participant {self.participant!r}"
        else:
            self.mode = "realtime"
            why = ("its parameter lockstep is false" if participant
                   else "it declares no 'participant' parameter; a LockstepController would")
            self.decision = (f"node {self.request.label} does not take part in the lockstep ({why}): the run is "
                             f"realtime without lockstep at {self.request.rtf:g}x (--rtf)")
            print(f"rob1a run: {self.decision}", file=sys.stderr, flush=True)
            start.settings.max_wall = wall_limit(self.request.max_time, self.request.rtf, realtime=True)
        from rob1a_bringup.monitor_node import LogLine

        start.monitor.log.append(LogLine(0.0, self.decision))
        self._sim_started = time.monotonic()
        return adapt_description(start.description, lockstep=self.lockstep, participant=self.participant)

    def check(self) -> ProgramEnd | None:
        """The end of the run when the node ended it (or the time limit came), else None."""
        end = self._ended()
        if end is not None:
            return end
        monitor = self._monitor
        if monitor.sim_finished_at is not None:
            return ProgramEnd("time limit", f"the run reached --max-time (t = {monitor.sim_time:g} s) without a "
                              "control/result from the node")
        if (self.lockstep and monitor.first_tick is None
                and time.monotonic() - self._sim_started > NO_TICK_TIMEOUT_S):
            return ProgramEnd("crashed", f"the node declares the lockstep participant {self.participant!r} but "
                              f"acknowledged no tick within {NO_TICK_TIMEOUT_S:g} s (does its LockstepController "
                              "get spun?)")
        return None

    def finish(self, end: ProgramEnd) -> None:
        """The node's end as the run's result: the sim freezes the marks there."""
        from std_msgs.msg import String

        from rob1a_bringup.monitor_node import LogLine

        for line in end.log_lines:
            self._monitor.log.append(LogLine(self._monitor.sim_time, line))
        self._result_pub.publish(String(data=json.dumps({"result": end.result, "reason": end.reason,
                                                         "sim_time_s": round(self._monitor.sim_time, 4)})))

    def summary(self) -> dict[str, Any]:
        """What summary.json says about the node."""
        return {"node": self.request.label, "names": self.names, "lockstep": self.lockstep,
                "participant": self.participant if self.lockstep else None, "mode": self.mode,
                "decision": self.decision, "exit_code": self.exit_code}

    # -- per kind ----------------------------------------------------------------------------

    def _launch(self, start: NodeStart, params_file: Path) -> tuple[Any, Any] | None:
        raise NotImplementedError

    def _ended(self) -> ProgramEnd | None:
        raise NotImplementedError

    def close(self) -> None:
        raise NotImplementedError


def adapt_description(description: RunDescription, *, lockstep: bool, participant: str) -> RunDescription:
    """The sim waits for the node's participant, or (a plain node) runs realtime, unlocked."""
    from rob1a_bringup.run_description import NodeDescription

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
