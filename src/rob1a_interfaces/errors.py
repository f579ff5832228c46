"""The one base class of every error meant for the user.

A :class:`Rob1aError` says what the user gave that rob1a cannot use (a bad parameter, a
scene file with a typo, an unknown track) in one line that names the file, the field and
the value. The entry points print it and exit 2. Anything else is a bug and keeps its
traceback.
"""

from __future__ import annotations

__all__ = ["Rob1aError"]


class Rob1aError(ValueError):
    """Something the user can fix; its message is one line meant for them.

    It is a ``ValueError`` because every case is a value that was given and refused."""
