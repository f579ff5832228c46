"""What travels between the grader and its workers: a job and what comes back from it.

A :class:`RunJob` carries everything one run needs, so no worker needs the grader's files
(no shared filesystem): the track (a generated track by its challenge and seed, which the
worker generates again; a shipped or given scene by its file's text), the run's settings,
and the student's submission folder packed as bytes (:func:`pack_folder`; a folder of
more than :data:`SUBMISSION_CAP` bytes is refused before the batch starts). A :class:`JobResult` brings back the run's small files
(``summary.json``, ``run.log``, ``trajectory.csv``, the program's or node's log), packed
the same way, where it ran and, with ``keep_runs``, the bag and the plot. Both are plain
picklable values: Dask moves them.
"""

from __future__ import annotations

import io
import tarfile
from dataclasses import dataclass, field
from pathlib import Path

__all__ = ["SUBMISSION_CAP", "JobResult", "RunJob", "folder_size", "pack_folder", "unpack_folder"]

SUBMISSION_CAP = 8 * 1024 * 1024
"""Bytes a submission folder may hold (its files, ``__pycache__`` left out): a lab program
is kilobytes; a folder of megabytes is a mistake (a data set, a virtual environment) that
would be copied to a worker for every run."""
_SKIP = ("__pycache__", ".git")


@dataclass(frozen=True)
class RunJob:
    """One run to make on a worker. ``index`` is its place in the batch (rows come back by
    it, so a retried job still gives one row); ``track`` / ``seed`` its table label and
    seed; ``challenge`` and ``generated`` make the scene again from the seed, else
    ``scene_text`` is the scene file (``scene_name`` its file name). ``kind`` is
    ``scenario`` (``scenario`` names it), ``program`` or ``node`` (``files`` the packed
    submission, ``entry`` its main file). ``timeout`` wall seconds before the run is hung;
    ``plots`` draws plot.png; ``keep_runs`` brings the bag and plot back; ``markers``: the
    sim publishes its marker topics; ``batch`` names the
    batch's folder on the worker; ``identity`` the grader's rob1a (the worker refuses
    another)."""

    index: int
    student: str
    track: str
    seed: int
    challenge: str
    generated: bool
    scene_name: str
    scene_text: str
    kind: str
    scenario: str
    entry: str
    files: bytes
    run: str
    max_time: float
    timeout: float
    plots: bool
    keep_runs: bool
    markers: bool
    batch: str
    identity: str

    @property
    def folder_name(self) -> str:
        """The run's folder name: ``<track>-seed<N>``."""
        return f"{self.track}-seed{self.seed}"


@dataclass(frozen=True)
class JobResult:
    """What one run gave: its ``files`` (the run folder's small files, packed), the summary
    (None: the run left none, ``problem`` says why), where it ran (``host``, the worker's
    ``worker`` address, the run folder ``where`` on that host), its wall seconds and, with
    ``keep_runs``, ``kept`` (the bag and plot, packed)."""

    index: int
    summary: dict | None
    files: bytes
    host: str
    worker: str
    where: str
    wall_time: float
    problem: str = ""
    kept: bytes = b""
    extra: dict = field(default_factory=dict)


def folder_size(folder: Path) -> int:
    """Bytes of the files ``pack_folder`` would pack."""
    return sum(p.stat().st_size for p in _members(folder) if p.is_file() and not p.is_symlink())


def pack_folder(folder: Path, *, names: tuple[str, ...] = ()) -> bytes:
    """``folder``'s files (only the entries ``names`` when given; ``__pycache__`` left out)
    as a gzipped tar."""
    paths = _members(folder) if not names else [
        p for n in names if (folder / n).exists()
        for p in [folder / n, *(_members(folder / n) if (folder / n).is_dir() else [])]]
    buffer = io.BytesIO()
    with tarfile.open(fileobj=buffer, mode="w:gz", compresslevel=6) as tar:
        for path in paths:
            tar.add(path, arcname=str(path.relative_to(folder)), recursive=False)
    return buffer.getvalue()


def unpack_folder(data: bytes, folder: Path) -> None:
    """Unpack what :func:`pack_folder` packed into ``folder`` (made fresh by the caller);
    nothing in it may land outside ``folder`` (tarfile's ``data`` filter)."""
    folder.mkdir(parents=True, exist_ok=True)
    if not data:
        return
    with tarfile.open(fileobj=io.BytesIO(data), mode="r:gz") as tar:
        tar.extractall(folder, filter="data")


def _members(folder: Path) -> list[Path]:
    out: list[Path] = []
    for path in sorted(folder.iterdir()):
        if path.name in _SKIP:
            continue
        out.append(path)
        if path.is_dir() and not path.is_symlink():
            out.extend(_members(path))
    return out
