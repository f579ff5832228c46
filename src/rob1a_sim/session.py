"""The simulator's run rules around a :class:`~rob1a_sim.engine.Simulation`, as pure Python.

A :class:`SimSession` is what SimNode does between messages: it takes commands (any number:
non-finite ones are refused, the rest capped by the engine), stops the robot when commands
stop coming (the watchdog), stops stepping at the run's duration or once the controller's
result arrived (``stop_on_result``), decides when the status is worth publishing again
(once a sim second, or when the collision count changes) and freezes the marks at the end.
What a node should log comes back as :class:`Note` values; the node only converts.
"""

from __future__ import annotations

import json
import math
from typing import NamedTuple

from rob1a_sim.engine import NS_PER_S, Simulation, TickReadings

__all__ = ["Note", "SimSession", "result_summary"]


def result_summary(result_text: str) -> tuple[str, str]:
    """The result word and reason of a ``control/result`` JSON text; any other text (a
    controller of one's own may publish plain words) is the result itself."""
    try:
        data = json.loads(result_text)
    except ValueError:
        data = None
    if isinstance(data, dict):
        return str(data.get("result", "?")), str(data.get("reason", "") or "")
    return (result_text.strip()[:200] or "?"), ""


class Note(NamedTuple):
    """A line for the node's log: ``level`` is ``info`` or ``warning``. Lines that can come
    once per message (a flood of bad commands) carry a ``key``: the node may throttle them."""

    level: str
    text: str
    key: str = ""


class SimSession:
    """One run of ``sim``: commands, watchdog, duration, stop-on-result, status and marks."""

    def __init__(self, sim: Simulation, *, cmd_timeout: float = 1.0, duration: float = 0.0,
                 stop_on_result: bool = False) -> None:
        self.sim = sim
        self.cmd_timeout_ns = round(cmd_timeout * NS_PER_S)
        self.duration_ns = round(duration * NS_PER_S)
        self.stop_on_result = stop_on_result
        self.finished = False
        self.watchdog_tripped = False
        self._last_cmd_ns = 0
        self._last_status_ns = -NS_PER_S
        self._last_collisions = 0
        self.notes: list[Note] = []
        self.result_text: str | None = None   # the first control/result, once it came

    def take_notes(self) -> list[Note]:
        """The log lines since the last call."""
        notes, self.notes = self.notes, []
        return notes

    # -- inputs -------------------------------------------------------------------------

    def command(self, linear: float, angular: float) -> bool:
        """A ``cmd_vel`` (m/s, rad/s); False (and a warning note) when it is refused."""
        if not (math.isfinite(linear) and math.isfinite(angular)):
            self.notes.append(Note("warning", f"ignored cmd_vel with non-finite values (linear.x={linear}, "
                                              f"angular.z={angular})", key="cmd_vel non-finite"))
            return False
        self.sim.command_twist(linear, angular)
        self._last_cmd_ns = self.sim.time_ns
        if self.watchdog_tripped:
            self.watchdog_tripped = False
            self.notes.append(Note("info", "cmd_vel is back: watchdog released"))
        return True

    def result_arrived(self, result_text: str = "") -> bool:
        """The controller published its result (``result_text``: the ``control/result``
        JSON): the first one is logged; with ``stop_on_result`` stepping stops. True when
        that stopped the run now (the caller freezes the marks either way)."""
        if self.result_text is not None:
            return False
        self.result_text = result_text
        result, reason = result_summary(result_text)
        stops = self.stop_on_result and not self.finished
        self.finished = self.finished or stops
        level = "info" if result == "succeeded" else "warning"
        self.notes.append(Note(level, f"run over at t = {self.sim.time:.2f} s: control result {result}"
                                      + (f" ({reason})" if reason else "")
                                      + ("; stopped stepping (restart the sim for another run)" if stops else "")))
        return stops

    def finish_marks(self) -> bool:
        """Freeze the marks (stop waypoints marked where the robot is now); True if they
        were not frozen yet. A run with waypoints logs its final marks."""
        if self.sim.marks.finalized:
            return False
        self.sim.finish_marks()
        marks = self.sim.marks
        if marks.waypoints:
            each = ", ".join(f"wp{i + 1} {m:.2f}" for i, m in enumerate(marks.marks))
            self.notes.append(Note("info", f"final marks at t = {self.sim.time:.2f} s: {marks.total:.2f} / "
                                           f"{len(marks.waypoints)} ({each}), score {marks.score:.2f} / "
                                           f"{marks.points:g}"))
        return True

    # -- stepping -----------------------------------------------------------------------

    def advance(self) -> TickReadings | None:
        """Step one tick (the watchdog first); None once the run is over (at its duration:
        the caller freezes the marks)."""
        if self.finished:
            return None
        sim = self.sim
        if self.duration_ns and sim.time_ns >= self.duration_ns:
            self.finished = True
            self.notes.append(Note("info", f"duration reached at t = {sim.time:.3f} s: stopped stepping"))
            return None
        if (sim.time_ns - self._last_cmd_ns > self.cmd_timeout_ns and not self.watchdog_tripped
                and sim.wheel_command != (0.0, 0.0)):
            sim.stop()
            self.watchdog_tripped = True
            self.notes.append(Note("warning", f"no cmd_vel for {self.cmd_timeout_ns / NS_PER_S:g} s: robot stopped"))
        return sim.step()

    # -- reports ------------------------------------------------------------------------

    def status_due(self, readings: TickReadings) -> bool:
        """True once a sim second after the last status, or when the collisions changed."""
        return (readings.time_ns - self._last_status_ns >= NS_PER_S
                or readings.collisions != self._last_collisions)

    def status(self, readings: TickReadings) -> tuple[str, dict[str, str]]:
        """The status message text and values now (and remember that it went out)."""
        self._last_status_ns = readings.time_ns
        self._last_collisions = readings.collisions
        sim = self.sim
        text = ("finished" if self.finished else
                "in contact with a wall" if readings.in_contact else "running")
        return text, {
            "sim_time": f"{readings.time:.3f}",
            "tick": str(readings.tick),
            "battery": f"{sim.battery:.6f}",
            "compass_bias_deg": f"{sim.compass_bias_deg:.6f}",
            "collisions": str(readings.collisions),
            "in_contact": str(readings.in_contact).lower(),
            "seed": str(sim.seed),
            "watchdog_stopped": str(self.watchdog_tripped).lower(),
        }

    def marks_values(self) -> tuple[str, dict[str, str]]:
        """The marks message text (``running`` / ``final``) and values."""
        marks = self.sim.marks
        values = {f"wp{i + 1}": f"{m:.4f}" for i, m in enumerate(marks.marks)}
        values.update(total=f"{marks.total:.4f}", waypoints=str(len(marks.waypoints)), points=f"{marks.points:g}",
                      score=f"{marks.score:.4f}", challenge=self.sim.scene.challenge)
        return ("final" if marks.finalized else "running"), values
