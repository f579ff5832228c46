"""The error of the topic, node and param tools: what the user asked for that cannot be done."""

from __future__ import annotations

from rob1a_interfaces.errors import Rob1aError

__all__ = ["ToolError"]


class ToolError(Rob1aError):
    """A topic, node, parameter or option the tools cannot use; one line for the user."""
