"""The view's state: a stack's messages folded into what the page draws. Pure: no rclpy,
no aiohttp.

Messages are read by their fields only (``msg.pose.position.x``), so the same code folds
rclpy's message objects (live) and the decoded messages of a bag (replay). Each browser
tab has a :class:`ClientCursor`: a frame for it carries only the trajectory points and
the scene or map it has not had yet, so a frame stays small however long the run.
"""

from __future__ import annotations

import base64
import json
import math
import re
from collections import deque
from dataclasses import dataclass
from typing import Any

__all__ = ["ClientCursor", "Pose", "ViewState", "quaternion_yaw", "topic_key"]

LOG_LINES = 14
"""Run-log lines the panel shows."""

TRAIL_STEP = 0.01
"""A trajectory point is kept when the robot moved this far (m) from the last one."""

MAX_TRAIL = 100_000
"""Trajectory points kept at most (1 km at TRAIL_STEP)."""

RTF_WINDOW = 2.0
"""Wall seconds over which the real-time factor is measured."""

RESET_JUMP = 0.5
"""A clock that goes back more than this (s) means a new run: the view starts afresh."""


@dataclass(frozen=True)
class Pose:
    """A planar pose: position (m) and yaw (rad, counter-clockwise from +x, REP 103)."""

    x: float
    y: float
    yaw: float

    def compose(self, other: Pose) -> Pose:
        """``other`` (given in this pose's frame) in the frame this pose is given in."""
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        return Pose(self.x + c * other.x - s * other.y, self.y + s * other.x + c * other.y,
                    math.remainder(self.yaw + other.yaw, math.tau))

    def as_json(self) -> dict[str, float]:
        """``{"x", "y", "yaw"}``, rounded to 0.1 mm / 0.1 mrad."""
        return {"x": round(self.x, 4), "y": round(self.y, 4), "yaw": round(self.yaw, 4)}


@dataclass
class ClientCursor:
    """What one browser tab has already been sent."""

    epoch: int = -1
    trail: int = 0
    odom_trail: int = 0
    scene_version: int = 0
    map_version: int = 0


def quaternion_yaw(q: Any) -> float:
    """Yaw of a quaternion message (fields x, y, z, w)."""
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


def topic_key(topic: str) -> str:
    """A topic name without its leading slash (bags store ``/odom``, rob1a names ``odom``)."""
    return topic.lstrip("/")


def _stamp(header: Any) -> float:
    return header.stamp.sec + header.stamp.nanosec * 1e-9


def _finite_or_none(value: float) -> float | None:
    return round(float(value), 4) if math.isfinite(value) else None


class ViewState:
    """The latest of everything a stack reports, plus the trajectory and the run log.

    Feed it with :meth:`fold` (topic name, message, wall time of arrival); read it with
    :meth:`frame`. Not thread-safe: the live bridge guards it with a lock.
    """

    def __init__(self, *, epoch: int = 0) -> None:
        self.epoch = epoch
        self.scene: dict[str, Any] | None = None
        self.scene_version = 0
        self.map: dict[str, Any] | None = None
        self.map_version = 0
        self.sim_time: float | None = None
        self.pose: Pose | None = None
        self.odom: Pose | None = None
        self.sonars: dict[str, float | None] = {}
        self.marks: dict[str, str] = {}
        self.marks_final = False
        self.control_state = ""
        self.result: dict[str, Any] | None = None
        self.log: deque[str] = deque(maxlen=LOG_LINES)
        self.trail: list[tuple[float, float]] = []
        self.odom_trail: list[tuple[float, float]] = []
        self.messages = 0
        self._first_pose: Pose | None = None
        self._clock_samples: deque[tuple[float, float]] = deque()
        self._last_times: dict[str, float] = {}
        self._handlers = {
            "clock": self._on_clock, "ground_truth": self._on_ground_truth, "odom": self._on_odom,
            "sim/marks": self._on_marks, "sim/events": self._on_event, "control/state": self._on_state,
            "control/result": self._on_result, "sim/scene": self._on_scene, "map": self._on_map,
        }

    # -- folding -------------------------------------------------------------------------

    def wants(self, topic: str) -> bool:
        """True for the topics the view folds."""
        key = topic_key(topic)
        return key in self._handlers or key.startswith("sonar/")

    def fold(self, topic: str, msg: Any, wall: float) -> None:
        """Take one message of ``topic`` received at wall time ``wall`` (s, any origin).

        A message the view cannot read (a field missing, bad JSON) is skipped: nothing a
        topic carries stops the view."""
        key = topic_key(topic)
        handler = self._handlers.get(key)
        try:
            if handler is not None:
                handler(msg, wall)
            elif key.startswith("sonar/"):
                self.sonars[key[len("sonar/"):]] = _finite_or_none(float(msg.range))
            else:
                return
        except (AttributeError, KeyError, TypeError, ValueError):
            return
        self.messages += 1

    def _on_clock(self, msg: Any, wall: float) -> None:
        t = msg.clock.sec + msg.clock.nanosec * 1e-9
        self._went_back("clock", t)
        self.sim_time = t
        samples = self._clock_samples
        samples.append((wall, t))
        while len(samples) > 2 and samples[0][0] < wall - RTF_WINDOW:
            samples.popleft()

    def _went_back(self, key: str, t: float) -> None:
        """Start afresh when a topic's time goes back (each topic against its own last time:
        topics may be folded in batches, a pose older than the latest clock)."""
        last = self._last_times.get(key)
        if last is not None and t < last - RESET_JUMP:
            self.restart()
        self._last_times[key] = t

    def restart(self) -> None:
        """A new run began (its clock went back): forget the trajectory and the readings."""
        self.epoch += 1
        self.trail, self.odom_trail = [], []
        self.pose = self.odom = self._first_pose = None
        self.sonars = {}
        self.result = None
        self.sim_time = None
        self._clock_samples.clear()
        self._last_times.clear()
        self.log.append("--- a new run started ---")

    def _on_ground_truth(self, msg: Any, wall: float) -> None:
        self._went_back("ground_truth", _stamp(msg.header))
        p = msg.pose.position
        pose = Pose(float(p.x), float(p.y), quaternion_yaw(msg.pose.orientation))
        self.pose = pose
        if self._first_pose is None:
            self._first_pose = pose
        _extend(self.trail, pose)

    def _on_odom(self, msg: Any, wall: float) -> None:
        p = msg.pose.pose.position
        self.odom = Pose(float(p.x), float(p.y), quaternion_yaw(msg.pose.pose.orientation))
        mapped = self.odom_in_map()
        if mapped is not None:
            _extend(self.odom_trail, mapped)

    def _on_marks(self, msg: Any, wall: float) -> None:
        self.marks = {str(kv.key): str(kv.value) for kv in msg.values}
        self.marks_final = msg.message == "final"

    def _on_event(self, msg: Any, wall: float) -> None:
        self.log.append(str(msg.data))

    def _on_state(self, msg: Any, wall: float) -> None:
        text = str(msg.data)
        if text != self.control_state:
            self.log.append(f"{self._time_prefix()}control: {text}")
        self.control_state = text

    def _on_result(self, msg: Any, wall: float) -> None:
        try:
            result = json.loads(msg.data)
        except json.JSONDecodeError:
            result = {"result": "failed", "reason": f"unreadable control result {str(msg.data)[:60]!r}"}
        if not isinstance(result, dict):
            result = {"result": "failed", "reason": "control result is not a JSON object"}
        self.result = {"result": str(result.get("result", "?")), "reason": str(result.get("reason", ""))}
        reason = f" ({self.result['reason']})" if self.result["reason"] else ""
        self.log.append(f"{self._time_prefix()}result: {self.result['result']}{reason}")

    def _on_scene(self, msg: Any, wall: float) -> None:
        scene = json.loads(msg.data)
        if not isinstance(scene, dict):
            raise ValueError("sim/scene is not a JSON object")
        start = scene.get("start")
        if not isinstance(start, dict) or not all(isinstance(start.get(k), (int, float)) for k in ("x", "y", "yaw")):
            raise ValueError("sim/scene has no start pose")
        if not isinstance(scene.get("walls"), list) or not isinstance(scene.get("robot"), dict):
            raise ValueError("sim/scene has no walls or no robot")
        self.set_scene(scene)

    def set_scene(self, scene: dict[str, Any]) -> None:
        """Use this scene description (as made by ``rob1a_sim.describe_scene``)."""
        if scene != self.scene:
            self.scene = scene
            self.scene_version += 1

    def _on_map(self, msg: Any, wall: float) -> None:
        info = msg.info
        cells = bytes((int(v) & 0xFF) for v in msg.data)
        if len(cells) != info.width * info.height:
            raise ValueError("map size does not match its data")
        o = info.origin
        self.map = {"width": int(info.width), "height": int(info.height), "resolution": float(info.resolution),
                    "origin": {"x": float(o.position.x), "y": float(o.position.y),
                               "yaw": quaternion_yaw(o.orientation)},
                    "cells": base64.b64encode(cells).decode("ascii")}
        self.map_version += 1

    def _time_prefix(self) -> str:
        return "" if self.sim_time is None else f"t={self.sim_time:.2f} s: "

    # -- reading -------------------------------------------------------------------------

    def start_pose(self) -> Pose | None:
        """Where the odom frame sits in the map: the scene's start, else the first true pose."""
        if self.scene is not None:
            s = self.scene["start"]
            return Pose(float(s["x"]), float(s["y"]), float(s["yaw"]))
        return self._first_pose

    def odom_in_map(self) -> Pose | None:
        """The odometry estimate drawn in the map frame (odom starts at the start pose)."""
        start = self.start_pose()
        if start is None or self.odom is None:
            return None
        return start.compose(self.odom)

    def real_time_factor(self, now: float) -> float | None:
        """Sim seconds per wall second over the last RTF_WINDOW (0 when the clock stopped)."""
        samples = self._clock_samples
        if len(samples) < 2:
            return None
        (w0, t0), (w1, t1) = samples[0], samples[-1]
        if now - w1 > 1.0:
            return 0.0
        return (t1 - t0) / (w1 - w0) if w1 > w0 else None

    def frame(self, cursor: ClientCursor, now: float) -> dict[str, Any]:
        """What one tab needs to redraw, given what it already has; advances its cursor."""
        reset = cursor.epoch != self.epoch
        if reset:
            cursor.epoch, cursor.trail, cursor.odom_trail = self.epoch, 0, 0
        out: dict[str, Any] = {"type": "frame", "epoch": self.epoch, "reset": reset}
        if cursor.scene_version != self.scene_version or reset:
            out["scene"] = self.scene
            cursor.scene_version = self.scene_version
        if cursor.map_version != self.map_version or reset:
            out["map"] = self.map
            cursor.map_version = self.map_version
        out["trail"] = [[round(x, 4), round(y, 4)] for x, y in self.trail[cursor.trail:]]
        cursor.trail = len(self.trail)
        out["odom_trail"] = [[round(x, 4), round(y, 4)] for x, y in self.odom_trail[cursor.odom_trail:]]
        cursor.odom_trail = len(self.odom_trail)
        odom = self.odom_in_map()
        rtf = self.real_time_factor(now)
        task, state = _split_state(self.control_state)
        out.update({
            "sim_time": None if self.sim_time is None else round(self.sim_time, 3),
            "rtf": None if rtf is None else round(rtf, 2),
            "pose": None if self.pose is None else self.pose.as_json(),
            "odom_pose": None if odom is None else odom.as_json(),
            "sonars": dict(self.sonars),
            "control_state": self.control_state, "task": task, "state": state,
            "marks": dict(self.marks), "marks_final": self.marks_final,
            "result": self.result, "log": list(self.log), "messages": self.messages,
        })
        return out


def _extend(trail: list[tuple[float, float]], pose: Pose) -> None:
    if len(trail) >= MAX_TRAIL:
        return
    if trail:
        x, y = trail[-1]
        if math.hypot(pose.x - x, pose.y - y) < TRAIL_STEP:
            return
    trail.append((pose.x, pose.y))


_ROUND = re.compile(r"round (\d+) (\S+) ?(.*)", re.S)
"""A repeat's state: ``round <n> <inner task> <inner state>`` (rob1a_control.tasks.repeat)."""


def _split_state(text: str) -> tuple[str, str]:
    """``control/state`` -> the task line and the state the panel shows.

    ``"2 wall_follow following"`` -> (``"2 wall_follow"``, ``"following"``). A repeat's
    state names its round and inner task, so the line says that it is a repeat (the
    summary's word for the task) and what it does now: ``"0 corners round 3 move
    approaching"`` -> (``"0 corners (repeat), round 3: move"``, ``"approaching"``); nested
    repeats the same way.
    """
    parts = text.split(" ", 2)
    if len(parts) != 3:
        return text, ""
    index, name, state = parts
    line = f"{index} {name}"
    while (match := _ROUND.fullmatch(state)) is not None:
        round_, inner, state = match.groups()
        line += ("" if name == "repeat" else " (repeat)") + f", round {round_}: {inner}"
        name = inner
    return line, state
