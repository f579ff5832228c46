"""Switches for the stack's speed layers, so a benchmark can measure what each one buys.

A speed layer is code that does what a public API already does, only faster, and that is
kept only where ``bench/stack.py --ab`` measured it to buy at least 10 % of the whole
stack's real-time factor (the figures are written beside each layer). The environment
variable ``ROB1A_WITHOUT`` (comma-separated layer names) turns layers off for a process;
``bench/stack.py`` sets :data:`DISABLED` between its rounds.
"""

from __future__ import annotations

import os

__all__ = ["DISABLED", "LAYERS", "enabled"]

LAYERS = ("raw_clock", "learned_ticks", "pymunk_direct", "fast_writer")
"""raw_clock: /clock taken as bytes for use_sim_time; learned_ticks: wheel_ticks read from
the bytes; pymunk_direct: Chipmunk's step called directly; fast_writer: the MCAP writer's
batched message path."""

DISABLED: set[str] = {name.strip() for name in os.environ.get("ROB1A_WITHOUT", "").split(",") if name.strip()}


def enabled(layer: str) -> bool:
    """True unless ``layer`` is switched off."""
    return layer not in DISABLED
