"""Feedback controllers for a scalar control error: bang-bang, P, square-root, PD and PID.

Each controller maps the control error (set point - measurement) to a correction,
limited to +-``delta_max`` (the handout's deltaSpeedMax), which a task adds to one wheel
and subtracts from the other. ``dt`` is the time since the previous update in seconds;
the derivative and the integral use it, so gains do not depend on the loop period.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Any, Mapping

__all__ = [
    "BangBang",
    "Controller",
    "CONTROLLER_FIELDS",
    "ControllerSpec",
    "PD",
    "PID",
    "Proportional",
    "SquareRoot",
    "clamp",
    "make_controller",
]


def clamp(value: float, low: float, high: float) -> float:
    """``value`` limited to [low, high]."""
    return low if value < low else high if value > high else value


class Controller(ABC):
    """A stateful error -> correction map, limited to +-``delta_max``."""

    def __init__(self, delta_max: float = math.inf) -> None:
        if not delta_max >= 0:
            raise ValueError(f"delta_max must be >= 0, got {delta_max!r}")
        self.delta_max = float(delta_max)

    def limit(self, value: float) -> float:
        return clamp(value, -self.delta_max, self.delta_max)

    @abstractmethod
    def update(self, error: float, dt: float) -> float:
        """Correction for this error; ``dt`` seconds since the previous update."""

    def reset(self) -> None:
        """Forget the history (derivative memory, integral)."""


class BangBang(Controller):
    """A constant correction whose sign follows the error: +delta or -delta.

    ``deadband``: within +-deadband the correction is 0 (the handout's controller has
    none, so it never stops correcting).
    """

    def __init__(self, delta: float, *, deadband: float = 0.0, delta_max: float = math.inf) -> None:
        super().__init__(delta_max)
        self.delta = float(delta)
        self.deadband = float(deadband)

    def update(self, error: float, dt: float) -> float:
        if abs(error) <= self.deadband and self.deadband > 0.0:
            return 0.0
        return self.limit(self.delta if error > 0 else -self.delta)


class Proportional(Controller):
    """correction = kp * error."""

    def __init__(self, kp: float, *, delta_max: float = math.inf) -> None:
        super().__init__(delta_max)
        self.kp = float(kp)

    def update(self, error: float, dt: float) -> float:
        return self.limit(self.kp * error)


class SquareRoot(Controller):
    """correction = kp * sign(error) * sqrt(|error|): report 003's steering law.

    Report 003 biased its wheels by the square root of the distance error (in m/s), so a
    small error already gets a firm correction and a large one a gentler-than-linear one.
    ``kp`` is in % per sqrt(metre): on the P3-DX (1.2 m/s = 100 %) the report's bare
    square root in m/s is ``kp = 100 / 1.2``.
    """

    def __init__(self, kp: float, *, delta_max: float = math.inf) -> None:
        super().__init__(delta_max)
        self.kp = float(kp)

    def update(self, error: float, dt: float) -> float:
        return self.limit(math.copysign(self.kp * math.sqrt(abs(error)), error))


class PD(Controller):
    """correction = kp * error + kd * d(error)/dt.

    On the first update there is no previous error, so the derivative is skipped (the
    handout's ``derivOk`` flag); :meth:`reset` brings that back.
    """

    def __init__(self, kp: float, kd: float, *, delta_max: float = math.inf) -> None:
        super().__init__(delta_max)
        self.kp = float(kp)
        self.kd = float(kd)
        self._last_error: float | None = None
        self.last_derivative = 0.0

    def derivative(self, error: float, dt: float) -> float:
        if self._last_error is None or dt <= 0:
            self.last_derivative = 0.0
        else:
            self.last_derivative = (error - self._last_error) / dt
        self._last_error = error
        return self.last_derivative

    def update(self, error: float, dt: float) -> float:
        return self.limit(self.kp * error + self.kd * self.derivative(error, dt))

    def reset(self) -> None:
        self._last_error = None
        self.last_derivative = 0.0


class PID(PD):
    """correction = kp * error + ki * integral + kd * derivative, with anti-windup.

    The integral of the error is clamped to +-``integral_max`` (error x seconds), and it
    does not grow further in the direction of an output already saturated at
    ``delta_max`` (conditional integration), so a long saturation cannot wind it up.
    """

    def __init__(
        self,
        kp: float,
        ki: float,
        kd: float,
        *,
        integral_max: float = math.inf,
        delta_max: float = math.inf,
    ) -> None:
        super().__init__(kp, kd, delta_max=delta_max)
        self.ki = float(ki)
        if not integral_max >= 0:
            raise ValueError(f"integral_max must be >= 0, got {integral_max!r}")
        self.integral_max = float(integral_max)
        self.integral = 0.0

    def update(self, error: float, dt: float) -> float:
        derivative = self.derivative(error, dt)
        candidate = clamp(self.integral + error * max(dt, 0.0), -self.integral_max, self.integral_max)
        raw = self.kp * error + self.ki * candidate + self.kd * derivative
        saturated_same_way = abs(raw) > self.delta_max and (raw > 0) == (error > 0)
        if not saturated_same_way or abs(candidate) < abs(self.integral):
            self.integral = candidate
        return self.limit(self.kp * error + self.ki * self.integral + self.kd * derivative)

    def reset(self) -> None:
        super().reset()
        self.integral = 0.0


@dataclass(frozen=True)
class ControllerSpec:
    """Validated controller settings as written in a scenario (see docs/control.md)."""

    type: str                       # "bang_bang", "p", "sqrt", "pd" or "pid"
    kp: float = 0.0
    ki: float = 0.0
    kd: float = 0.0
    delta: float = 0.0              # bang-bang correction
    deadband: float = 0.0           # bang-bang
    delta_max: float = math.inf     # limit of the correction (% of full speed)
    integral_max: float = math.inf  # PID anti-windup clamp (error x s)

    def build(self) -> Controller:
        return make_controller(self)


CONTROLLER_FIELDS: Mapping[str, tuple[str, ...]] = {
    "bang_bang": ("delta", "deadband", "delta_max"),
    "p": ("kp", "delta_max"),
    "sqrt": ("kp", "delta_max"),
    "pd": ("kp", "kd", "delta_max"),
    "pid": ("kp", "ki", "kd", "integral_max", "delta_max"),
}
"""Fields each controller type accepts in a scenario (besides ``type``)."""


def make_controller(spec: ControllerSpec | Mapping[str, Any]) -> Controller:
    """A fresh controller from a spec (or a mapping with the same fields)."""
    if not isinstance(spec, ControllerSpec):
        spec = ControllerSpec(**dict(spec))
    if spec.type == "bang_bang":
        return BangBang(spec.delta, deadband=spec.deadband, delta_max=spec.delta_max)
    if spec.type == "p":
        return Proportional(spec.kp, delta_max=spec.delta_max)
    if spec.type == "sqrt":
        return SquareRoot(spec.kp, delta_max=spec.delta_max)
    if spec.type == "pd":
        return PD(spec.kp, spec.kd, delta_max=spec.delta_max)
    if spec.type == "pid":
        return PID(spec.kp, spec.ki, spec.kd, integral_max=spec.integral_max, delta_max=spec.delta_max)
    raise ValueError(f"unknown controller type {spec.type!r}")
