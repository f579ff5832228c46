"""The legacy remote API's constants (``import simConst``), as in CoppeliaSim."""

from rob1a_vrep.legacy_const import *  # noqa: F401,F403
