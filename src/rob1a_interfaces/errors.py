"""The one base class of every error meant for the user.

A :class:`Rob1aError` says what the user gave that rob1a cannot use (a bad parameter, a
scene file with a typo, an unknown track) in one line that names the file, the field and
the value. The entry points print it and exit 2. Anything else is a bug and keeps its
traceback.
"""

from __future__ import annotations

__all__ = ["Rob1aError"]


class Rob1aError(Exception):
    """Something the user can fix; its message is one line meant for them.

    Not a ``ValueError``: catching it never swallows a ``ValueError`` raised by the user's
    own code (a controller, a program) or by a library, which stays a bug with its traceback."""
