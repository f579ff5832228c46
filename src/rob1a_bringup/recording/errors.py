"""Error types of the recording package: each message names what is wrong and where."""

from __future__ import annotations

__all__ = ["BagError", "RecordingError"]


class RecordingError(ValueError):
    """Something the user can fix: a bad option, an output folder already holding a bag..."""


class BagError(RecordingError):
    """A bag that cannot be opened or read: missing path, not a bag, not MCAP, unreadable."""
