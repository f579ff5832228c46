"""Output folders of ``rob1a run`` and ``rob1a grade``: made once every input is checked,
refused in one line when the path is a file, not empty, or cannot be created."""

from __future__ import annotations

from pathlib import Path

from rob1a_interfaces.errors import Rob1aError

__all__ = ["OutputFolderError", "make_output_folder"]


class OutputFolderError(Rob1aError):
    """An output folder that cannot be used."""


def make_output_folder(path: Path, what: str, *, may_hold_files: bool = False) -> None:
    """Create ``path`` (and its parents); refuse a file, an unusable place, or (unless
    ``may_hold_files``) a folder that already holds something."""
    if path.exists() and not path.is_dir():
        raise OutputFolderError(f"{what} {path} is a file, not a folder: choose another with -o/--out")
    if path.is_dir() and not may_hold_files and any(path.iterdir()):
        raise OutputFolderError(f"{what} {path} exists and is not empty: choose another with -o/--out")
    try:
        path.mkdir(parents=True, exist_ok=True)
        probe = path / ".rob1a-write-check"
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as exc:
        raise OutputFolderError(f"{what} {path} cannot be created or written: "
                                f"{exc.strerror or exc}") from None
