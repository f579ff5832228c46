# Qualify 1 (handout): find the free direction with the 4 sonars, turn to face it, drive
# along the corridor and stop on the finish waypoint using the front sonar. The lab
# tracks have 0.85 m corridors (wall centre lines) and the finish in the middle of the
# last square: 0.425 m from the end wall's centre line, 0.4 m from its face. The robot's
# centre is there when the front sonar (0.09 m ahead of the axle) reads 0.31 m.
name: qualify1
description: Free direction, turn, move to the finish, stop on it with the front sonar.
robot: rob1a
period: 0.05
tasks:
  - free_direction: {using: odometry}
  - move: {until_front: 0.31, speed: 80, slow_down: 0.2}
  - stop: {duration: 1.0}
