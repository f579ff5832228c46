"""A node's log lines at any severity from any callback, without ever raising there.

rclpy's logger remembers the severity, name and filters of each *call site* (function,
file, line, bytecode offset) and raises ``ValueError`` when one site logs at another
severity (``Logger severity cannot be changed between calls``) or with other throttle
settings; an exception in a subscription callback ends the node. Code such as
``(log.warning if bad else log.info)(text)`` is one site, so it kills the node the first
time the level changes. :class:`NodeLog` calls each severity from a line of its own, does
its throttling itself (per key, counting what it held back) instead of rclpy's per-site
filters, and cleans text that rcutils cannot take (a lone surrogate raises ``TypeError``,
a NUL cuts the line).

Use it for every line a callback logs::

    self.log = NodeLog(self.get_logger())
    self.log.at(note.level, note.text)
    self.log.warning(f"ignored cmd_vel {values}", every=5.0, key="cmd_vel")
"""

from __future__ import annotations

import time
from typing import Any, Callable

__all__ = ["LEVELS", "NodeLog", "clean_text"]

LEVELS = ("debug", "info", "warning", "error")
"""The severity names :meth:`NodeLog.at` takes."""

_MAX_KEYS = 1024  # throttle keys kept; a flood of distinct keys must not grow memory without bound


def clean_text(text: object) -> str:
    """``text`` as a string rcutils prints whole: no NUL, no lone surrogate."""
    line = str(text).replace("\0", "\\0")
    try:
        line.encode("utf-8")
    except UnicodeEncodeError:
        line = line.encode("utf-8", "backslashreplace").decode("utf-8")
    return line


class NodeLog:
    """Logs through ``logger`` (a node's ``get_logger()``), one call site per severity.

    ``every`` (seconds, on ``clock``; default the monotonic wall clock) throttles lines of
    one ``key`` (default: the text itself): the first goes out at once, the next only after
    ``every`` seconds, saying how many like it were held back in between. Each method
    returns True when the line went out.
    """

    def __init__(self, logger: Any, *, clock: Callable[[], float] = time.monotonic) -> None:
        self._logger = logger
        self._clock = clock
        self._next: dict[str, float] = {}
        self._held: dict[str, int] = {}

    def debug(self, text: object, *, every: float = 0.0, key: str = "") -> bool:
        line = self._line("debug", text, every, key)
        return line is not None and bool(self._logger.debug(line))

    def info(self, text: object, *, every: float = 0.0, key: str = "") -> bool:
        line = self._line("info", text, every, key)
        return line is not None and bool(self._logger.info(line))

    def warning(self, text: object, *, every: float = 0.0, key: str = "") -> bool:
        line = self._line("warning", text, every, key)
        return line is not None and bool(self._logger.warning(line))

    def error(self, text: object, *, every: float = 0.0, key: str = "") -> bool:
        line = self._line("error", text, every, key)
        return line is not None and bool(self._logger.error(line))

    def at(self, level: str, text: object, *, every: float = 0.0, key: str = "") -> bool:
        """Log at the severity named ``level`` (one of :data:`LEVELS`; anything else: warning)."""
        method = {"debug": self.debug, "info": self.info, "error": self.error}.get(level, self.warning)
        return method(text, every=every, key=key)

    def _line(self, level: str, text: object, every: float, key: str) -> str | None:
        """The line to log now, or None while its key is throttled."""
        line = clean_text(text)
        if every <= 0.0:
            return line
        slot = f"{level}:{key or line}"
        now = self._clock()
        if now < self._next.get(slot, float("-inf")):
            self._held[slot] = self._held.get(slot, 0) + 1
            return None
        if len(self._next) >= _MAX_KEYS and slot not in self._next:
            self._forget_expired(now)
        self._next[slot] = now + every
        held = self._held.pop(slot, 0)
        if held:
            line += f" (and {held} more like it since the last one)"
        return line

    def _forget_expired(self, now: float) -> None:
        for slot in [s for s, t in self._next.items() if t <= now]:
            del self._next[slot]
            self._held.pop(slot, None)
        if len(self._next) >= _MAX_KEYS:  # all still throttled: drop the oldest half
            for slot in sorted(self._next, key=self._next.__getitem__)[: _MAX_KEYS // 2]:
                del self._next[slot]
                self._held.pop(slot, None)
