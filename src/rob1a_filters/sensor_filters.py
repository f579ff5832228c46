"""The filter of one sensor as the node uses it: a no-detection gate in front of a chain."""

from __future__ import annotations

import math
import re
from typing import Sequence

from rob1a_filters.bias import BiasEstimator
from rob1a_filters.chain import FilterChain
from rob1a_filters.chain_spec import ChainSpec
from rob1a_filters.errors import FilterConfigError
from rob1a_filters.gate import NoDetectionGate

__all__ = ["SensorFilter", "validate_sensor_names"]

_NAME = re.compile(r"^[A-Za-z][A-Za-z0-9_]*$")


def validate_sensor_names(names: Sequence[str]) -> list[str]:
    """Check sonar names (each one topic token, no duplicates); return them as a list."""
    result = list(names)
    for name in result:
        if not isinstance(name, str) or not _NAME.match(name):
            raise FilterConfigError(
                f"sonar name {name!r}: must start with a letter and hold only letters, digits and '_'"
            )
    duplicates = sorted({n for n in result if result.count(n) > 1})
    if duplicates:
        raise FilterConfigError(f"sonar names {result!r}: {', '.join(duplicates)} listed twice")
    return result


class SensorFilter:
    """One sensor's own filter: ``NoDetectionGate(spec.build())``.

    :meth:`for_range` suits a sonar (``+inf``, NaN and ``<= 0`` readings are "no detection",
    answered ``+inf``; ``-inf`` "too close" is passed on); :meth:`for_heading` suits the
    compass in degrees (an angle chain; only NaN and infinities are dropped, answered NaN).
    """

    def __init__(self, spec: ChainSpec, gate: NoDetectionGate, chain: FilterChain) -> None:
        self.spec = spec
        self.gate = gate
        self.chain = chain
        self._reported: set[int] = set()

    @classmethod
    def for_range(cls, spec: ChainSpec, *, reset_after: int = 1) -> "SensorFilter":
        """A sonar filter from ``spec``; the chain is reset after ``reset_after`` dropped readings."""
        chain = spec.build()
        return cls(spec, NoDetectionGate(chain, reset_after=reset_after), chain)

    @classmethod
    def for_heading(cls, spec: ChainSpec) -> "SensorFilter":
        """A compass filter from ``spec`` (which must be angular)."""
        if not spec.angular:
            raise FilterConfigError(f"heading chain spec {spec}: must be parsed with angular=True")
        chain = spec.build()
        gate = NoDetectionGate(chain, nonpositive_is_no_detection=False, no_detection_value=math.nan)
        return cls(spec, gate, chain)

    def update(self, x: float) -> float:
        """Filter one reading."""
        return self.gate.update(x)

    def reset(self) -> None:
        """Forget the past readings."""
        self.gate.reset()

    @property
    def warmed_up(self) -> bool:
        """True once every stage of the chain is warmed up."""
        return self.gate.warmed_up

    @property
    def bias_pending(self) -> bool:
        """True while a bias stage has not been reported by :meth:`new_bias_estimates`."""
        return len(self._reported) < len(self.chain.bias_estimators)

    def new_bias_estimates(self) -> list[BiasEstimator]:
        """Bias stages whose estimate became ready since the last call (each reported once)."""
        estimators = self.chain.bias_estimators
        if not estimators or len(self._reported) == len(estimators):
            return []
        fresh = []
        for stage in estimators:
            if stage.warmed_up and id(stage) not in self._reported:
                self._reported.add(id(stage))
                fresh.append(stage)
        return fresh
