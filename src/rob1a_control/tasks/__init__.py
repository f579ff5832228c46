"""Tasks: the states of a scenario's state machine (turn, move, stop, wall follow, ...)."""

from rob1a_control.tasks.base import StillnessDetector, Task, TaskResult, TaskStep, dead_end_ranges
from rob1a_control.tasks.explore import FreeDirection, TurnSide, Wander, choose_free_direction
from rob1a_control.tasks.maze_explore import CircularErrorBuffer, MazeExplore
from rob1a_control.tasks.move import Move
from rob1a_control.tasks.repeat import Repeat
from rob1a_control.tasks.stop import Stop
from rob1a_control.tasks.subsumption import LayerOutput, Subsumption
from rob1a_control.tasks.turn import Turn
from rob1a_control.tasks.wall_follow import ErrorStats, WallFollow, WallMeasurement

TASK_TYPES: dict[str, type[Task]] = {
    cls.kind: cls for cls in (Turn, Move, Stop, WallFollow, FreeDirection, TurnSide, Wander, Repeat, MazeExplore, Subsumption)
}
"""Task classes by their scenario name."""

__all__ = [
    "CircularErrorBuffer",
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
