"""Error types of the filter library."""

from __future__ import annotations
from rob1a_interfaces.errors import Rob1aError

__all__ = ["FilterConfigError", "FilterInputError"]


class FilterConfigError(Rob1aError, ValueError):
    """A filter, chain or chain spec was built with a bad parameter.

    Also a ``ValueError`` (docs/filters.md): the filter library is used in programs of
    their own, where a refused value is a ValueError as in numpy or the standard library.

    The message always names the parameter and the rejected value, e.g.
    ``"first-order IIR b0=1.5: must be in ]0, 1]"``.
    """


class FilterInputError(ValueError):
    """A reading that a filter cannot take (NaN or infinite).

    Linear and rank filters only take finite numbers: a single NaN would poison their memory
    for good. Put a :class:`~rob1a_filters.gate.NoDetectionGate` in front of a chain that may
    see "no detection" readings.
    """
