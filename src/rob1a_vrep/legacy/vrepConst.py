"""The legacy remote API's constants (``import vrepConst``), as in V-REP 3."""

from rob1a_vrep.legacy_const import *  # noqa: F401,F403
