"""rob1a from Python: one lab run as a function, and helpers for tests of your own controllers.

``rob1a.run(scene="lite1", scenario="lite", seed=3)`` runs what ``rob1a run --scene lite1
--scenario lite --seed 3`` runs and returns an :class:`Outcome` (result, marks, figures,
trajectory, run log); bad input raises :class:`RunError`;
:func:`write_track` writes a new track made from a seed. :mod:`rob1a.testing` holds the
assertion helpers, and installing rob1a registers its pytest plugin (fixtures for an
isolated ROS domain, a sim, the whole stack, a lockstep driver): see docs/testing.md.
"""

from rob1a_bringup.api import LogEntry, Marks, Outcome, Pose, RunError, Waypoint, run, write_track
from rob1a_interfaces.errors import Rob1aError

__all__ = ["LogEntry", "Marks", "Outcome", "Pose", "Rob1aError", "RunError", "Waypoint", "run", "write_track"]
