"""rob1a control: timed loop, kinematics, controllers, tasks and scenarios (pure Python), and ControlNode.

Nothing here imports rclpy except :mod:`rob1a_control.node`; the same core serves the ROS
node, the batch tools and the tests.
"""

from rob1a_control.angles import (
    circular_mean_deg,
    compass_from_yaw,
    heading_error_deg,
    wrap_180,
    wrap_360,
    yaw_from_compass,
)
from rob1a_control.controllers import PD, PID, BangBang, Controller, ControllerSpec, Proportional, make_controller
from rob1a_control.errors import ControlError, ScenarioError
from rob1a_control.kinematics import DiffDrive, cap_pair
from rob1a_control.observation import Observation, WheelCommand
from rob1a_control.odometry import OdometryTracker
from rob1a_control.outcome import RunOutcome, judge_collisions
from rob1a_control.realtime_pacing import RealtimeSchedule
from rob1a_control.runner import RunnerStep, ScenarioResult, ScenarioRunner, TaskReport
from rob1a_control.scenario import Scenario, TaskSpec, build_tasks, load_scenario, parse_scenario
from rob1a_control.tasks import (
    TASK_TYPES,
    FreeDirection,
    Move,
    Repeat,
    Stop,
    Task,
    TaskResult,
    TaskStep,
    Turn,
    TurnSide,
    Wander,
    WallFollow,
)
from rob1a_control.timed_loop import IterationReport, LoopStats, TimedLoop

__all__ = [
    "BangBang",
    "ControlError",
    "Controller",
    "ControllerSpec",
    "DiffDrive",
    "FreeDirection",
    "IterationReport",
    "LoopStats",
    "Move",
    "Observation",
    "OdometryTracker",
    "PD",
    "PID",
    "Proportional",
    "RealtimeSchedule",
    "RunOutcome",
    "Repeat",
    "RunnerStep",
    "Scenario",
    "ScenarioError",
    "ScenarioResult",
    "ScenarioRunner",
    "Stop",
    "TASK_TYPES",
    "Task",
    "TaskReport",
    "TaskResult",
    "TaskSpec",
    "TaskStep",
    "TimedLoop",
    "Turn",
    "TurnSide",
    "Wander",
    "WallFollow",
    "WheelCommand",
    "build_tasks",
    "cap_pair",
    "circular_mean_deg",
    "compass_from_yaw",
    "heading_error_deg",
    "judge_collisions",
    "load_scenario",
    "make_controller",
    "parse_scenario",
    "wrap_180",
    "wrap_360",
    "yaw_from_compass",
]
