"""LiveFeed: one ViewState shared by the ROS bridge (writer) and the web server (readers).

Pure (no rclpy, no aiohttp): a lock around a :class:`ViewState`. The bridge folds every
message as it comes; each browser tab reads a frame about 30 times a second, whatever the
message rate: that is where the view coalesces.
"""

from __future__ import annotations

import threading
import time
from typing import Any

from rob1a_bringup.view.view_state import ClientCursor, ViewState

__all__ = ["LiveFeed", "LiveSession"]


class LiveFeed:
    """The live stack's view state, safe to fold into from one thread and read from another."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._state = ViewState()

    def fold(self, topic: str, msg: Any, wall: float) -> None:
        """Fold one message (see :meth:`ViewState.fold`)."""
        with self._lock:
            self._state.fold(topic, msg, wall)

    def sonar_names(self) -> list[str]:
        """The sonar names of the scene description, once one arrived."""
        with self._lock:
            scene = self._state.scene or {}
        robot = scene.get("robot") or {}
        return [str(s["name"]) for s in robot.get("sonars", []) if isinstance(s, dict) and "name" in s]

    def session(self) -> LiveSession:
        """A reader for one browser tab."""
        return LiveSession(self)

    def frame(self, cursor: ClientCursor) -> dict[str, Any]:
        """A frame for the tab whose cursor this is (see :meth:`ViewState.frame`)."""
        with self._lock:
            out = self._state.frame(cursor, time.monotonic())
        out["mode"] = "live"
        return out


class LiveSession:
    """One tab watching the live stack: frames only; it has no controls."""

    def __init__(self, feed: LiveFeed) -> None:
        self._feed = feed
        self._cursor = ClientCursor()

    def frame(self) -> dict[str, Any]:
        """The next frame for this tab."""
        return self._feed.frame(self._cursor)

    def command(self, command: dict[str, Any]) -> None:
        """Live views take no commands (play, pause and seek are for bags)."""
