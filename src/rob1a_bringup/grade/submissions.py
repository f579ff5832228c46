"""What is graded: a :class:`Submission`, and the folders of students' submissions.

A submission says how a run of it is made (the ``rob1a run`` options, a private copy of a
program's folder) and which results keep their marks. The reference scenario
(:class:`ScenarioSubmission`), a student's program (:class:`ProgramSubmission`) and a
student's rclpy node (:class:`NodeSubmission`) are the kinds today; another is one more
small class. :func:`find_submissions` reads a folder of them, one sub-folder per student.
"""

from __future__ import annotations

import shutil
from dataclasses import dataclass
from pathlib import Path
from typing import ClassVar, Protocol

from rob1a_bringup.grade.errors import GradeError
from rob1a_interfaces.errors import Rob1aError

__all__ = ["NodeSubmission", "ProgramSubmission", "ScenarioSubmission", "Submission", "find_submissions"]


class Submission(Protocol):
    """One thing to grade: the reference scenario, or one student's program."""

    @property
    def student(self) -> str:
        """The student's name (their folder), "" for the reference scenario."""
        ...

    def missing(self) -> str:
        """Why it cannot be run at all ("no lite.py"), "" when it can."""
        ...

    def run_options(self, private: Path) -> list[str]:
        """The ``rob1a run`` options of one run; ``private`` is this run's own folder for a
        copy of the submission (made here, fresh)."""
        ...

    def counts(self, result: str) -> bool:
        """True when a run with this result keeps its marks (else it is marked 0)."""
        ...


@dataclass(frozen=True)
class ScenarioSubmission:
    """A scenario of the control node (the challenge's reference): every result keeps its marks."""

    scenario: str
    student: str = ""

    def missing(self) -> str:
        return ""

    def run_options(self, private: Path) -> list[str]:
        return ["--scenario", self.scenario]

    def counts(self, result: str) -> bool:
        return True


@dataclass(frozen=True)
class ProgramSubmission:
    """A student's folder: the ``entry`` program and their own modules (control.py, filt.py).

    Each run gets a private copy of the folder (the program cannot change the original or
    another run's files through it), run with ``rob1a run`` :attr:`RUN_OPTION` (a student's
    node is the same with ``--node``: a subclass that changes it). Only a program that
    ``finished`` (exit code 0) keeps its marks: crashed, stalled, stopped at the time limit
    or hung is 0. On a scene made for a P3-DX lab (the scene's ``lab:``) the run's result is
    the lab's verdict on a program that finished or reached the time limit
    (rob1a_bringup.run.lab_rules): ``succeeded`` and ``failed`` keep their marks too."""

    student: str
    folder: Path
    entry: str
    RUN_OPTION: ClassVar[str] = "--program"

    def missing(self) -> str:
        return "" if (self.folder / self.entry).is_file() else f"no {self.entry}"

    def run_options(self, private: Path) -> list[str]:
        if private.exists():
            shutil.rmtree(private)
        private.parent.mkdir(parents=True, exist_ok=True)
        shutil.copytree(self.folder, private, symlinks=True, ignore=shutil.ignore_patterns("__pycache__"))
        return [self.RUN_OPTION, str(private / self.entry)]

    def counts(self, result: str) -> bool:
        return result in ("finished", "succeeded", "failed")


@dataclass(frozen=True)
class NodeSubmission(ProgramSubmission):
    """A student's folder holding their rclpy controller node (docs/own_controller.md), run
    with ``rob1a run --node`` from a private copy. ``entry`` names it (``file.py`` or
    ``file.py:Class``); empty: the one ``Node`` class in the folder's ``.py`` files, found
    without running them. A node may end the run with its result, by ending, or at the
    time limit (a node without ``control/result``), and is marked there; a crash, a node that
    cannot be built or a hung run is 0."""

    RUN_OPTION: ClassVar[str] = "--node"

    def missing(self) -> str:
        from rob1a_bringup.controllers.node_spec import find_node_entry

        try:
            find_node_entry(self.folder, self.entry or None)
        except Rob1aError as exc:
            return str(exc).replace(str(self.folder), self.student)
        return "" if self.entry == "" or (self.folder / self.entry.partition(":")[0]).is_file() \
            else f"no {self.entry.partition(':')[0]}"

    def run_options(self, private: Path) -> list[str]:
        from rob1a_bringup.controllers.node_spec import find_node_entry

        super().run_options(private)  # the private copy
        return find_node_entry(private, self.entry or None).cli_args()

    def counts(self, result: str) -> bool:
        return result in ("succeeded", "failed", "finished", "time limit")


def find_submissions(folder_text: str, entry: str, *, option: str = "--programs",
                     kind: type[ProgramSubmission] = ProgramSubmission) -> list[ProgramSubmission]:
    """One ``kind`` of submission per sub-folder of ``folder_text`` (the ``option``'s
    value), by name; a bad folder or ``entry`` (no .py file name, in no submission at all)
    is refused."""
    nodes = kind is NodeSubmission
    _check_entry(entry, nodes=nodes)
    folder = Path(folder_text).expanduser()
    if not folder.is_dir():
        raise GradeError(f"{option} {folder_text}: no such folder" if not folder.exists() else
                         f"{option} {folder_text}: not a folder (expected one sub-folder per student)")
    subs = [kind(p.name, p.resolve(), entry) for p in sorted(folder.iterdir())
            if p.is_dir() and not p.name.startswith((".", "__"))]
    file = entry.partition(":")[0] if nodes else entry
    if not subs and entry and (folder / file).is_file():
        raise GradeError(f"{option} {folder_text}: this is one submission (it holds {entry}): give the folder "
                         f"that holds one sub-folder per student")
    if not subs:
        raise GradeError(f"{option} {folder_text}: no submissions in it (expected one sub-folder per student, "
                         f"each with its {entry})")
    if all(s.missing() for s in subs) and nodes:
        raise GradeError(f"{option} {folder_text}: none of the {len(subs)} submissions can be graded "
                         f"({subs[0].student}: {subs[0].missing()})")
    if all(s.missing() for s in subs):
        found = sorted({p.name for s in subs for p in s.folder.glob("*.py")})
        raise GradeError(f"--entry {entry}: none of the {len(subs)} submissions in {folder_text} has it "
                         f"(their .py files: {', '.join(found) or 'none'}); give --entry NAME")
    return subs


def _check_entry(entry: str, *, nodes: bool) -> None:
    """A program's ``entry`` is a file name ending in .py; a node's may add ``:Class``, or be
    empty (each submission's one Node class)."""
    if nodes and not entry:
        return
    file = entry.partition(":")[0] if nodes else entry
    if Path(file).name != file or not file.endswith(".py") or file == ".py":
        raise GradeError(f"--entry {entry!r}: expected the main program's file name, e.g. lite.py"
                         + (" (or file.py:ClassName for a node)" if nodes else ""))
