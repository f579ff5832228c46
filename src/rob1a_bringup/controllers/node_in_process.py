"""``rob1a run --node``: the learner's node class built and spun in this process.

:class:`InProcessNode` initialises rclpy's default context for the run (its domain, and
``--ros-args --params-file`` with the node's parameters), builds ``Class()`` on it, checks
every ``-p node.NAME`` against the node's parameters, and spins it with its own executor
in its own thread; an exception in the node or its ``rclpy.shutdown()`` ends the run, not
the runner.
"""

from __future__ import annotations

import threading
from pathlib import Path
from typing import Any

from rob1a_bringup.run.controller import ControllerEnd, RunContext
from rob1a_bringup.controllers.learner import LearnerNode, NodeRunSettings
from rob1a_bringup.controllers.node_spec import NodeSpecError, describe_exception

__all__ = ["InProcessNode"]


class InProcessNode(LearnerNode):
    """``--node``: the class built on rclpy's default context, spun in its own thread."""

    def __init__(self, settings: NodeRunSettings, cls: type) -> None:
        super().__init__(settings)
        self.cls = cls
        self.node: Any = None
        self._executor: Any = None
        self._thread: threading.Thread | None = None
        self._quit = threading.Event()
        self._error: BaseException | None = None
        self._context: Any = None

    def _launch(self, start: RunContext, params_file: Path) -> tuple[Any, Any] | None:
        import rclpy
        from rclpy.signals import SignalHandlerOptions

        from rob1a_interfaces.ros.entry import events_executor

        if rclpy.ok():
            raise NodeSpecError(f"--node {self.settings.label}: rclpy's default context is already in use in this "
                                "process (run the node with --node-cmd)")
        log_args = [] if self.settings.verbose else ["--log-level", "warn"]
        rclpy.init(args=["--ros-args", "--params-file", str(params_file), *log_args], domain_id=start.domain_id,
                   signal_handler_options=SignalHandlerOptions.NO)
        from rclpy.utilities import get_default_context

        self._context = get_default_context()
        try:
            self.node = self.cls()
        except Exception as exc:
            raise NodeSpecError(f"--node {self.settings.label}: {self.cls.__name__}() raised "
                                f"{describe_exception(exc)}") from None
        self.names = [self.node.get_name()]
        unknown = sorted(name for name in self.settings.node_params if not self.node.has_parameter(name))
        if unknown:
            names = ", ".join(sorted(self.node.get_parameters_by_prefix("")))
            raise NodeSpecError(f"-p node.{unknown[0]}: node {self.names[0]} ({self.settings.label}) has no "
                                f"parameter {unknown[0]!r} (its parameters: {names})")
        participant = self.node.get_parameter("participant").value if self.node.has_parameter("participant") else None
        lockstep = self.node.get_parameter("lockstep").value if self.node.has_parameter("lockstep") else None
        self._executor = events_executor(context=self._context)
        self._executor.add_node(self.node)
        self._thread = threading.Thread(target=self._spin, name=f"node {self.settings.label}", daemon=True)
        self._thread.start()
        return participant, lockstep

    def _spin(self) -> None:
        from rclpy.executors import ExternalShutdownException

        try:
            while not self._quit.is_set() and self._context.ok():
                self._executor.spin_once(timeout_sec=0.05)
        except ExternalShutdownException:
            pass   # the node shut its context down: its end
        except BaseException as exc:  # the learner's callback raised: the run's end, not the runner's
            self._error = exc

    def _ended(self) -> ControllerEnd | None:
        if self._thread is None or self._thread.is_alive():
            return None
        t = self._monitor.sim_time
        if self._error is not None:
            text = describe_exception(self._error)
            return ControllerEnd("crashed", f"the node raised {text} at t = {t:.2f} s", [f"node: {text}"])
        return ControllerEnd("finished", f"the node shut down at t = {t:.2f} s")

    def close(self) -> None:
        import rclpy

        self._quit.set()
        if self._thread is not None:
            self._thread.join(timeout=5.0)
        if self._executor is not None:
            self._executor.shutdown()
        if self.node is not None:
            try:
                self.node.destroy_node()
            except Exception:  # a node already destroyed with its context
                pass
        if self._context is not None:
            self._context.try_shutdown()
            rclpy.try_shutdown()   # and a fresh default context for the next run of this process
