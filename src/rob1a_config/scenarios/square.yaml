# A 1 m square on the basic scene, clockwise: four straight moves by odometry and four
# right turns by odometry. Whatever the battery level, the distances come from the ticks.
name: square
description: Drive a 1 m square clockwise (move by odometry, turn right 90 deg by odometry).
robot: rob1a
period: 0.05
tasks:
  - move: {distance: 1.0, speed: 60, name: side_1}
  - turn: {by_deg: 90, using: odometry, name: corner_1}
  - move: {distance: 1.0, speed: 60, name: side_2}
  - turn: {by_deg: 90, using: odometry, name: corner_2}
  - move: {distance: 1.0, speed: 60, name: side_3}
  - turn: {by_deg: 90, using: odometry, name: corner_3}
  - move: {distance: 1.0, speed: 60, name: side_4}
  - turn: {by_deg: 90, using: compass, name: corner_4}   # the last corner by compass
  - stop: {duration: 0.5}
