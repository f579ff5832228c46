# Lite (handout): a corridor of straight pieces with 4 to 6 right-angle turns, left or
# right, unknown in number; waypoints at the corner centres (green disk 0.12 m) and the
# finish in the dead end, width / 2 = 0.4 m from its end wall.
# Run with the lab run description (filters median:3, iir:0.6):
#   rob1a run --scenario lite --scene lite1
#
# Each round: drive to the corner, stopping where the front sonar reads 0.31 m (the
# reference point is then 0.4 m from the wall ahead: the corner centre), then turn 90
# deg to the side with more room (the open one: no detection). Before every task of a
# round the loop checks for the dead end at the finish: front, left and right all see a
# wall within 0.6 m (at a corner one side is open, > 1.5 m).
# - samples 20 (1 s of readings, standing still) and tolerance 0.015 m: the lite sonars
#   have sigma 0.04 m; an error of the averaged reading is driven by odometry (no
#   standing still settling after settling: the marks are lost after 5 s still).
# - grid_deg 90: each turn ends square with the start heading by the run's odometry, so
#   the errors of successive turns do not add up (the corridor drifts by < 2 cm).
name: lite
description: Repeat (move to the corner with the front sonar, turn to the free side) until the dead end, stop.
robot: rob1a
period: 0.05
tasks:
  - repeat:
      name: corners
      until: {dead_end: 0.6}
      max: 12
      tasks:
        - move: {until_front: 0.31, speed: 80, slow_down: 0.2, tolerance: 0.015, samples: 20}
        - turn_side: {angle_deg: 90, grid_deg: 90, tolerance_deg: 0.5}
  - stop: {duration: 1.0}
