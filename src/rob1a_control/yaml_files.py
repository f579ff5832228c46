"""Reading one YAML file of the control package (a robot or a scenario) with a located error."""

from __future__ import annotations

from pathlib import Path
from typing import Any, Callable

import yaml

__all__ = ["read_yaml_file"]


def read_yaml_file(path: str | Path, what: str, error: Callable[[str, str, str], Exception]) -> Any:
    """The parsed content of ``path``; an unreadable file or bad YAML raises
    ``error(source, "", message)`` naming the file and the ``what`` ("robot file"...)."""
    source = str(path)
    try:
        text = Path(path).read_text(encoding="utf-8")
    except OSError as exc:
        raise error(source, "", f"cannot read {what} ({exc.strerror or exc})") from None
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise error(source, "", f"not valid YAML ({exc})") from None
