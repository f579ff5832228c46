"""The interface every filter of the library follows: one reading in, one value out."""

from __future__ import annotations

import math
from abc import ABC, abstractmethod

from rob1a_filters.errors import FilterInputError

__all__ = ["ScalarFilter"]


class ScalarFilter(ABC):
    """A causal filter of a stream of scalar readings taken at a fixed sampling rate.

    ``update(x)`` takes the newest reading and returns the filter output for it;
    ``reset()`` forgets the past readings (the next reading starts afresh); ``warmed_up``
    tells whether the output no longer depends on how the filter was started.
    """

    @abstractmethod
    def update(self, x: float) -> float:
        """Feed the newest reading ``x`` and return the filtered value."""

    @abstractmethod
    def reset(self) -> None:
        """Forget the past readings."""

    @property
    @abstractmethod
    def warmed_up(self) -> bool:
        """True once enough readings were seen for the output to be a genuine filter output."""

    @staticmethod
    def _finite(x: float, who: str) -> float:
        """Return ``x`` as a float, or raise :class:`FilterInputError` when it is not finite."""
        value = float(x)
        if not math.isfinite(value):
            raise FilterInputError(
                f"{who} got the reading {value!r}; filters take finite numbers only "
                "(put a NoDetectionGate in front of the chain)"
            )
        return value
