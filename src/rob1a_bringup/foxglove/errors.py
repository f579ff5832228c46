"""The Foxglove room's error: one located line for the person at the terminal."""

from __future__ import annotations

from rob1a_interfaces.errors import Rob1aError

__all__ = ["FoxgloveError"]


class FoxgloveError(Rob1aError):
    """The Foxglove server cannot start (bad address, no free port) or a bag cannot be replayed."""
