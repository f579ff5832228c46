"""LiveFeed: one ViewState shared by the ROS bridge (writer) and the web server (readers).

Pure (no rclpy, no aiohttp): a lock around a :class:`ViewState`. Rare messages (marks,
events, state, scene, map) are folded as they come. The frequent ones (clock, poses,
sonars: a few per tick, hundreds a second in a fast run) wait as raw bytes in an inbox
per topic, appended by the subscription itself (no Python code per message); a drain,
before each frame and a few times a second from the bridge, decodes every waiting true
pose (the trajectory keeps them all) and only the latest of the others. Each browser tab
reads a frame about 30 times a second, whatever the message rate.
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass
from typing import Any, Callable

from rob1a_bringup.view.view_state import ClientCursor, ViewState

__all__ = ["LiveFeed", "LiveSession"]


@dataclass
class _Inbox:
    topic: str
    decode: Callable[[bytes], Any]
    keep_all: bool
    items: list[bytes]


class LiveFeed:
    """The live stack's view state, safe to fold into from one thread and read from another."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._state = ViewState()
        self._inboxes: list[_Inbox] = []

    def inbox(self, topic: str, decode: Callable[[bytes], Any], *, keep_all: bool = False) -> list[bytes]:
        """A list for the raw messages of ``topic`` (append to it from any thread); at each
        drain they are decoded with ``decode`` and folded: all of them with ``keep_all``,
        else only the latest."""
        items: list[bytes] = []
        with self._lock:
            self._inboxes.append(_Inbox(topic, decode, keep_all, items))
        return items

    def drain(self) -> None:
        """Fold what waits in the inboxes."""
        with self._lock:
            self._drain()

    def _drain(self) -> None:
        wall = time.monotonic()
        state = self._state
        for box in self._inboxes:
            items = box.items
            if not items:
                continue
            waiting = items[:]          # appends that come meanwhile stay for the next drain
            del items[:len(waiting)]
            for data in (waiting if box.keep_all else reversed(waiting)):
                try:
                    message = box.decode(data)
                except Exception:  # bytes that are no such message: skipped, as fold does
                    continue
                state.fold(box.topic, message, wall)
                if not box.keep_all:
                    break   # the latest readable one is all the view shows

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
            self._drain()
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
