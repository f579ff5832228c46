"""Replay of a recorded run in the view: a bag's messages on a timeline, one cursor per tab.

Pure (no rclpy, no aiohttp). The scene comes from the bag's ``sim/scene`` message when
it has one, else from the scene file named in its run metadata.
"""

from __future__ import annotations

import bisect
import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from rob1a_bringup.view.view_state import ClientCursor, ViewState, topic_key
from rob1a_interfaces.errors import Rob1aError

__all__ = ["ReplayError", "ReplaySession", "ReplayTimeline", "SPEEDS"]

SPEEDS = (0.25, 0.5, 1.0, 2.0, 4.0, 8.0, 16.0)
"""Playback speeds the page offers."""


class ReplayError(Rob1aError):
    """A bag that cannot be replayed (missing, not a bag, unreadable)."""


@dataclass(frozen=True)
class _Entry:
    time_ns: int
    topic: str
    message: Any


class ReplayTimeline:
    """A bag's messages that the view folds, in recorded (sim time) order."""

    def __init__(self, bag: str | Path) -> None:
        from rob1a_recording import BagError, read_bag_info, read_messages

        self.bag = Path(bag)
        probe = ViewState()
        try:
            info = read_bag_info(bag)
            wanted = [t.name for t in info.topics if probe.wants(t.name)]
            entries = [_Entry(m.log_time, topic_key(m.topic), m.message)
                       for m in read_messages(bag, wanted)] if wanted else []
        except BagError as exc:
            raise ReplayError(str(exc)) from None
        entries.sort(key=lambda e: e.time_ns)
        self.entries = entries
        self._times = [e.time_ns for e in entries]
        self.start_ns = entries[0].time_ns if entries else info.start_ns
        self.end_ns = entries[-1].time_ns if entries else info.end_ns
        self.run_metadata = dict(info.run_metadata)
        self.scene_problem = ""
        self.fallback_scene: dict[str, Any] | None = None
        if not any(e.topic == "sim/scene" for e in entries):
            self.fallback_scene = self._scene_from_metadata()

    def _scene_from_metadata(self) -> dict[str, Any] | None:
        from rob1a_interfaces.config import ConfigError
        from rob1a_sim import describe_scene, load_robot, load_scene

        scene_file = self.run_metadata.get("scene")
        if not scene_file:
            self.scene_problem = "the bag has no sim/scene message and no scene in its run metadata: no walls drawn"
            return None
        try:
            return describe_scene(load_scene(scene_file), load_robot(self.run_metadata.get("robot", "rob1a")))
        except ConfigError as exc:
            self.scene_problem = f"scene of the run metadata not loaded ({exc}): no walls drawn"
            return None

    @property
    def duration(self) -> float:
        """Seconds of sim time from the first to the last message."""
        return max(0, self.end_ns - self.start_ns) / 1e9

    def index_after(self, time_ns: int) -> int:
        """Index of the first message later than ``time_ns``."""
        return bisect.bisect_right(self._times, time_ns)

    def session(self) -> ReplaySession:
        """A player for one browser tab."""
        return ReplaySession(self)


class ReplaySession:
    """One tab's playback of a timeline: position, play/pause, speed; frames to draw."""

    def __init__(self, timeline: ReplayTimeline, *, clock: Any = time.monotonic) -> None:
        self._timeline = timeline
        self._clock = clock
        self._cursor = ClientCursor()
        self._state = self._fresh_state(0)
        self._next = 0
        self.position_ns = timeline.start_ns
        self.playing = True
        self.speed = 1.0
        self._last_wall = clock()

    def _fresh_state(self, epoch: int) -> ViewState:
        state = ViewState(epoch=epoch)
        if self._timeline.fallback_scene is not None:
            state.set_scene(self._timeline.fallback_scene)
        return state

    def command(self, command: dict[str, Any]) -> None:
        """``{"cmd": "play"}``, ``{"cmd": "pause"}``, ``{"cmd": "speed", "value": 4}``,
        ``{"cmd": "seek", "t": 12.5}`` (seconds from the bag's start); others are ignored."""
        self._advance()
        cmd = command.get("cmd")
        try:
            if cmd == "play":
                if self.position_ns >= self._timeline.end_ns:
                    self.seek(0.0)
                self.playing = True
            elif cmd == "pause":
                self.playing = False
            elif cmd == "speed":
                value = float(command.get("value", 1.0))
                if math.isfinite(value) and 0 < value <= 1000:
                    self.speed = value
            elif cmd == "seek":
                self.seek(float(command.get("t", 0.0)))
        except (TypeError, ValueError):
            return

    def seek(self, seconds: float) -> None:
        """Jump to ``seconds`` from the bag's start (going back replays from the start)."""
        if not math.isfinite(seconds):
            return
        t = self._timeline
        target = min(max(t.start_ns + round(seconds * 1e9), t.start_ns), t.end_ns)
        if target < self.position_ns:
            self._state = self._fresh_state(self._state.epoch + 1)
            self._next = 0
        self.position_ns = target
        self._fold_to(target)

    def _advance(self) -> None:
        now = self._clock()
        if self.playing:
            self.position_ns = min(self.position_ns + round((now - self._last_wall) * self.speed * 1e9),
                                   self._timeline.end_ns)
            self._fold_to(self.position_ns)
            if self.position_ns >= self._timeline.end_ns:
                self.playing = False
        self._last_wall = now

    def _fold_to(self, time_ns: int) -> None:
        entries = self._timeline.entries
        end = self._timeline.index_after(time_ns)
        state = self._state
        # Wall times of the fold follow the sim clock: replay has no wall pace of its own.
        for entry in entries[self._next:end]:
            state.fold(entry.topic, entry.message, entry.time_ns / 1e9)
        self._next = max(self._next, end)

    def frame(self) -> dict[str, Any]:
        """The next frame for this tab, with the player's position."""
        self._advance()
        t = self._timeline
        out = self._state.frame(self._cursor, t.end_ns / 1e9 + 10.0)
        out["mode"] = "replay"
        out["rtf"] = self.speed if self.playing else 0.0
        out["replay"] = {"position": round((self.position_ns - t.start_ns) / 1e9, 3),
                         "duration": round(t.duration, 3), "playing": self.playing, "speed": self.speed,
                         "speeds": list(SPEEDS), "bag": str(t.bag), "note": t.scene_problem}
        return out
