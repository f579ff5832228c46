"""Stop the wheels, optionally for a duration.

State machine::

    stopping --duration elapsed and (robot still or not wait_still)--> SUCCEEDED
"""

from __future__ import annotations

from rob1a_control.observation import STOP, Observation
from rob1a_interfaces.robot import RobotSpec
from rob1a_control.tasks.base import StillnessDetector, Task, TaskStep
from rob1a_control.tasks.registry import register_task
from rob1a_control.tasks.schema import Boolean, Number, Param

__all__ = ["Stop"]


@register_task
class Stop(Task):
    """Command zero speed for ``duration`` seconds (0 = until the robot stands still)."""

    kind = "stop"
    default_timeout = 30.0
    timeout_shown = "max(30, duration + 10)"
    params = (
        Param("duration", Number(minimum=0.0), "seconds of zero command"),
        Param("wait_still", Boolean(), "also wait until the ticks stop changing"),
        Param("settle_time", Number(minimum=0.0), "seconds without tick change that count as still"),
    )

    def __init__(
        self,
        robot: RobotSpec,
        *,
        duration: float = 0.0,
        wait_still: bool = True,
        settle_time: float = 0.1,
        timeout: float | None = None,
        name: str | None = None,
    ) -> None:
        if timeout is None:
            timeout = max(self.default_timeout, duration + 10.0)
        super().__init__(robot, timeout=timeout, name=name)
        self.duration = duration
        self.wait_still = wait_still
        self._still = StillnessDetector(settle_time)

    def on_start(self, obs: Observation) -> None:
        self.state = "stopping"

    def update(self, obs: Observation) -> TaskStep:
        still = self._still.update(obs)
        if self.elapsed(obs) >= self.duration - 1e-9 and (still or not self.wait_still):
            return self.succeed(f"stopped for {self.elapsed(obs):.2f} s")
        return self.running(STOP)
