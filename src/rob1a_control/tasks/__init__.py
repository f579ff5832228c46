"""Tasks: the states of a scenario's state machine (turn, move, stop, wall follow, ...).

Each task class registers itself with its scenario fields (:mod:`.registry`); importing
this package imports every task module, in the order the docs and the error messages
list the tasks.
"""

from rob1a_control.tasks.base import StillnessDetector, Task, TaskResult, TaskStep, dead_end_ranges
from rob1a_control.tasks.registry import TASKS
from rob1a_control.tasks.turn import Turn
from rob1a_control.tasks.move import Move
from rob1a_control.tasks.stop import Stop
from rob1a_control.tasks.wall_follow import (BackAtStart, CornerTurn, ErrorStats, SpeedLaw, WallEnd, WallFollow,
                                             WallMeasurement, WallSensing)
from rob1a_control.tasks.explore import FreeDirection, TurnSide, Wander, choose_free_direction
from rob1a_control.tasks.maze_explore import CircularErrorBuffer, MazeExplore
from rob1a_control.tasks.subsumption import LayerOutput, Subsumption
from rob1a_control.tasks.repeat import Repeat

TASK_TYPES: dict[str, type[Task]] = TASKS
"""Task classes by their scenario name (the registry, filled as the modules above register)."""

__all__ = [
    "BackAtStart",
    "CircularErrorBuffer",
    "CornerTurn",
    "SpeedLaw",
    "WallEnd",
    "WallSensing",
    "LayerOutput",
    "MazeExplore",
    "Subsumption",
    "ErrorStats",
    "FreeDirection",
    "Move",
    "Repeat",
    "StillnessDetector",
    "Stop",
    "TASK_TYPES",
    "Task",
    "TaskResult",
    "TaskStep",
    "Turn",
    "TurnSide",
    "Wander",
    "WallFollow",
    "WallMeasurement",
    "choose_free_direction",
    "dead_end_ranges",
]
