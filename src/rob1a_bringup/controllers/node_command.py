"""``rob1a run --node-cmd``: the learner's node started by its own command, in its own process.

:class:`NodeProcess` starts the command in the current folder with ``--ros-args
--params-file FILE`` appended (as ``ros2 launch`` would), its output in
``RUN_FOLDER/node.log``, waits until its node is in the ROS graph and asks it through its
parameter services (rcl_interfaces GetParameters) whether it takes part in the lockstep.
"""

from __future__ import annotations

import signal
import subprocess
import time
from pathlib import Path
from typing import Any

from rob1a_bringup.run.controller import ControllerEnd, RunContext
from rob1a_bringup.controllers.learner import LearnerNode, NodeRunSettings
from rob1a_bringup.controllers.node_spec import NodeCommand, NodeSpecError
from rob1a_bringup.controllers.program import traceback_tail
from rob1a_bringup.run.processes import stop_process

__all__ = ["NODE_LOG", "NODE_START_TIMEOUT_S", "PARAM_NAMES", "PARAM_SERVICE_TIMEOUT_S", "NodeProcess"]

NODE_LOG = "node.log"
NODE_START_TIMEOUT_S = 30.0
"""Wall seconds a ``--node-cmd`` process has to put its node in the ROS graph."""
PARAM_SERVICE_TIMEOUT_S = 5.0
"""Wall seconds a discovered node has to offer its parameter services (else it counts as plain)."""
PARAM_NAMES = ("participant", "lockstep")
"""What tells a lockstep participant (LockstepController, ControlNode) from a plain node."""


class NodeProcess(LearnerNode):
    """``--node-cmd``: the command in its own process; its node found in the graph."""

    def __init__(self, settings: NodeRunSettings, command: NodeCommand) -> None:
        super().__init__(settings)
        self.command = command
        self.proc: subprocess.Popen | None = None
        self._log: Any = None
        self.log_path: Path | None = None
        self._ours: set[str] = set()

    def _launch(self, start: RunContext, params_file: Path) -> tuple[Any, Any] | None:
        from rob1a_interfaces.children import ParentPipe, start_child

        self.log_path = log_path = start.out_dir / NODE_LOG
        self._log = open(log_path, "wb")  # noqa: SIM115 - closed in close()
        self._pipe = ParentPipe()
        # The run's own nodes (the monitor, a live view) are in the graph already; the sim,
        # the filters and the recorder come after the learner's node.
        self._ours = {f"{ns.rstrip('/')}/{name}" for name, ns in start.monitor.get_node_names_and_namespaces()}
        self._ours |= {"/recorder", *(f"/{n.name}" for n in start.description.nodes)}
        self.proc = start_child([*self.command.argv, "--ros-args", "--params-file", str(params_file)],
                                pipe=self._pipe, pass_fds=start.pass_fds, env=start.child_env,
                                stdout=self._log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                start_new_session=True)
        return self._discover(start)

    def _discover(self, start: RunContext) -> tuple[Any, Any] | None:
        """Wait for the command's node(s) in the graph and ask each for its lockstep parameters."""
        from rclpy.parameter_client import AsyncParameterClient

        monitor = start.monitor
        clients: dict[str, tuple[Any, Any]] = {}
        seen_at: dict[str, float] = {}
        answers: dict[str, tuple[Any, Any]] = {}
        deadline = time.monotonic() + NODE_START_TIMEOUT_S
        first_answer: float | None = None
        while True:
            start.spin(0.02)
            if start.stop.requested:
                return None
            assert self.proc is not None
            if self.proc.poll() is not None:
                raise NodeSpecError(f"--node-cmd {self.command.text!r}: exited with code {self.proc.returncode} "
                                    f"before its node started: {self._last_line()}")
            now = time.monotonic()
            if now > deadline:
                raise NodeSpecError(f"--node-cmd {self.command.text!r}: no ROS node appeared within "
                                    f"{NODE_START_TIMEOUT_S:g} s (does it create and spin an rclpy node? "
                                    f"its output: {self.log_path})")
            for name, ns in monitor.get_node_names_and_namespaces():
                full = f"{ns.rstrip('/')}/{name}"
                if full not in self._ours and full not in clients:
                    clients[full] = (AsyncParameterClient(monitor, full), None)
                    seen_at[full] = now
                    self.names.append(name)
            for full, (client, future) in list(clients.items()):
                if full in answers:
                    continue
                if future is None and client.services_are_ready():
                    clients[full] = (client, client.get_parameters(list(PARAM_NAMES)))
                elif future is None and now - seen_at[full] > PARAM_SERVICE_TIMEOUT_S:
                    answers[full] = (None, None)   # no parameter services: not a LockstepController node
                    first_answer = first_answer or now
                elif future is not None and future.done():
                    values = future.result().values if future.result() is not None else []
                    answers[full] = tuple(_plain(v) for v in values) if len(values) == 2 else (None, None)
                    first_answer = first_answer or now
            for participant, lockstep in answers.values():
                if participant:
                    return participant, lockstep
            # A process may start several nodes: give the others a moment to answer too.
            if answers and len(answers) == len(clients) and first_answer is not None and now - first_answer > 1.0:
                return None, None

    def _last_line(self) -> str:
        tail = traceback_tail(self.log_path) if self.log_path is not None else []
        return tail[-1].strip() if tail else "(no output)"

    def _ended(self) -> ControllerEnd | None:
        if self.proc is None:
            return None
        code = self.proc.poll()
        if code is None:
            return None
        self.exit_code = code
        t = self._monitor.sim_time
        if code == 0:
            return ControllerEnd("finished", f"the node's process ended at t = {t:.2f} s")
        tail = traceback_tail(self.log_path, 6) if self.log_path is not None else []
        return ControllerEnd("crashed", f"the node's process ended with exit code {code} at t = {t:.2f} s: "
                          f"{self._last_line()}", [f"node: {line.strip()}" for line in tail])

    def close(self) -> None:
        if self.proc is not None and self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)   # rclpy's own handler: its main() ends cleanly
            try:
                self.proc.wait(timeout=3.0)
            except subprocess.TimeoutExpired:
                stop_process(self.proc)
        if self.proc is not None and self.exit_code is None:
            self.exit_code = self.proc.returncode
        if getattr(self, "_pipe", None) is not None:
            self._pipe.close()
        if self._log is not None:
            self._log.close()
            self._log = None

    def summary(self) -> dict[str, Any]:
        return {**super().summary(), "command": list(self.command.argv), "log": NODE_LOG}


def _plain(value: Any) -> Any:
    """A rcl_interfaces ParameterValue as Python (None when not set)."""
    from rclpy.parameter import parameter_value_to_python

    return None if value.type == 0 else parameter_value_to_python(value)
