"""Error types of the control package: every message names the file, the place and the value."""

from __future__ import annotations

__all__ = ["ControlError", "RobotDataError", "ScenarioError"]


class ControlError(ValueError):
    """Base class for configuration errors of the control package."""


class RobotDataError(ControlError):
    """A robot description (``config/robots/*.yaml``) that is missing, unreadable or invalid."""

    def __init__(self, source: str, key: str, message: str) -> None:
        self.source = source
        self.key = key
        super().__init__(f"{source}: {key}: {message}" if key else f"{source}: {message}")


class ScenarioError(ControlError):
    """A scenario file whose content does not follow the scenario format.

    ``where`` is the place in the file, e.g. ``"tasks[2].turn.by_deg"``.
    """

    def __init__(self, source: str, where: str, message: str) -> None:
        self.source = source
        self.where = where
        super().__init__(f"{source}: {where}: {message}" if where else f"{source}: {message}")
