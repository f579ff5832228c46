"""Frequency response of linear (FIR / IIR) filters and their half-power cutoff frequency.

With the handout's sign convention ``y[n] = sum_l a_l y[n-l] + sum_k b_k x[n-k]`` the
response at the normalised angular frequency ``w = 2 pi f / Fs`` is::

    H(w) = sum_k b_k exp(-j w k) / (1 - sum_l a_l exp(-j w l))

which is eq. 5.3 of the handout for a FIR filter (no ``a``) and eq. 5.8 for the first-order
IIR filter (``b = [b0]``, ``a = [1 - b0]``).
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np
import numpy.typing as npt

from rob1a_filters.errors import FilterConfigError
from rob1a_filters.validation import require_coefficients

__all__ = ["frequency_response", "cutoff_frequency", "dc_gain"]


def _check_fs(fs: float) -> float:
    if isinstance(fs, bool) or not isinstance(fs, (int, float)) or not math.isfinite(fs) or fs <= 0:
        raise FilterConfigError(f"sampling frequency fs={fs!r}: must be a finite number > 0 (Hz)")
    return float(fs)


def frequency_response(
    b: Sequence[float],
    a: Sequence[float] = (),
    *,
    freqs_hz: npt.ArrayLike,
    fs: float,
) -> np.ndarray:
    """Complex response ``H`` at each frequency of ``freqs_hz`` (Hz) for sampling rate ``fs`` (Hz)."""
    b_arr = np.asarray(require_coefficients("b", b, allow_empty=False))
    a_arr = np.asarray(require_coefficients("a", a, allow_empty=True))
    fs = _check_fs(fs)
    w = 2.0 * np.pi * np.atleast_1d(np.asarray(freqs_hz, dtype=float)) / fs
    numerator = np.exp(-1j * np.outer(w, np.arange(b_arr.size))) @ b_arr
    if a_arr.size == 0:
        return numerator
    denominator = 1.0 - np.exp(-1j * np.outer(w, np.arange(1, a_arr.size + 1))) @ a_arr
    return numerator / denominator


def dc_gain(b: Sequence[float], a: Sequence[float] = ()) -> float:
    """``H(0) = sum(b) / (1 - sum(a))``: the output for a constant input of 1."""
    b_t = require_coefficients("b", b, allow_empty=False)
    a_t = require_coefficients("a", a, allow_empty=True)
    denominator = 1.0 - math.fsum(a_t)
    if denominator == 0.0:
        return math.inf
    return math.fsum(b_t) / denominator


def cutoff_frequency(
    b: Sequence[float],
    a: Sequence[float] = (),
    *,
    fs: float,
    grid: int = 2048,
) -> float | None:
    """Lowest frequency (Hz) where the power gain falls to half its DC value.

    For the unit-DC-gain filters of the handout this is the point where ``|H|^2 = 1/2``
    (-3 dB). The response is sampled on ``grid`` points from 0 to the Nyquist frequency
    ``fs / 2``; the first crossing is then refined by bisection to about 1e-9 Hz. Returns
    None when the filter has no half-power point below Nyquist (e.g. ``ma:0``, a
    pass-through) or has no DC gain to compare with.
    """
    fs = _check_fs(fs)
    if isinstance(grid, bool) or not isinstance(grid, int) or grid < 2:
        raise FilterConfigError(f"grid={grid!r}: must be an integer >= 2")

    def relative_power(f: npt.ArrayLike) -> np.ndarray:
        return np.abs(frequency_response(b, a, freqs_hz=f, fs=fs)) ** 2 / h0_power

    h0_power = float(np.abs(frequency_response(b, a, freqs_hz=[0.0], fs=fs)[0]) ** 2)
    if not math.isfinite(h0_power) or h0_power == 0.0:
        return None
    freqs = np.linspace(0.0, fs / 2.0, grid)
    below = np.nonzero(relative_power(freqs) <= 0.5)[0]
    if below.size == 0:
        return None
    i = int(below[0])
    if i == 0:
        return 0.0
    lo, hi = float(freqs[i - 1]), float(freqs[i])
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if relative_power([mid])[0] <= 0.5:
            hi = mid
        else:
            lo = mid
        if hi - lo < 1e-9:
            break
    return 0.5 * (lo + hi)
