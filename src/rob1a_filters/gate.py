"""Keeps "no detection" readings out of a filter and restarts it when the signal returns."""

from __future__ import annotations

import math

from rob1a_filters.errors import FilterConfigError
from rob1a_filters.scalar_filter import ScalarFilter
from rob1a_filters.validation import require_int

__all__ = ["NoDetectionGate", "is_no_detection"]


def is_no_detection(x: float, *, nonpositive: bool = True) -> bool:
    """True for a reading that carries no usable value.

    REP 117 ranges: ``+inf`` = nothing detected, ``-inf`` = closer than the minimum range;
    both are no number to filter, nor is NaN. With ``nonpositive`` (sonar ranges) a reading
    ``<= 0`` is one too: the handout's sonar returned 0 when it saw nothing.
    """
    value = float(x)
    if not math.isfinite(value):
        return True
    return nonpositive and value <= 0.0


class NoDetectionGate(ScalarFilter):
    """Feeds only real readings to ``downstream`` and resets it after a gap.

    A dropped reading is answered with ``no_detection_value`` (default ``+inf``, "nothing
    detected") except ``-inf`` ("too close"), which is passed on as ``-inf`` so that a
    controller still sees the obstacle; neither enters the filter. When a real reading
    follows at least ``reset_after`` consecutive dropped ones, ``downstream.reset()`` is
    called first, so the filter does not blend the new reading with stale memory (the
    handout's advice). ``reset_after=1`` (default) resets after any gap.

    For an angle such as the compass, where 0 is a valid reading, pass
    ``nonpositive_is_no_detection=False`` (and e.g. ``no_detection_value=math.nan``).
    """

    def __init__(
        self,
        downstream: ScalarFilter,
        *,
        reset_after: int = 1,
        nonpositive_is_no_detection: bool = True,
        no_detection_value: float = math.inf,
    ) -> None:
        if not isinstance(downstream, ScalarFilter):
            raise FilterConfigError(f"gate downstream={downstream!r}: must be a ScalarFilter")
        self._downstream = downstream
        self._reset_after = require_int("gate reset_after", reset_after, minimum=1)
        self._nonpositive = bool(nonpositive_is_no_detection)
        self._no_detection_value = float(no_detection_value)
        self._gap = 0
        self._dropped = 0
        self._resets = 0
        self._seen_detection = False

    @property
    def downstream(self) -> ScalarFilter:
        """The filter that receives the real readings."""
        return self._downstream

    @property
    def reset_after(self) -> int:
        """Consecutive dropped readings after which the downstream filter is reset."""
        return self._reset_after

    @property
    def gap(self) -> int:
        """Number of consecutive readings dropped so far (0 while the signal is present)."""
        return self._gap

    @property
    def dropped(self) -> int:
        """Total number of dropped readings."""
        return self._dropped

    @property
    def resets(self) -> int:
        """How many times the downstream filter was reset because the signal came back."""
        return self._resets

    def update(self, x: float) -> float:
        value = float(x)
        if is_no_detection(value, nonpositive=self._nonpositive):
            self._gap += 1
            self._dropped += 1
            return value if value == -math.inf else self._no_detection_value
        if self._seen_detection and self._gap >= self._reset_after:
            self._downstream.reset()
            self._resets += 1
        self._gap = 0
        self._seen_detection = True
        return self._downstream.update(value)

    def reset(self) -> None:
        self._gap = 0
        self._seen_detection = False
        self._downstream.reset()

    @property
    def warmed_up(self) -> bool:
        """The downstream filter's state (a gate itself needs no warm-up)."""
        return self._downstream.warmed_up

    def __repr__(self) -> str:
        return f"NoDetectionGate({self._downstream!r}, reset_after={self._reset_after})"
