"""``rob1a vrep-files DIR``: copy the legacy remote API modules next to a program."""

from __future__ import annotations

import shutil
from pathlib import Path

from rob1a_interfaces.errors import Rob1aError
from rob1a_vrep.launch import legacy_folder

__all__ = ["LEGACY_FILES", "copy_legacy_files"]

LEGACY_FILES = ("vrep.py", "vrepConst.py", "sim.py", "simConst.py")


def copy_legacy_files(folder: str | Path) -> list[Path]:
    """Copy ``vrep.py``, ``vrepConst.py``, ``sim.py``, ``simConst.py`` into ``folder``
    (created if missing); returns the files written."""
    target = Path(folder)
    if target.exists() and not target.is_dir():
        raise Rob1aError(f"{str(target)!r} is not a folder")
    target.mkdir(parents=True, exist_ok=True)
    source = legacy_folder()
    written = []
    for name in LEGACY_FILES:
        shutil.copyfile(source / name, target / name)
        written.append(target / name)
    return written
