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

LAYERS = ("fast_writer", "local_delivery")
"""fast_writer: the MCAP writer's batched message path (``rob1a_recording.fast_mcap``).

Measured this session (issue 11): 60 us a tick for 15 messages against 250 us with the
stock writer's public ``add_message``, about 40 % of a whole-stack tick; the three other
layers of that time (``/clock`` as bytes through rclpy's private TimeSource members,
``wheel_ticks`` read from learnt byte layouts, Chipmunk's step called through pymunk's
private cffi module) each measured 2-4 % of a tick and were removed for the public APIs."""

DISABLED: set[str] = {name.strip() for name in os.environ.get("ROB1A_WITHOUT", "").split(",") if name.strip()}


def enabled(layer: str) -> bool:
    """True unless ``layer`` is switched off."""
    return layer not in DISABLED
