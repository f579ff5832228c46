"""Differential-drive kinematics: body velocity (v, omega) and wheel speeds.

Conventions (REP 103): ``v`` forward in m/s, ``omega`` counter-clockwise in rad/s, as in a
``geometry_msgs/Twist``. Wheel speeds are joint speeds in rad/s, or a percentage of the
robot's ``wheels.max_speed`` (100 % = full speed, as Rob1A's ``set_speed``).

    left  = (v - omega * track / 2) / radius
    right = (v + omega * track / 2) / radius
"""

from __future__ import annotations

from dataclasses import dataclass

from rob1a_interfaces.robot import RobotSpec, WheelSpec

__all__ = ["DiffDrive", "cap_pair"]


def cap_pair(left: float, right: float, limit: float) -> tuple[float, float]:
    """Scale both values by one factor so that neither exceeds ``limit`` in magnitude.

    Keeping the ratio keeps the path curvature: a capped turn is slower, not wider.
    """
    if limit < 0:
        raise ValueError(f"limit must be >= 0, got {limit!r}")
    largest = max(abs(left), abs(right))
    if largest <= limit or largest == 0.0:
        return left, right
    scale = limit / largest
    return left * scale, right * scale


@dataclass(frozen=True)
class DiffDrive:
    """Kinematics of one differential-drive robot."""

    radius: float
    track: float
    max_speed: float
    ticks_per_rev: int

    @classmethod
    def from_wheels(cls, wheels: WheelSpec) -> "DiffDrive":
        return cls(wheels.radius, wheels.track, wheels.max_speed, wheels.ticks_per_rev)

    @classmethod
    def from_robot(cls, robot: RobotSpec) -> "DiffDrive":
        return cls.from_wheels(robot.wheels)

    # --- units -----------------------------------------------------------------------
    def percent_to_rad_s(self, percent: float) -> float:
        """Wheel command in % of full speed -> joint speed in rad/s."""
        return percent / 100.0 * self.max_speed

    def rad_s_to_percent(self, rad_s: float) -> float:
        """Joint speed in rad/s -> % of full speed."""
        return rad_s / self.max_speed * 100.0

    @property
    def max_linear_speed(self) -> float:
        """Forward speed (m/s) with both wheels at 100 %."""
        return self.max_speed * self.radius

    # --- kinematics ------------------------------------------------------------------
    def wheel_speeds(self, v: float, omega: float) -> tuple[float, float]:
        """Inverse kinematics: (v m/s, omega rad/s) -> (left, right) rad/s, not capped."""
        half = omega * self.track / 2.0
        return (v - half) / self.radius, (v + half) / self.radius

    def body_velocity(self, left: float, right: float) -> tuple[float, float]:
        """Forward kinematics: (left, right) rad/s -> (v m/s, omega rad/s)."""
        vl, vr = left * self.radius, right * self.radius
        return (vl + vr) / 2.0, (vr - vl) / self.track

    def cap_wheel_speeds(self, left: float, right: float, limit: float | None = None) -> tuple[float, float]:
        """Cap wheel speeds (rad/s) to ``limit`` (default the robot's maximum), keeping their ratio."""
        return cap_pair(left, right, self.max_speed if limit is None else limit)

    def percent_to_twist(self, left_pct: float, right_pct: float) -> tuple[float, float]:
        """Wheel command in % -> (v, omega), after capping to +-100 % (ratio kept)."""
        left_pct, right_pct = cap_pair(left_pct, right_pct, 100.0)
        return self.body_velocity(self.percent_to_rad_s(left_pct), self.percent_to_rad_s(right_pct))

    def twist_to_percent(self, v: float, omega: float) -> tuple[float, float]:
        """(v, omega) -> wheel command in %, capped to +-100 % (ratio kept)."""
        left, right = self.wheel_speeds(v, omega)
        return cap_pair(self.rad_s_to_percent(left), self.rad_s_to_percent(right), 100.0)

    # --- odometry --------------------------------------------------------------------
    @property
    def metres_per_tick(self) -> float:
        """Wheel travel of one odometer tick."""
        return 2.0 * 3.141592653589793 * self.radius / self.ticks_per_rev

    def tick_motion(self, d_left_ticks: int, d_right_ticks: int) -> tuple[float, float]:
        """Motion from tick deltas: (distance of the axle centre m, heading change rad ccw)."""
        dl = d_left_ticks * self.metres_per_tick
        dr = d_right_ticks * self.metres_per_tick
        return (dl + dr) / 2.0, (dr - dl) / self.track
