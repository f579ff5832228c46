"""What one run is asked to do, as a typed value checked in one place.

``rob1a run`` builds a :class:`RunRequest` from its command line
(:func:`rob1a_bringup.cli.run.run_request_from_args`), the Python API
(:func:`rob1a_bringup.api.run`) from its keyword arguments, the pytest plugin and the
grader's runs the same way; all hand it to :mod:`rob1a_bringup.run.pipeline`. The
controller is one value of a closed set of variants (:mod:`rob1a_bringup.controllers`),
each behind the :class:`~rob1a_bringup.run.controller.Controller` protocol. Constructing a
request checks every value that needs no file (the real-time factor, time limit, seed,
mode, the layout the controller allows), so a bad request is refused, in one line naming the
option and the value, before anything is loaded or started.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from rob1a_bringup.run.controller import Controller
from rob1a_bringup.run.seeds import MAX_SEED, check_seed
from rob1a_interfaces.errors import Rob1aError

__all__ = ["MAX_SEED", "MODES", "LabRunError", "RunRequest", "check_max_time", "check_mode", "check_rtf",
           "wall_limit"]

MODES = ("fast", "realtime")

_ONE_PROCESS = {
    "program": "--program runs in one process: drop --processes",
    "lua": "--lua runs in one process: drop --processes",
    "node": "--node runs your node in this process and --node-cmd in its own: drop --processes",
}


class LabRunError(Rob1aError):
    """Bad input to a run: unknown or malformed scene, robot, scenario or override."""


@dataclass(frozen=True)
class RunRequest:
    """One run: what to run (scene, robot, the controller) and how (seed, mode, layout, output).

    ``controller`` is a scenario, a program, a Lua script or a learner's node (a value of
    rob1a_bringup.controllers). ``params`` are ``node.param=value`` overrides as on the
    command line; ``run_description`` the run description (None: the controller's);
    ``out`` the run folder (None: ``runs/<scene>-<controller>-seed<N>-<time>``); ``markers``
    the sim's marker topics for ROS viewers (its ``markers`` parameter)."""

    scene: str
    controller: Controller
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
    verbose: bool = False
    markers: bool = True

    def __post_init__(self) -> None:
        # Frozen: the normalised values are set through object.__setattr__, here only.
        object.__setattr__(self, "rtf", check_rtf(self.rtf))
        object.__setattr__(self, "max_time", check_max_time(self.max_time))
        check_seed(self.seed)
        check_mode(self.mode)
        object.__setattr__(self, "params", tuple(self.params))
        if self.out is not None:
            object.__setattr__(self, "out", Path(self.out))
        if self.processes and not self.controller.in_processes:
            raise LabRunError(_ONE_PROCESS.get(self.controller.kind, "this controller runs in one process: "
                                               "drop --processes"))

    @property
    def realtime(self) -> bool:
        """Paced by the wall clock (``mode == "realtime"``)."""
        return self.mode == "realtime"

    @property
    def layout(self) -> str:
        """Where the nodes run, as the summary says: ``processes``, ``one process``, or the controller's own."""
        return self.controller.layout or ("processes" if self.processes else "one process")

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
