"""rob1a's shipped configuration, as package data: robots, scenes (lab tracks), scenarios,
run descriptions and example parameter files, one folder each.

Nothing here is code. :func:`rob1a_interfaces.config.resolve_config` finds a bare name
(``basic``, ``lite``) in the user's folders first and then here; :func:`shipped` gives the
folder of one kind, e.g. ``shipped("scenes")``.
"""

from __future__ import annotations

from importlib.resources import files
from importlib.resources.abc import Traversable

__all__ = ["KINDS", "shipped"]

KINDS = ("robots", "scenes", "scenarios", "runs", "params")
"""The kinds of configuration, each a folder of YAML files."""


def shipped(kind: str) -> Traversable:
    """The folder of the shipped files of ``kind`` (one of :data:`KINDS`)."""
    if kind not in KINDS:
        raise ValueError(f"unknown configuration kind {kind!r} (known: {', '.join(KINDS)})")
    return files(__name__) / kind
