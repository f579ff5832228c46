"""The handout's ``Rob1A`` class (``import rob1a_v02 as rob1a; rb = rob1a.Rob1A()``).

Speeds in % of full wheel speed (-100..100), odometers in whole ticks (200 per wheel
turn), sonars in metres with 0 for "nothing within range" (1.5 m), the compass in
degrees 0..360 (0 = North, clockwise). It talks to the run's remote API server through
the process's :class:`rob1a_vrep.client.Session`; sensor reads count as polls, so a loop
that only reads still lets the simulation advance (see :mod:`rob1a_vrep.sim_time`).
"""

from __future__ import annotations

import math
from typing import Any, Iterable

from rob1a_interfaces.errors import Rob1aError
from rob1a_vrep.client import get_session

__all__ = ["Rob1A", "Rob1AError"]

_CONNECT_TIMEOUT_S = 10.0
_READINGS = ("rob1a.readings",)


class Rob1AError(Rob1aError, ValueError):
    """A call the robot cannot do (speed out of range, unknown sonar, no compass).

    Also a ``ValueError``, as the handout's class raises it: lab programs catch it that way
    (docs/vrep.md)."""


class Rob1A:
    """The lab robot, as the handout's ``rob1a_v02.Rob1A``."""

    def __init__(self, endpoint: str | None = None) -> None:
        self._session = get_session(endpoint)
        info = self._session.client.call_raw("rob1a.robot", [], timeout_s=_CONNECT_TIMEOUT_S)[0]
        self._sonars: tuple[str, ...] = tuple(info["sonars"])
        self._min_range = float(info.get("sonar_min_range", 0.0))
        self._has_compass = bool(info["has_compass"])
        # the readings travel with every step (one round trip per tick)
        self._session.streams[_READINGS] = ["rob1a.readings", []]

    def _now(self) -> dict[str, Any]:
        session = self._session
        session.poll()
        cached = session.stored(_READINGS)
        if cached is None or cached[0] != session.generation:
            session.refresh_streams()
            cached = session.stored(_READINGS)
            if cached is None:
                raise Rob1AError("the run's answer to a step had no readings")
        return cached[2]

    @staticmethod
    def _check_speed(value: Any, wheel: str) -> float:
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise Rob1AError(f"set_speed: {wheel} speed must be a number from -100 to 100, got {value!r}")
        if not -100 <= value <= 100:
            raise Rob1AError(f"set_speed: {wheel} speed must be from -100 to 100 (%), got {value!r}")
        return float(value)

    def set_speed(self, left: float, right: float) -> None:
        """Wheel speeds in % of full speed, -100..100 (applied from the next tick)."""
        l_pct, r_pct = self._check_speed(left, "left"), self._check_speed(right, "right")
        # queued: it goes with the next round trip (a sleep, a read), before the next step
        self._session.pending.append(["rob1a.setSpeedPercent", [l_pct, r_pct]])

    def stop(self) -> None:
        """Both wheels to 0."""
        self.set_speed(0, 0)

    def get_odometers(self) -> tuple[int, int]:
        """(left, right) wheel ticks since the start (200 per turn, down when going back)."""
        left, right = self._now()["ticks"]
        return int(left), int(right)

    def _sonar(self, readings: dict[str, Any], name: str) -> float:
        if name not in self._sonars:
            raise Rob1AError(f"unknown sonar {name!r}: the sonars are {', '.join(self._sonars)}")
        value = float(readings["sonars"][name])
        if value == math.inf or math.isnan(value):
            return 0.0
        return self._min_range if value == -math.inf else value

    def get_sonar(self, name: str) -> float:
        """Distance in metres from sonar ``name`` (front, back, left, right); 0 = nothing in range."""
        return self._sonar(self._now(), name)

    def get_multiple_sonars(self, names: Iterable[str]) -> list[float]:
        """Several sonars from the same reading."""
        readings = self._now()
        return [self._sonar(readings, name) for name in names]

    def get_heading(self) -> float:
        """Compass heading in degrees, 0..360 (0 = North, 90 = East); biased and noisy."""
        if not self._has_compass:
            raise Rob1AError("get_heading: this robot has no compass")
        value = self._now()["heading_deg"]
        return float(value) % 360.0
