"""Seeded sensor noise: Gaussian noise and bias, outliers (spikes) and dropouts.

Every model draws a fixed number of random numbers per reading, whatever the readings
are, so the random streams (and therefore whole runs) depend only on the seed.
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np

from rob1a_sim.robot import SonarSpec
from rob1a_interfaces.heading import wrap_degrees

__all__ = ["CompassNoise", "SonarNoise"]


class SonarNoise:
    """Turns true ranges into readings for a set of sonars (REP 117 conventions).

    - nothing within max range -> +inf; closer than min range -> -inf;
    - with ``dropout_prob`` a detection is lost (+inf);
    - with ``spike_prob`` a detection is replaced by an outlier drawn uniformly in
      [min_range, max_range];
    - otherwise the reading is ``true + bias + N(0, sigma)``, kept within the limits.
    """

    _BLOCK = 256  # readings drawn at once; the stream is the same whatever the block size

    def __init__(self, sonars: Sequence[SonarSpec], rng: np.random.Generator) -> None:
        self._rng = rng
        self._n = len(sonars)
        self._sigma = np.asarray([s.noise.sigma for s in sonars], dtype=float)
        self._bias = np.asarray([s.noise.bias for s in sonars], dtype=float)
        self._spike = np.asarray([s.noise.spike_prob for s in sonars], dtype=float)
        self._dropout = np.asarray([s.noise.dropout_prob for s in sonars], dtype=float)
        self._min = np.asarray([s.min_range for s in sonars], dtype=float)
        self._max = np.asarray([s.max_range for s in sonars], dtype=float)
        self._any_outliers = bool((self._spike > 0).any() or (self._dropout > 0).any())
        self._draws = np.zeros((0, 3, self._n))
        self._next = 0

    def _take(self) -> np.ndarray:
        # Random numbers are drawn in blocks (one fixed-size set per reading: normal,
        # uniform pick, uniform outlier), which is much cheaper than three calls per reading.
        if self._next >= len(self._draws):
            shape = (self._BLOCK, self._n)
            self._draws = np.stack(
                [self._rng.standard_normal(shape), self._rng.random(shape), self._rng.random(shape)], axis=1
            )
            self._next = 0
        row = self._draws[self._next]
        self._next += 1
        return row

    def apply(self, true_ranges: np.ndarray) -> np.ndarray:
        """Noisy readings for true ranges (one per sonar; +inf = nothing in range)."""
        gauss, pick, spike_value = self._take()
        true = np.asarray(true_ranges, dtype=float)
        # np.minimum/np.maximum rather than np.clip: same result, a third of the overhead.
        value = np.minimum(np.maximum(true + self._bias + self._sigma * gauss, self._min), self._max)
        if self._any_outliers:
            outlier = self._min + spike_value * (self._max - self._min)
            value = np.where(pick < self._dropout, math.inf,
                             np.where(pick < self._dropout + self._spike, outlier, value))
        # Clipping turned +inf into max_range: restore "no detection", then "too close".
        value[np.isinf(true)] = math.inf
        value[true < self._min] = -math.inf
        return value


class CompassNoise:
    """Compass readings: true heading + per-run bias + Gaussian noise, wrapped to [0, 360)."""

    def __init__(self, sigma_deg: float, bias_deg: float, rng: np.random.Generator) -> None:
        self.sigma_deg = sigma_deg
        self.bias_deg = bias_deg
        self._rng = rng

    def apply(self, true_heading_deg: float) -> float:
        """One reading."""
        return wrap_degrees(true_heading_deg + self.bias_deg + self.sigma_deg * float(self._rng.standard_normal()))
