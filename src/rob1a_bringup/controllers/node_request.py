"""What a run with a learner's node is asked to do (``rob1a run --node`` / ``--node-cmd``).

:class:`NodeRunRequest` is the typed request of such a run, checked when it is built: its
real-time factor, time limit and seed with :class:`~rob1a_bringup.run.request.RunRequest`'s
own checks (the same one-line messages). :func:`split_node_params` sorts a node run's
``-p`` overrides, :func:`node_run_argv` is the command of one such run in its own process.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping, Sequence

from rob1a_bringup.controllers.node_spec import NodeCommand, NodeSpec
from rob1a_bringup.run.request import check_max_time, check_mode, check_rtf, check_seed

__all__ = ["NodeRunRequest", "node_run_argv", "split_node_params"]


@dataclass(frozen=True)
class NodeRunRequest:
    """One ``rob1a run`` with a learner's node (``node`` or ``command``, not both)."""

    scene: str
    node: NodeSpec | None = None
    command: NodeCommand | None = None
    robot: str | None = None
    seed: int = 0
    mode: str = "fast"
    rtf: float = 1.0
    max_time: float = 600.0
    node_params: Mapping[str, Any] = field(default_factory=dict)           # -p node.NAME=VALUE
    overrides: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)  # -p sim.X / filters.X
    run: str | None = None
    out: Path | None = None
    quiet: bool = False
    verbose: bool = False
    attach: Any = None   # RunSettings.attach (the live view of --view)

    def __post_init__(self) -> None:
        # The same checks, and messages, as RunRequest's; frozen: set through object.__setattr__.
        object.__setattr__(self, "rtf", check_rtf(self.rtf))
        object.__setattr__(self, "max_time", check_max_time(self.max_time))
        check_seed(self.seed)
        check_mode(self.mode)

    @property
    def realtime(self) -> bool:
        """Asked to be paced by the wall clock (``mode == "realtime"``; a plain node makes any run so)."""
        return self.mode == "realtime"

    @property
    def label(self) -> str:
        """The node as the summary names it: its spec, or its command (the program's file name first)."""
        if self.node is not None:
            return self.node.label
        assert self.command is not None
        return " ".join(Path(w).name if i == 0 else w for i, w in enumerate(self.command.argv))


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


def split_node_params(texts: Sequence[str]) -> tuple[dict[str, Any], dict[str, dict[str, Any]]]:
    """``-p`` texts of a node run: ``node.NAME=VALUE`` for the learner's node, the others per
    node of the run (``sim.X``, ``filters.X``); ``control.X`` is refused (no control node)."""
    from rob1a_bringup.run.pipeline import LabRunError
    from rob1a_bringup.run.description import parse_override

    node_params: dict[str, Any] = {}
    overrides: dict[str, dict[str, Any]] = {}
    for text in texts:
        try:
            name, param, value = parse_override(text)
        except ValueError as exc:
            raise LabRunError(str(exc)) from None
        if name == "control":
            raise LabRunError(f"-p {text}: with --node your node is the controller: its parameters are "
                              "-p node.NAME=VALUE")
        (node_params if name == "node" else overrides.setdefault(name, {}))[param] = value
    return node_params, overrides
