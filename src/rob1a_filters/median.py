"""Median filter: the rank-order anti-spike filter of the handout (section 5.3)."""

from __future__ import annotations

import statistics
from collections import deque

from rob1a_filters.errors import FilterConfigError
from rob1a_filters.scalar_filter import ScalarFilter
from rob1a_filters.validation import require_int

__all__ = ["MedianFilter"]


class MedianFilter(ScalarFilter):
    """Median of the last ``window = 2M + 1`` readings.

    M readings of the window are greater than or equal to the output and M are smaller or
    equal, so up to M isolated spikes in a window never reach the output. The output lags
    a ramp by M samples. Until the window is full, the output is the median of the readings
    seen so far (the mean of the two middle ones for an even count).
    """

    def __init__(self, window: int) -> None:
        size = require_int("median window", window, minimum=1)
        if size % 2 == 0:
            raise FilterConfigError(f"median window={window!r}: must be odd (2M + 1 readings)")
        self._window: deque[float] = deque(maxlen=size)
        self._size, self._half = size, size // 2

    @property
    def window(self) -> int:
        """Number of readings the median is taken over (2M + 1)."""
        return self._window.maxlen  # type: ignore[return-value]

    @property
    def half_width(self) -> int:
        """M: the number of spikes in a window the filter rejects."""
        return self.window // 2

    def update(self, x: float) -> float:
        self._window.append(self._finite(x, "MedianFilter"))
        if len(self._window) == self._size:
            return sorted(self._window)[self._half]
        return float(statistics.median(self._window))

    def reset(self) -> None:
        self._window.clear()

    @property
    def warmed_up(self) -> bool:
        """True once the window is full."""
        return len(self._window) == self.window

    def __repr__(self) -> str:
        return f"MedianFilter(window={self.window})"
