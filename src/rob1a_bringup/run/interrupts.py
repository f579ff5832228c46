"""Ctrl-C and SIGTERM during a run: noted, never raised.

A signal that raises ``KeyboardInterrupt`` can land anywhere: inside a timer callback
(rclpy then logs FATAL with a source stack), inside the writing of the run folder (files
lost), after the result came (a finished run turned "interrupted"). So while a run and
its folder are being made, SIGINT and SIGTERM only set a flag; the run loop looks at it,
stops the run, and the folder is still written in full. A second signal is noted too and
changes nothing.
"""

from __future__ import annotations

import signal
import time
from types import FrameType, TracebackType

__all__ = ["StopRequests"]

_SIGNALS = (signal.SIGINT, signal.SIGTERM)


class StopRequests:
    """A context manager: while inside, SIGINT and SIGTERM are counted, not raised."""

    def __init__(self) -> None:
        self.count = 0
        self.first_at: float | None = None   # time.monotonic() of the first signal
        self.names: list[str] = []
        self._previous: dict[int, object] = {}

    @property
    def requested(self) -> bool:
        """True once a stop was asked for."""
        return self.count > 0

    def _on_signal(self, signum: int, frame: FrameType | None) -> None:
        self.count += 1
        self.names.append(signal.Signals(signum).name)
        if self.first_at is None:
            self.first_at = time.monotonic()

    def __enter__(self) -> "StopRequests":
        for sig in _SIGNALS:
            self._previous[sig] = signal.signal(sig, self._on_signal)
        return self

    def __exit__(self, kind: type[BaseException] | None, value: BaseException | None,
                 tb: TracebackType | None) -> None:
        for sig, handler in self._previous.items():
            signal.signal(sig, handler)  # type: ignore[arg-type]
        self._previous.clear()
