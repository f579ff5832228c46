"""rob1a simulator: the lab robots (Rob1A, Pioneer P3-DX) in a 2D world of walls.

The core (everything but :mod:`rob1a_sim.node`) never imports rclpy.
"""

from rob1a_interfaces.config import ConfigError
from rob1a_sim.engine import NS_PER_S, Pose2D, Simulation, SimulationError, TickReadings
from rob1a_interfaces.heading import compass_to_yaw, wrap_degrees, wrap_pi, yaw_to_compass
from rob1a_interfaces.robot import RobotSpec, SonarSpec, load_robot
from rob1a_sim.scene import Scene, Wall, Waypoint, load_scene, parse_scene
from rob1a_sim.session import Note, SimSession
from rob1a_sim.tracks import CHALLENGES, TrackError, check_track, generate_track
from rob1a_sim.mazes import MazeError, check_maze, generate_maze
from rob1a_sim.scene_description import describe_scene
from rob1a_sim.start_check import check_start_clear

__all__ = [
    "CHALLENGES",
    "check_start_clear",
    "Note",
    "SimSession",
    "TrackError",
    "check_track",
    "generate_track",
    "MazeError",
    "check_maze",
    "generate_maze",
    "ConfigError",
    "NS_PER_S",
    "Pose2D",
    "RobotSpec",
    "Scene",
    "Simulation",
    "SimulationError",
    "SonarSpec",
    "TickReadings",
    "Wall",
    "Waypoint",
    "compass_to_yaw",
    "describe_scene",
    "load_robot",
    "load_scene",
    "parse_scene",
    "wrap_degrees",
    "wrap_pi",
    "yaw_to_compass",
]
