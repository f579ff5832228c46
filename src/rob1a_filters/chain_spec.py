"""The text form of a filter chain used by the node parameters: ``["median:5", "iir:0.6"]``.

Each item is ``kind:arguments``; the stages are applied in the order given.

=========================== ===================================================
``ma:<order>``              moving average of order N >= 0 (N + 1 readings)
``iir:<b0>``                first-order IIR low-pass, b0 in ]0, 1]
``fir:<b0>,<b1>,...``       general FIR with the given coefficients
``median:<window>``         median over an odd window 2M + 1 >= 1
``bias:<samples>``          report the mean of the first readings (pass-through)
``bias:<samples>:<ref>``    estimate the bias against the known value ``ref``
                            and subtract it from the readings
=========================== ===================================================

``ma:0`` (or ``iir:1``) passes readings through unchanged.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Sequence

from rob1a_filters.bias import BiasEstimator
from rob1a_filters.chain import FilterChain
from rob1a_filters.errors import FilterConfigError
from rob1a_filters.linear import FIRFilter, FirstOrderIIR, MovingAverage
from rob1a_filters.median import MedianFilter
from rob1a_filters.scalar_filter import ScalarFilter

__all__ = ["ChainSpec", "StageSpec", "parse_chain_spec", "STAGE_SYNTAX"]

STAGE_SYNTAX: dict[str, str] = {
    "bias": "bias:<samples>[:<reference>]",
    "fir": "fir:<b0>,<b1>,...",
    "iir": "iir:<b0>",
    "ma": "ma:<order>",
    "median": "median:<window>",
}
"""The stage kinds and their syntax."""


def _int(text: str, what: str) -> int:
    try:
        return int(text.strip())
    except ValueError:
        raise FilterConfigError(f"{what} {text.strip()!r} is not an integer") from None


def _float(text: str, what: str) -> float:
    try:
        return float(text.strip())
    except ValueError:
        raise FilterConfigError(f"{what} {text.strip()!r} is not a number") from None


def _args(kind: str, rest: str, count: tuple[int, int]) -> list[str]:
    parts = rest.split(":") if rest.strip() else []
    low, high = count
    if not low <= len(parts) <= high:
        raise FilterConfigError(f"expected {STAGE_SYNTAX[kind]!r}")
    return parts


def _build_ma(rest: str, angular: bool) -> Callable[[], ScalarFilter]:
    (order,) = _args("ma", rest, (1, 1))
    value = _int(order, "order")
    MovingAverage(value)
    return lambda: MovingAverage(value)


def _build_iir(rest: str, angular: bool) -> Callable[[], ScalarFilter]:
    (b0,) = _args("iir", rest, (1, 1))
    value = _float(b0, "b0")
    FirstOrderIIR(value)
    return lambda: FirstOrderIIR(value)


def _build_fir(rest: str, angular: bool) -> Callable[[], ScalarFilter]:
    (coefficients,) = _args("fir", rest, (1, 1))
    values = [_float(c, "coefficient") for c in coefficients.split(",")]
    FIRFilter(values)
    return lambda: FIRFilter(values)


def _build_median(rest: str, angular: bool) -> Callable[[], ScalarFilter]:
    (window,) = _args("median", rest, (1, 1))
    value = _int(window, "window")
    MedianFilter(value)
    return lambda: MedianFilter(value)


def _build_bias(rest: str, angular: bool) -> Callable[[], ScalarFilter]:
    parts = _args("bias", rest, (1, 2))
    samples = _int(parts[0], "samples")
    reference = _float(parts[1], "reference") if len(parts) == 2 else None
    BiasEstimator(samples, reference, angular=angular)
    return lambda: BiasEstimator(samples, reference, angular=angular)


_BUILDERS: dict[str, Callable[[str, bool], Callable[[], ScalarFilter]]] = {
    "bias": _build_bias,
    "fir": _build_fir,
    "iir": _build_iir,
    "ma": _build_ma,
    "median": _build_median,
}


@dataclass(frozen=True)
class StageSpec:
    """One validated stage of a chain spec; :meth:`build` makes a fresh filter."""

    text: str
    kind: str
    _factory: Callable[[], ScalarFilter]

    def build(self) -> ScalarFilter:
        """A new filter instance of this stage."""
        return self._factory()


@dataclass(frozen=True)
class ChainSpec:
    """A validated chain spec; :meth:`build` makes a fresh, independent chain each call.

    The node builds one chain per sonar from the same spec: filters must never be shared
    between sensors.
    """

    stages: tuple[StageSpec, ...]
    angular: bool = False

    @property
    def items(self) -> list[str]:
        """The spec as a list of normalised stage strings."""
        return [stage.text for stage in self.stages]

    def build(self) -> FilterChain:
        """A new FilterChain of new filters."""
        return FilterChain([stage.build() for stage in self.stages], angular=self.angular)

    def __str__(self) -> str:
        return str(self.items)


def parse_chain_spec(items: Sequence[str], *, angular: bool = False) -> ChainSpec:
    """Parse a list of stage strings such as ``["median:5", "iir:0.6"]``.

    ``angular`` makes the chain an angle chain (compass degrees). Raises
    :class:`FilterConfigError` naming the spec and the bad item.
    """
    if isinstance(items, (str, bytes)) or not isinstance(items, Sequence):
        raise FilterConfigError(
            f"chain spec {items!r}: must be a list of strings such as ['median:3', 'iir:0.6']"
        )
    spec_text = repr(list(items))
    if not items:
        raise FilterConfigError(
            f"chain spec {spec_text}: empty; give at least one stage, e.g. ['ma:0'] to pass readings through"
        )
    stages = []
    for item in items:
        if not isinstance(item, str):
            raise FilterConfigError(f"chain spec {spec_text} item {item!r}: must be a string like 'iir:0.6'")
        text = item.strip()
        kind, _, rest = text.partition(":")
        kind = kind.strip().lower()
        builder = _BUILDERS.get(kind)
        if builder is None:
            raise FilterConfigError(
                f"chain spec {spec_text} item {item!r}: unknown filter kind {kind!r} "
                f"(known: {', '.join(sorted(_BUILDERS))})"
            )
        try:
            factory = builder(rest, angular)
        except FilterConfigError as exc:
            raise FilterConfigError(f"chain spec {spec_text} item {item!r}: {exc}") from None
        normalised = kind + ":" + ":".join(p.strip() for p in rest.split(":"))
        stages.append(StageSpec(text=normalised, kind=kind, _factory=factory))
    return ChainSpec(stages=tuple(stages), angular=angular)
