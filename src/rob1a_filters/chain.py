"""A chain of filters applied one after the other, with an angle mode for the compass."""

from __future__ import annotations

from typing import Iterable

from rob1a_filters.angles import wrap_degrees, wrap_degrees_signed
from rob1a_filters.bias import BiasEstimator
from rob1a_filters.errors import FilterConfigError
from rob1a_filters.scalar_filter import ScalarFilter

__all__ = ["FilterChain"]


class FilterChain(ScalarFilter):
    """Stages applied in order: the output of one is the input of the next.

    E.g. ``FilterChain([MedianFilter(3), FirstOrderIIR(0.6)])`` removes spikes, then smooths.

    ``angular=True`` is for angles in degrees such as the compass (0-360): each reading is
    first unwrapped next to the previous one (359 after 1 becomes -1), so every stage sees a
    continuous signal, and the chain output is wrapped back to [0, 360). Filtering 359 and 1
    thus gives 0, not 180, whatever the stages (FIR, IIR, median, bias).

    When a :class:`BiasEstimator` stage finishes its estimate, the stages after it are reset,
    so they restart from the corrected readings instead of converging from uncorrected ones.
    """

    def __init__(self, stages: Iterable[ScalarFilter], *, angular: bool = False) -> None:
        items = tuple(stages)
        if not items:
            raise FilterConfigError(
                "chain stages=[]: a filter chain needs at least one stage "
                "(MovingAverage(0) passes readings through)"
            )
        for stage in items:
            if not isinstance(stage, ScalarFilter):
                raise FilterConfigError(f"chain stage={stage!r}: must be a ScalarFilter")
        self._stages = items
        self._angular = bool(angular)
        self._estimators = tuple(s for s in items if isinstance(s, BiasEstimator))
        self._last_input: float | None = None

    @property
    def stages(self) -> tuple[ScalarFilter, ...]:
        """The stages, in the order they are applied."""
        return self._stages

    @property
    def angular(self) -> bool:
        """True when readings are angles in degrees (unwrapped in, wrapped to [0, 360) out)."""
        return self._angular

    @property
    def bias_estimators(self) -> tuple[BiasEstimator, ...]:
        """The chain's bias stages (to read their estimates)."""
        return self._estimators

    def update(self, x: float) -> float:
        value = self._finite(x, "FilterChain")
        if self._angular:
            if self._last_input is None:
                value = wrap_degrees(value)
            else:
                value = self._last_input + wrap_degrees_signed(value - self._last_input)
            self._last_input = value
        if not self._estimators or all(e.warmed_up for e in self._estimators):
            for stage in self._stages:  # the usual case, once every bias is known
                value = stage.update(value)
        else:
            for i, stage in enumerate(self._stages):
                estimating = isinstance(stage, BiasEstimator) and not stage.warmed_up
                value = stage.update(value)
                if estimating and stage.warmed_up:
                    # the bias just became known: what follows saw uncorrected readings so far
                    for later in self._stages[i + 1:]:
                        later.reset()
        return wrap_degrees(value) if self._angular else value

    def reset(self) -> None:
        self._last_input = None
        for stage in self._stages:
            stage.reset()

    @property
    def warmed_up(self) -> bool:
        """True once every stage is warmed up."""
        return all(stage.warmed_up for stage in self._stages)

    def __len__(self) -> int:
        return len(self._stages)

    def __repr__(self) -> str:
        return f"FilterChain({list(self._stages)!r}, angular={self._angular})"
