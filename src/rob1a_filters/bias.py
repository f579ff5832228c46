"""Bias estimation: the mean of the first readings, taken while the robot stands still."""

from __future__ import annotations

import math

from rob1a_filters.angles import wrap_degrees, wrap_degrees_signed
from rob1a_filters.scalar_filter import ScalarFilter
from rob1a_filters.validation import require_int, require_real

__all__ = ["BiasEstimator"]


class BiasEstimator(ScalarFilter):
    """Estimates a sensor's systematic error from the mean of its first ``samples`` readings.

    The robot must stand still during those readings. Two uses:

    * **Correction** (``reference`` given): the true value during the estimation is known,
      e.g. the robot's start heading in compass degrees, or the distance to a wall in metres.
      Then ``bias = mean - reference`` and every reading from the ``samples``-th on is
      returned corrected, ``x - bias``.
    * **Report** (``reference=None``): the true value is unknown; readings pass through
      unchanged and :attr:`mean` / :attr:`bias` report the mean offset (the mean of the
      readings, i.e. the bias relative to zero), for the user to compare with what they know.

    Until ``samples`` readings were seen the readings pass through and :attr:`warmed_up` is
    False. ``angular=True`` treats readings as degrees: the mean is taken on the circle (359
    and 1 average to 0) and the bias is wrapped to [-180, 180). The output is then ``x -
    bias`` unwrapped, as a FilterChain(angular=True) expects; the chain wraps its output.

    :meth:`reset` (called e.g. by a NoDetectionGate after a gap) keeps a finished estimate:
    it is a calibration, not signal memory. An unfinished estimate starts over.
    :meth:`restart` discards the estimate too.
    """

    def __init__(self, samples: int, reference: float | None = None, *, angular: bool = False) -> None:
        self._samples = require_int("bias samples", samples, minimum=1)
        self._reference = None if reference is None else require_real("bias reference", reference)
        self._angular = bool(angular)
        self._bias: float | None = None
        self._mean: float | None = None
        self.restart()

    @property
    def samples(self) -> int:
        """Number of readings the estimate averages."""
        return self._samples

    @property
    def reference(self) -> float | None:
        """The known true value during the estimation, or None (report mode)."""
        return self._reference

    @property
    def mean(self) -> float | None:
        """Mean of the estimation readings (wrapped to [0, 360) if angular), None until ready."""
        return self._mean

    @property
    def bias(self) -> float | None:
        """``mean - reference`` (``mean`` in report mode); None until ready."""
        return self._bias

    @property
    def correcting(self) -> bool:
        """True when a reference is known, so readings are corrected once the bias is known."""
        return self._reference is not None

    def update(self, x: float) -> float:
        value = self._finite(x, "BiasEstimator")
        if self._bias is None:
            self._accumulate(value)
        if self._bias is not None and self._reference is not None:
            return value - self._bias
        return value

    def _accumulate(self, value: float) -> None:
        if self._first is None:
            self._first = value
        offset = value - self._first
        if self._angular:
            offset = wrap_degrees_signed(offset)
        self._offsets.append(offset)
        if len(self._offsets) < self._samples:
            return
        mean = self._first + math.fsum(self._offsets) / len(self._offsets)
        reference = 0.0 if self._reference is None else self._reference
        bias = mean - reference
        if self._angular:
            mean = wrap_degrees(mean)
            bias = wrap_degrees_signed(bias)
        self._mean, self._bias = mean, bias
        self._offsets = []

    def reset(self) -> None:
        """Forget an unfinished estimate; a finished one is kept."""
        if self._bias is None:
            self.restart()

    def restart(self) -> None:
        """Discard the estimate: the next ``samples`` readings estimate the bias again."""
        self._first: float | None = None
        self._offsets: list[float] = []
        self._bias = None
        self._mean = None

    @property
    def warmed_up(self) -> bool:
        """True once the bias is known."""
        return self._bias is not None

    def __repr__(self) -> str:
        return (
            f"BiasEstimator(samples={self._samples}, reference={self._reference!r}, "
            f"angular={self._angular})"
        )
