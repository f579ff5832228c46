"""Seeded sensor noise: Gaussian noise and bias, outliers (spikes) and dropouts.

Every model draws a fixed number of random numbers per reading, whatever the readings
are, so the random streams (and therefore whole runs) depend only on the seed.
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np

from rob1a_interfaces.robot import SonarSpec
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
        self._sigma = [float(s.noise.sigma) for s in sonars]
        self._bias = [float(s.noise.bias) for s in sonars]
        self._spike = [float(s.noise.spike_prob) for s in sonars]
        self._dropout = [float(s.noise.dropout_prob) for s in sonars]
        self._min = [float(s.min_range) for s in sonars]
        self._max = [float(s.max_range) for s in sonars]
        self._any_outliers = any(p > 0 for p in self._spike + self._dropout)
        self._draws: list = []
        self._next = 0

    def _take(self) -> list[list[float]]:
        # Random numbers are drawn in blocks (one fixed-size set per reading: normal,
        # uniform pick, uniform outlier), which is much cheaper than three calls per reading.
        if self._next >= len(self._draws):
            shape = (self._BLOCK, self._n)
            self._draws = np.stack(
                [self._rng.standard_normal(shape), self._rng.random(shape), self._rng.random(shape)], axis=1
            ).tolist()
            self._next = 0
        row = self._draws[self._next]
        self._next += 1
        return row

    def apply(self, true_ranges: Sequence[float]) -> list[float]:
        """Noisy readings for true ranges (one per sonar; +inf = nothing in range)."""
        gauss, pick, spike_value = self._take()
        # Plain floats, sonar by sonar: for a handful of sonars numpy's per-call cost is
        # most of the work; the arithmetic is the same IEEE doubles either way.
        out = []
        for i, true in enumerate(true_ranges):
            low = self._min[i]
            if true < low:
                out.append(-math.inf)           # too close
                continue
            if true == math.inf:
                out.append(math.inf)            # nothing in range
                continue
            high = self._max[i]
            value = min(max(true + self._bias[i] + self._sigma[i] * gauss[i], low), high)
            if self._any_outliers:
                p = pick[i]
                if p < self._dropout[i]:
                    value = math.inf
                elif p < self._dropout[i] + self._spike[i]:
                    value = low + spike_value[i] * (high - low)
            out.append(value)
        return out


class CompassNoise:
    """Compass readings: true heading + per-run bias + Gaussian noise, wrapped to [0, 360)."""

    _BLOCK = 256  # normal draws at once: the same stream as one call per reading, cheaper

    def __init__(self, sigma_deg: float, bias_deg: float, rng: np.random.Generator) -> None:
        self.sigma_deg = sigma_deg
        self.bias_deg = bias_deg
        self._rng = rng
        self._draws: list[float] = []

    def apply(self, true_heading_deg: float) -> float:
        """One reading."""
        if not self._draws:
            self._draws = self._rng.standard_normal(self._BLOCK).tolist()[::-1]
        return wrap_degrees(true_heading_deg + self.bias_deg + self.sigma_deg * self._draws.pop())
