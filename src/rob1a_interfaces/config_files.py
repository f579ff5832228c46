"""Where configuration lives and how a name or a path becomes a file.

Robots, scenes and scenarios are YAML files under ``config/<kind>/``. A command-line or
parameter value may be a path (``./my_track.yaml``) or a bare name (``basic``), which is
looked up in ``$ROB1A_CONFIG/<kind>/`` and then in the repository's ``config/<kind>/``.
"""

from __future__ import annotations

import os
from pathlib import Path

__all__ = ["CONFIG_ROOT", "ConfigNotFound", "config_roots", "resolve_config"]

CONFIG_ROOT = Path(__file__).resolve().parents[2] / "config"
"""The repository's config/ folder (the package is installed editable from the repo)."""


class ConfigNotFound(FileNotFoundError):
    """A robot, scene or scenario name or path that names no file."""


def config_roots() -> list[Path]:
    """Folders searched for bare names, in order."""
    roots = []
    if os.environ.get("ROB1A_CONFIG"):
        roots.append(Path(os.environ["ROB1A_CONFIG"]))
    roots.append(CONFIG_ROOT)
    return roots


def resolve_config(kind: str, name_or_path: str | os.PathLike[str]) -> Path:
    """Return the file for a ``kind`` ("robots", "scenes", "scenarios") name or path."""
    text = str(name_or_path)
    if not text:
        raise ConfigNotFound(f"empty {kind[:-1]} name")
    candidate = Path(text).expanduser()
    looks_like_path = candidate.suffix in (".yaml", ".yml") or os.sep in text
    if looks_like_path:
        if candidate.is_file():
            return candidate
        raise ConfigNotFound(f"{kind[:-1]} file not found: {text}")
    tried = []
    for root in config_roots():
        for suffix in (".yaml", ".yml"):
            path = root / kind / f"{text}{suffix}"
            if path.is_file():
                return path
        tried.append(str(root / kind))
    known = sorted({p.stem for root in config_roots() if (root / kind).is_dir() for p in (root / kind).glob("*.y*ml")})
    raise ConfigNotFound(
        f"unknown {kind[:-1]} {text!r} (looked in {', '.join(tried)}; known: {', '.join(known) or 'none'})"
    )
