"""What one ``rob1a grade`` batch is asked to do, as a typed value checked in one place.

``rob1a grade`` builds a :class:`GradeRequest` from its command line
(:func:`rob1a_bringup.cli.grade.grade_request_from_args`); constructing one checks every
value that needs no file (the challenge, the seed ranges, the time limits, the number of
runs at a time, one kind of submission at most), so a bad request is one line naming the
option and the value. What needs files (tracks, scenario, run description, the submissions'
folder) is checked by :func:`rob1a_bringup.grade.grading.plan_grading`, before any run.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from rob1a_bringup.grade.errors import GradeError
from rob1a_bringup.run.seeds import parse_seed_range
from rob1a_interfaces.errors import Rob1aError

__all__ = ["CHALLENGES", "DEFAULT_MAX_TIME", "GradeRequest"]

CHALLENGES = ("qualify1", "qualify2", "lite", "advanced", "maze")
"""The challenges a batch grades; ``maze`` is report 002's P3-DX mazes (:mod:`rob1a_bringup.grade.maze`)."""
DEFAULT_MAX_TIME = 600.0
"""Sim seconds a run has when the request gives no ``max_time`` (``rob1a run``'s default)."""


@dataclass(frozen=True)
class GradeRequest:
    """One batch: what is graded (the challenge's reference scenario, ``scenario``, or a
    folder of students' ``programs`` or ``nodes``), on which tracks (shipped ``tracks`` x
    ``seeds``, plus tracks generated from the ``generate`` seeds), how (the ``run``
    description, ``max_time`` sim seconds per run, ``timeout`` wall seconds before a run is
    hung, ``jobs`` runs at a time) and where (``out``; ``resume`` keeps an earlier batch's
    finished runs there; on the Dask cluster at ``scheduler``, else a local one; ``plots``
    draws each run's plot, ``keep_runs`` brings each run's bag and plot back from its worker,
    ``markers`` has the sim publish its marker topics for ROS viewers, off by default: no
    grade reads them). Texts are kept as given: the tables' header and the messages
    quote them. Empty texts and None mean the defaults."""

    challenge: str
    tracks: tuple[str, ...] = ()
    seeds: str = "0"
    generate: str = ""
    scenario: str = ""
    programs: str = ""
    nodes: str = ""
    entry: str = ""
    run: str = ""
    max_time: float | None = None
    jobs: int | None = None
    timeout: float = 300.0
    out: Path = Path("grades")
    resume: bool = False
    scheduler: str = ""
    plots: bool = False
    keep_runs: bool = False
    markers: bool = False

    def __post_init__(self) -> None:
        # Frozen: the normalised values are set through object.__setattr__, here only.
        object.__setattr__(self, "tracks", tuple(self.tracks))
        object.__setattr__(self, "out", Path(self.out))
        if self.challenge not in CHALLENGES:
            raise GradeError(f"--challenge must be one of {', '.join(CHALLENGES)}, got {self.challenge!r}")
        if self.jobs is not None and (isinstance(self.jobs, bool) or not isinstance(self.jobs, int) or self.jobs < 1):
            raise GradeError(f"--jobs must be >= 1, got {self.jobs}")
        if self.jobs is not None and self.scheduler:
            raise GradeError("--jobs and --scheduler: give one (a running cluster runs as many at a time as it "
                             "has workers)")
        if self.programs and self.nodes:
            raise GradeError("--programs and --nodes: give one kind of submission")
        if self.kind and self.scenario:
            raise GradeError(f"--scenario and {self.kind}: give one (the submissions stand in for the scenario)")
        self.seed_list()
        if not self.tracks and not self.generated_seeds():
            raise GradeError("nothing to grade: give --tracks and/or --generate")
        if not (math.isfinite(self.timeout) and self.timeout > 0):
            raise GradeError(f"--timeout must be a positive number of wall seconds, got {self.timeout}")
        if self.max_time is not None and not (math.isfinite(self.max_time) and self.max_time > 0):
            raise GradeError(f"--max-time must be a positive number of sim seconds, got {self.max_time}")

    @property
    def kind(self) -> str:
        """The option of the submissions graded: ``--programs``, ``--nodes``, "" for a scenario."""
        return "--programs" if self.programs else "--nodes" if self.nodes else ""

    @property
    def entry_name(self) -> str:
        """The main file of each submission: ``entry``, else ``<challenge>.py`` for a program
        and "" for a node (each folder's one Node class)."""
        return self.entry or ("" if self.nodes else f"{self.challenge}.py")

    @property
    def scenario_name(self) -> str:
        """The scenario of a reference batch: ``scenario``, else the challenge's own."""
        return self.scenario or {"maze": "maze_explorer"}.get(self.challenge, self.challenge)

    @property
    def run_time_limit(self) -> float:
        """Each run's limit in sim seconds."""
        return self.max_time or DEFAULT_MAX_TIME

    def seed_list(self) -> list[int]:
        """The sim seeds of the shipped tracks."""
        return _seeds(self.seeds, "--seeds")

    def generated_seeds(self) -> list[int]:
        """The seeds of the tracks to generate (none without ``generate``)."""
        return _seeds(self.generate, "--generate seeds") if self.generate else []


def _seeds(text: str, option: str) -> list[int]:
    try:
        return parse_seed_range(text, option)
    except Rob1aError as exc:
        raise GradeError(str(exc)) from None
