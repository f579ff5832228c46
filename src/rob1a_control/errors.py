"""Error types of the control package: every message names the file, the place and the value."""

from __future__ import annotations

from rob1a_interfaces.config import ConfigError
from rob1a_interfaces.errors import Rob1aError

__all__ = ["ControlError", "ScenarioError"]


class ControlError(Rob1aError):
    """Base class of the control package's errors for the user."""


class ScenarioError(ConfigError, ControlError):
    """A scenario file whose content does not follow the scenario format.

    ``where`` is the place in the file, e.g. ``"tasks[2].turn.by_deg"``.
    """

    def __init__(self, source: str | object, where: str, message: str) -> None:
        super().__init__(str(source), where, message)

    @property
    def source(self) -> str:
        """The scenario file."""
        return self.file

    @property
    def where(self) -> str:
        """The place in the file."""
        return self.key
