# The qualify tasks on any track: face the free direction, drive to the wall ahead, choose
# the turn side with the left and right sonars, drive to the next wall.
name: find_free_direction
description: Face the free direction, move to 0.4 m of a wall, turn to the side with more room, move again.
robot: rob1a
period: 0.05
tasks:
  - free_direction: {using: odometry}
  - move: {until_front: 0.4, speed: 70}
  - turn_side: {angle_deg: 90, prefer: right}
  - move: {until_front: 0.4, speed: 70}
  - stop: {duration: 1.0}
