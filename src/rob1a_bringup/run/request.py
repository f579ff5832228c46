"""What one run is asked to do, as a typed value checked in one place.

``rob1a run`` builds a :class:`RunRequest` from its command line
(:func:`rob1a_bringup.cli.run_request_from_args`), the Python API
(:func:`rob1a_bringup.api.run`) from its keyword arguments; both hand it to the same parts
of :mod:`rob1a_bringup.run.pipeline`. Constructing one checks every value that needs no file
(the real-time factor, time limit, seed, mode, the layout of a program run) and resolves
the program's path, so a bad request is refused, in one line naming the option and the
value, before anything is loaded or started. A run with a learner's node
(:class:`rob1a_bringup.controllers.node_request.NodeRunRequest`) checks its real-time factor, time
limit and seed with the same functions (:func:`check_rtf`, :func:`check_max_time`,
:func:`check_seed`), and both take their wall-clock limit from :func:`wall_limit`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from rob1a_bringup.run.seeds import MAX_SEED, check_seed
from rob1a_interfaces.errors import Rob1aError

__all__ = ["DEFAULT_SCENARIO", "MAX_SEED", "MODES", "LabRunError", "RunRequest", "check_max_time", "check_mode", "check_rtf",
           "check_seed", "wall_limit"]

MODES = ("fast", "realtime")
DEFAULT_SCENARIO = "square"
"""The scenario of a run that names no controller (no scenario, no program)."""


class LabRunError(Rob1aError):
    """Bad input to a run: unknown or malformed scene, robot, scenario or override."""


@dataclass(frozen=True)
class RunRequest:
    """One run: what to run (scene, robot, the controller) and how (seed, mode, layout, output).

    The controller is a ``scenario`` (a task list for rob1a's control node) or a ``program``
    (a student's program, docs/programs.md; ``lua``, a CoppeliaSim child script, is run as
    the program); with neither, the scenario ``square``. A
    controller node of the user's own (``rob1a run --node module:Class``) has its own
    request, :class:`rob1a_bringup.controllers.node_request.NodeRunRequest`. ``params`` are
    ``node.param=value`` overrides as on the command line; ``out`` the run folder (None:
    ``runs/<scene>-<scenario>-seed<N>-<time>``)."""

    scene: str = "basic"
    scenario: str | None = None
    program: Path | None = None
    lua: Path | None = None
    robot: str | None = None
    seed: int = 0
    mode: str = "fast"
    rtf: float = 1.0
    max_time: float = 600.0
    processes: bool = False
    run_description: str | None = None
    params: tuple[str, ...] = ()
    out: Path | None = None
    record: bool = True
    quiet: bool = False
    verbose: bool = False
    view: bool = False
    view_host: str = "127.0.0.1"
    view_port: int = 8765

    def __post_init__(self) -> None:
        # Frozen: the normalised values are set through object.__setattr__, here only.
        rtf, max_time = check_rtf(self.rtf), check_max_time(self.max_time)
        check_seed(self.seed)
        check_mode(self.mode)
        object.__setattr__(self, "rtf", rtf)
        object.__setattr__(self, "max_time", max_time)
        object.__setattr__(self, "params", tuple(self.params))
        if self.out is not None:
            object.__setattr__(self, "out", Path(self.out))
        if self.lua is not None:
            # A CoppeliaSim child script runs where a program would (rob1a_bringup.controllers.lua).
            from rob1a_bringup.controllers.lua import check_lua

            if self.program is not None:
                raise LabRunError("--program and --lua both name the controller: give one of them")
            given = self.lua if isinstance(self.lua, str) else str(self.lua)
            object.__setattr__(self, "lua", check_lua(given))
            object.__setattr__(self, "program", self.lua)
            if self.processes:
                raise LabRunError("--lua runs in one process: drop --processes")
        elif self.program is not None:
            from rob1a_bringup.controllers.program import check_program

            # The text as given (a command line's, which the message quotes), else the path.
            given = self.program if isinstance(self.program, str) else str(self.program)
            object.__setattr__(self, "program", check_program(given))
            if self.processes:
                raise LabRunError("--program runs in one process: drop --processes")
        elif self.scenario is None:
            object.__setattr__(self, "scenario", DEFAULT_SCENARIO)

    @property
    def realtime(self) -> bool:
        """Paced by the wall clock (``mode == "realtime"``)."""
        return self.mode == "realtime"

    @property
    def layout(self) -> str:
        """``processes`` or ``one process``, as the summary says."""
        return "processes" if self.processes else "one process"

    @property
    def max_wall(self) -> float:
        """Wall seconds before the run is abandoned: twice its sim time limit at its pace, plus a minute."""
        return wall_limit(self.max_time, self.rtf, realtime=self.realtime)


def check_mode(value: object) -> str:
    """``--mode``: one of :data:`MODES`; LabRunError otherwise."""
    if value not in MODES:
        raise LabRunError(f"--mode must be one of {', '.join(MODES)}, got {value!r}")
    return str(value)


def check_rtf(value: object) -> float:
    """``--rtf``, the real-time factor, as a float in (0, 1000]; LabRunError otherwise."""
    rtf = _number(value, "--rtf")
    if not math.isfinite(rtf) or rtf <= 0 or rtf > 1000:
        raise LabRunError(f"--rtf must be a number in (0, 1000], got {rtf}")
    return rtf


def check_max_time(value: object) -> float:
    """``--max-time``, the sim time limit (s), as a positive float; LabRunError otherwise."""
    max_time = _number(value, "--max-time")
    if not math.isfinite(max_time) or max_time <= 0:
        raise LabRunError(f"--max-time must be a positive number of sim seconds, got {max_time}")
    return max_time


def wall_limit(max_time: float, rtf: float, *, realtime: bool) -> float:
    """Wall seconds before a run is abandoned: twice its sim time limit at its pace
    (``rtf`` when ``realtime``, else as fast as it goes), plus a minute; at least a minute."""
    return max(60.0, max_time / (rtf if realtime else 1.0) * 2 + 60)


def _number(value: object, option: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise LabRunError(f"{option} must be a number, got {value!r}")
    return float(value)
