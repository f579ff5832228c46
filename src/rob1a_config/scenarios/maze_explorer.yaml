# Report 002's maze explorer on the P3-DX: a two-state machine (corridor / turn), right
# hand on the wall, cell by cell (the mazes' 1.2 m grid); in the corridor a wall-distance
# controller whose integral term is the sum of a circular buffer of the last 4 errors;
# a U-turn in dead ends. Ends outside the maze (no wall within sonar range ahead).
#   rob1a run --scene maze1 --scenario maze_explorer
name: maze_explorer
description: Report 002 - right-hand maze explorer (corridor / turn, circular-buffer integral, dead-end U-turn) to the exit.
robot: p3dx
period: 0.05
max_collisions: 0
tasks:
  - maze_explore: {cell: 1.2, speed: 35, turn_speed: 20, buffer: 4, kp: 40, ki: 8, timeout: 900}
  - stop
