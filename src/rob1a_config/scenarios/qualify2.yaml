# Qualify 2 (handout): free direction, move to the corner, choose the turn side with the
# left and right sonars, turn, move to the finish and stop on it with the front sonar.
# Waypoints sit in the middle of the corridor's last square: front sonar 0.31 m.
name: qualify2
description: Free direction, move, choose the turn side, turn, move to the finish, stop.
robot: rob1a
period: 0.05
tasks:
  - free_direction: {using: odometry}
  - move: {until_front: 0.31, speed: 80, slow_down: 0.2}
  - turn_side: {angle_deg: 90}
  - move: {until_front: 0.31, speed: 80, slow_down: 0.2}
  - stop: {duration: 1.0}
