"""Linear filters: general FIR and IIR, and the handout's moving average and first-order IIR.

FIR (eq. 5.1)::   y[n] = sum_{k=0..N} b_k x[n-k]
IIR (eq. 5.4)::   y[n] = sum_{l=1..M} a_l y[n-l] + sum_{k=0..N} b_k x[n-k]

Start-up: the first reading primes the memory as if the input had always been that value
(the steady state), so a filter with unit DC gain outputs its first reading unchanged
instead of ramping up from zero.
"""

from __future__ import annotations

import math
import operator
from collections import deque
from typing import Sequence

import numpy as np

from rob1a_filters.errors import FilterConfigError
from rob1a_filters.frequency_response import cutoff_frequency, dc_gain, frequency_response
from rob1a_filters.scalar_filter import ScalarFilter
from rob1a_filters.validation import require_coefficients, require_int, require_real

__all__ = ["FIRFilter", "IIRFilter", "MovingAverage", "FirstOrderIIR", "LinearFilter"]

SETTLE_TOLERANCE = 0.05
"""An IIR filter is warmed up once the start-up priming weighs less than this in its output."""


class LinearFilter(ScalarFilter):
    """Common base of :class:`FIRFilter` and :class:`IIRFilter`: coefficients and response."""

    _b: tuple[float, ...]
    _a: tuple[float, ...]

    @property
    def b(self) -> tuple[float, ...]:
        """Feed-forward coefficients ``b_0 .. b_N``."""
        return self._b

    @property
    def a(self) -> tuple[float, ...]:
        """Feedback coefficients ``a_1 .. a_M`` (handout sign: added to the output); () for FIR."""
        return self._a

    @property
    def dc_gain(self) -> float:
        """Output for a constant input of 1 once settled."""
        return dc_gain(self._b, self._a)

    def frequency_response(self, freqs_hz: Sequence[float] | np.ndarray, fs: float) -> np.ndarray:
        """Complex ``H`` at ``freqs_hz`` (Hz) for the sampling rate ``fs`` (Hz)."""
        return frequency_response(self._b, self._a, freqs_hz=freqs_hz, fs=fs)

    def cutoff_frequency(self, fs: float) -> float | None:
        """Half-power cutoff (Hz) at the sampling rate ``fs``; see :func:`cutoff_frequency`."""
        return cutoff_frequency(self._b, self._a, fs=fs)


class FIRFilter(LinearFilter):
    """Finite impulse response filter ``y[n] = sum_k b_k x[n-k]`` with coefficients ``b``."""

    def __init__(self, b: Sequence[float]) -> None:
        self._b = require_coefficients("FIR coefficients b", b, allow_empty=False)
        self._a = ()
        self._x: deque[float] = deque(maxlen=len(self._b))  # newest first
        self._count = 0

    def update(self, x: float) -> float:
        value = self._finite(x, type(self).__name__)
        if self._count == 0:
            self._x.extend([value] * len(self._b))
        self._x.appendleft(value)
        self._count += 1
        return math.fsum(map(operator.mul, self._b, self._x))

    def reset(self) -> None:
        self._x.clear()
        self._count = 0

    @property
    def warmed_up(self) -> bool:
        """True once the whole window (N + 1 readings) holds real readings."""
        return self._count >= len(self._b)

    def __repr__(self) -> str:
        return f"FIRFilter(b={list(self._b)!r})"


class IIRFilter(LinearFilter):
    """Infinite impulse response filter ``y[n] = sum_l a_l y[n-l] + sum_k b_k x[n-k]``.

    ``a`` holds ``a_1 .. a_M`` with the handout's sign (a positive ``a_1`` feeds back a
    positive share of the last output). Unstable or marginally stable feedback (a pole on
    or outside the unit circle) is refused: its output would not settle.
    """

    def __init__(self, b: Sequence[float], a: Sequence[float]) -> None:
        self._b = require_coefficients("IIR coefficients b", b, allow_empty=False)
        self._a = require_coefficients("IIR coefficients a", a, allow_empty=True)
        radius = 0.0
        if self._a:
            poles = np.roots([1.0, *(-c for c in self._a)])
            radius = float(np.max(np.abs(poles))) if poles.size else 0.0
        if radius >= 1.0:
            raise FilterConfigError(
                f"IIR coefficients a={list(self._a)!r}: unstable feedback "
                f"(largest pole magnitude {radius:.4g} >= 1)"
            )
        self._pole_radius = radius
        memory = max(len(self._b), len(self._a))
        settle = 1 if radius <= 0.0 else math.ceil(math.log(SETTLE_TOLERANCE) / math.log(radius))
        self._settle_samples = max(memory, settle)
        self._gain = dc_gain(self._b, self._a)
        self._x: deque[float] = deque(maxlen=len(self._b))  # newest first
        self._y: deque[float] = deque(maxlen=max(len(self._a), 1))  # newest first
        self._count = 0

    @property
    def settle_samples(self) -> int:
        """Readings after which the start-up priming weighs less than 5 % in the output."""
        return self._settle_samples

    def update(self, x: float) -> float:
        value = self._finite(x, type(self).__name__)
        if self._count == 0:
            self._x.extend([value] * len(self._b))
            self._y.extend([self._gain * value] * self._y.maxlen)  # type: ignore[operator]
        self._x.appendleft(value)
        y = math.fsum(map(operator.mul, self._b, self._x))
        if self._a:
            y += math.fsum(map(operator.mul, self._a, self._y))
        self._y.appendleft(y)
        self._count += 1
        return y

    def reset(self) -> None:
        self._x.clear()
        self._y.clear()
        self._count = 0

    @property
    def warmed_up(self) -> bool:
        """True after :attr:`settle_samples` readings."""
        return self._count >= self._settle_samples

    def __repr__(self) -> str:
        return f"IIRFilter(b={list(self._b)!r}, a={list(self._a)!r})"


class MovingAverage(FIRFilter):
    """Moving average of order N (eq. 5.2): the mean of the last N + 1 readings.

    Order 0 passes readings through. The output lags the input by N / 2 samples.
    """

    def __init__(self, order: int) -> None:
        self._order = require_int("moving average order", order, minimum=0)
        super().__init__([1.0 / (self._order + 1)] * (self._order + 1))

    @property
    def order(self) -> int:
        """N: the filter averages N + 1 readings."""
        return self._order

    def __repr__(self) -> str:
        return f"MovingAverage(order={self._order})"


class FirstOrderIIR(IIRFilter):
    """First-order recursive low-pass ``y[n] = (1 - b0) y[n-1] + b0 x[n]`` (eq. 5.6, 5.7).

    ``b0`` in ]0, 1]; ``a1 = 1 - b0`` gives a unit DC gain. The lower ``b0``, the lower the
    cutoff frequency; ``b0 = 1`` passes readings through.
    """

    def __init__(self, b0: float) -> None:
        value = require_real("first-order IIR b0", b0)
        if not 0.0 < value <= 1.0:
            raise FilterConfigError(f"first-order IIR b0={b0!r}: must be in ]0, 1]")
        self._b0 = value
        super().__init__([value], [1.0 - value])

    @property
    def b0(self) -> float:
        """The weight of the newest reading."""
        return self._b0

    def __repr__(self) -> str:
        return f"FirstOrderIIR(b0={self._b0!r})"
