"""The grading room's own error: a bad input to ``rob1a grade``, refused before any run."""

from __future__ import annotations

from rob1a_interfaces.errors import Rob1aError

__all__ = ["GradeError"]


class GradeError(Rob1aError):
    """Bad grader input (unknown challenge, track, scenario, run description, programs folder)."""
