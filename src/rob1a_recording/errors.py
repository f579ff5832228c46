"""Error types of the recording package: each message names what is wrong and where."""

from __future__ import annotations
from rob1a_interfaces.errors import Rob1aError

__all__ = ["BagError", "RecordingError"]


class RecordingError(Rob1aError):
    """Something the user can fix: a bad option, an output folder already holding a bag..."""


class BagError(RecordingError):
    """A bag that cannot be opened or read: missing path, not a bag, not MCAP, unreadable."""
