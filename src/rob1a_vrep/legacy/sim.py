"""The legacy remote API module ``sim`` for programs that rob1a runs (``import sim``).

Shipped by rob1a (``rob1a vrep-files DIR`` copies it next to a program); the functions,
constants, return codes and operation modes are those of the real module, served by
rob1a's remote API server. See rob1a's docs/vrep.md.
"""

from rob1a_vrep.legacy_const import *  # noqa: F401,F403
from rob1a_vrep.legacy_api import *  # noqa: F401,F403


def __getattr__(name: str) -> object:
    """A simx function rob1a does not implement: an AttributeError naming it."""
    from rob1a_vrep.legacy_api import no_such_function

    raise no_such_function('sim', name)
