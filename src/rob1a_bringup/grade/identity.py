"""Which rob1a a process runs: the grader and every worker must run the same one.

Two checkouts of rob1a both say version 0.1.0 while their simulators may differ, and a
batch whose runs came from two different simulators is not one batch. So the identity is
the installed distribution's version plus a digest of the source files of rob1a's
packages as this process would import them (found through ``importlib``'s specs, not
imported; computed once per process, a few milliseconds).
"""

from __future__ import annotations

import hashlib
import importlib.util
from functools import lru_cache
from importlib import metadata
from pathlib import Path

__all__ = ["PACKAGES", "rob1a_identity", "rob1a_where"]

PACKAGES = ("rob1a", "rob1a_bringup", "rob1a_config", "rob1a_control", "rob1a_filters", "rob1a_interfaces",
            "rob1a_mapping", "rob1a_recording", "rob1a_sim", "rob1a_vrep")
"""rob1a's import packages: their files make the identity."""


@lru_cache(maxsize=1)
def rob1a_identity() -> str:
    """``rob1a <version> <digest of the sources>``, e.g. ``rob1a 0.1.0 3f2a9c1d0b7e``."""
    try:
        version = metadata.version("rob1a")
    except metadata.PackageNotFoundError:
        version = "(not installed)"
    digest = hashlib.sha256()
    for package in PACKAGES:
        root = _package_root(package)
        if root is None:
            digest.update(f"{package}: missing\n".encode())
            continue
        for path in sorted(p for p in root.rglob("*") if p.suffix in (".py", ".yaml", ".lua")):
            if "__pycache__" in path.parts:
                continue
            digest.update(f"{package}/{path.relative_to(root)}\n".encode())
            digest.update(path.read_bytes())
    return f"rob1a {version} {digest.hexdigest()[:12]}"


def rob1a_where() -> str:
    """The folder this process imports rob1a_bringup from (for messages)."""
    root = _package_root("rob1a_bringup")
    return str(root.parent) if root is not None else "(no rob1a_bringup)"


def _package_root(package: str) -> Path | None:
    spec = importlib.util.find_spec(package)
    if spec is None or not spec.submodule_search_locations:
        return None
    return Path(next(iter(spec.submodule_search_locations)))
