"""A learner's own ROS 2 node as the run's controller: ``rob1a run --node`` / ``--node-cmd``.

:class:`NodeController` is the request's controller value (a node class named by a
:class:`~rob1a_bringup.controllers.node_spec.NodeSpec`, or a command); its run description is
``node`` (sim + filters), and in any other description the learner's node takes the control
node's place. ``-p node.NAME=VALUE`` are the node's own parameters (:meth:`NodeController.split_params`).

:class:`LearnerNode` is its runtime, either kind: started before the sim, it decides
whether the run goes in lockstep with the node (the node declares the parameter
``participant`` — ``LockstepController`` and the control node do — and leaves ``lockstep``
true) or realtime without it at ``--rtf`` (said in one line at the terminal, in ``run.log``
and in ``summary.json``), watches for the node's end and publishes that end as the run's
result. Its two kinds start the node:
:class:`~rob1a_bringup.controllers.node_in_process.InProcessNode` (``--node``: the class
built on rclpy's default context, initialised for the run with its domain and a params file,
spun in its own thread) and :class:`~rob1a_bringup.controllers.node_command.NodeProcess`
(``--node-cmd``: the command in its own process, output in ``RUN_FOLDER/node.log``, asked
through its parameter services). The run ends at the node's ``control/result``, at
``--max-time`` (``time limit``), or when the node ends (``finished`` / ``crashed``).
"""

from __future__ import annotations

import dataclasses
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Sequence

from rob1a_bringup.controllers.learner import LearnerNode, NodeRunSettings
from rob1a_bringup.controllers.node_command import NodeProcess
from rob1a_bringup.controllers.node_in_process import InProcessNode
from rob1a_bringup.controllers.node_spec import NodeCommand, NodeSpec, load_node_class
from rob1a_bringup.run.controller import ControllerPlan, Overrides
from rob1a_bringup.run.request import LabRunError

if TYPE_CHECKING:
    from rob1a_interfaces.robot import RobotSpec
    from rob1a_sim import Scene

__all__ = ["NodeController", "node_run_argv"]


@dataclass(frozen=True)
class NodeController:
    """``--node SPEC`` (``node``) or ``--node-cmd COMMAND`` (``command``): give one."""

    node: NodeSpec | None = None
    command: NodeCommand | None = None
    verbose: bool = False

    kind = "node"
    in_processes = False

    def __post_init__(self) -> None:
        if (self.node is None) == (self.command is None):
            raise LabRunError("--node and --node-cmd: give one (your node in this process, or its command)")

    @property
    def layout(self) -> str:
        return "one process" if self.node is not None else "node in its own process"

    def split_params(self, overrides: Overrides) -> tuple[dict[str, dict[str, object]], dict[str, object]]:
        """``node.X`` are the learner's node's own (for its params file); ``control.X`` is refused."""
        if "control" in overrides:
            name, value = next(iter(overrides["control"].items()))
            raise LabRunError(f"-p control.{name}={value}: with --node your node is the controller: its parameters are "
                              "-p node.NAME=VALUE")
        return ({name: dict(values) for name, values in overrides.items() if name != "node"},
                dict(overrides.get("node", {})))

    def plan(self, scene: Scene) -> ControllerPlan:
        """The node's class is loaded now (before anything starts), so a bad one is one line;
        the summary names the node by its spec with the class found, or by its command (the
        program's file name first)."""
        if self.node is not None:
            cls = load_node_class(self.node)
            spec = self.node if self.node.class_name else dataclasses.replace(self.node, class_name=cls.__name__)
            label, stem, loaded = spec.label, spec.class_name or spec.module, cls
        else:
            assert self.command is not None
            label = " ".join(Path(w).name if i == 0 else w for i, w in enumerate(self.command.argv))
            stem, loaded = Path(self.command.argv[-1]).stem, None
        return ControllerPlan(name=label, source="", run_description="node", folder_stem=stem,
                              replaces=("control",), metadata={"node": label}, loaded=loaded)

    def check_robot(self, plan: ControllerPlan, robot: RobotSpec) -> None:
        return None

    def runtime(self, plan: ControllerPlan, *, realtime: bool, rtf: float) -> LearnerNode:
        settings = NodeRunSettings(label=plan.name, node_params=dict(plan.params), verbose=self.verbose,
                                   realtime=realtime, rtf=rtf)
        if isinstance(plan.loaded, type):
            return InProcessNode(settings, plan.loaded)
        assert self.command is not None
        return NodeProcess(settings, self.command)


def node_run_argv(node: NodeSpec, *, scene: str | Path, seed: int, out: str | Path, max_time: float | None = None,
                  run: str | None = None, extra: Sequence[str] = ()) -> list[str]:
    """The command of one ``rob1a run --node`` in its own process (what a grader starts per
    track and seed: nothing of one learner's run is shared with the next)."""
    argv = [sys.executable, "-m", "rob1a_bringup.cli", "run", "--scene", str(scene), "--seed", str(seed),
            *node.cli_args(), "--quiet", "-o", str(out)]
    if max_time is not None:
        argv += ["--max-time", f"{max_time:g}"]
    if run:
        argv += ["--run", run]
    return [*argv, *extra]
