"""rob1a mapping (report 001): sonar hits into world points and an occupancy grid.

Pure core (no rclpy): :mod:`rob1a_mapping.hits` turns each sonar detection into a world
point from the robot's pose and the sonar's mount and angle (CSV and scatter plot);
:mod:`rob1a_mapping.grid` keeps a log-odds occupancy grid updated along each sonar cone;
:mod:`rob1a_mapping.score` scores a grid against a scene's true walls. The thin
:mod:`rob1a_mapping.node` (MapperNode, ``rob1a-mapper``) publishes ``nav_msgs/OccupancyGrid``.
"""

from rob1a_mapping.grid import GridSpec, OccupancyGrid
from rob1a_mapping.hits import SonarHit, plot_hits, sonar_hits, write_hits_csv
from rob1a_mapping.score import MapScore, score_map

__all__ = ["GridSpec", "MapScore", "OccupancyGrid", "SonarHit", "plot_hits", "score_map", "sonar_hits",
           "write_hits_csv"]
