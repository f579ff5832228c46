"""The handout's Rob1A robot module: ``import rob1a_v02 as rob1a; rb = rob1a.Rob1A()``.

Provided by rob1a (the class lives in :mod:`rob1a_vrep.handout`): it talks to the run's
remote API server (``$ROB1A_VREP_ENDPOINT``, set by rob1a's launcher).
"""

from rob1a_vrep.handout import Rob1A, Rob1AError

__all__ = ["Rob1A", "Rob1AError"]
