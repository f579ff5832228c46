"""Checks of constructor parameters that raise :class:`FilterConfigError` naming the parameter."""

from __future__ import annotations

import math
import numbers
from typing import Sequence

from rob1a_filters.errors import FilterConfigError

__all__ = ["require_int", "require_real", "require_coefficients"]


def require_int(name: str, value: object, *, minimum: int) -> int:
    """``value`` as an int ``>= minimum``; bools and non-integral numbers are refused."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise FilterConfigError(f"{name}={value!r}: must be an integer >= {minimum}")
    if value < minimum:
        raise FilterConfigError(f"{name}={value!r}: must be an integer >= {minimum}")
    return int(value)


def require_real(name: str, value: object) -> float:
    """``value`` as a finite float; bools and non-numbers are refused."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise FilterConfigError(f"{name}={value!r}: must be a finite number")
    result = float(value)
    if not math.isfinite(result):
        raise FilterConfigError(f"{name}={value!r}: must be a finite number")
    return result


def require_coefficients(name: str, values: Sequence[float], *, allow_empty: bool) -> tuple[float, ...]:
    """A sequence of finite numbers as a tuple of floats."""
    if isinstance(values, (str, bytes)) or not hasattr(values, "__iter__"):
        raise FilterConfigError(f"{name}={values!r}: must be a sequence of numbers")
    items = list(values)
    if not items and not allow_empty:
        raise FilterConfigError(f"{name}={items!r}: needs at least one coefficient")
    result = []
    for value in items:
        if isinstance(value, bool) or not isinstance(value, numbers.Real) or not math.isfinite(float(value)):
            raise FilterConfigError(f"{name}={items!r}: coefficient {value!r} is not a finite number")
        result.append(float(value))
    return tuple(result)
