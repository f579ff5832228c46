# Report 003's scenario as a task list (its Scenario.py): turn a random number of degrees
# (-112, drawn from seed 1), move until a wall is within 0.23 m, follow the wall cw for one
# loop, stop. The loop ends as the report's did: after 5 s, when the ground-truth position
# (simxGetObjectPosition) is within 7 cm of where the wall following started.
# Follower 'weighted', speed gain 7.5 (report 003's 'fast'): steering on the nearest front sonar
# (sqrt law), speed = gain x the weighted sum of the 8 front readings.
# `rob1a compare` writes the other variants (docs/p3dx.md).
# Made by rob1a_bringup.labs.compare.loop_scenario; run: rob1a run --scene p3dx_table2 --scenario this file
# (or --scene p3dx_arena, the 15 m^2 room)
name: p3dx_loop_weighted
description: 'Report 003 loop: turn -112 deg, move to 0.23 m of a wall, follow it
  cw for one loop (weighted, gain 7.5), stop'
robot: p3dx
period: 0.05
max_collisions: 0
tasks:
- turn: {by_deg: -112.0, speed: 15.0}
- move:
    until_front: 0.23
    sensors: [s0, s1, s2, s3, s4, s5, s6, s7]
    speed: 35.0
    safety_stop: 0.08
- wall_follow:
    side: left
    set_point: 0.23
    speed: 100.0
    speed_gain: 7.5
    speed_sonars: {s0: 0.01309, s1: 0.009599, s2: 0.008727, s3: 0.004363, s4: 0.004363,
      s5: 0.008727, s6: 0.009599, s7: 0.01309}
    speed_figure: weighted
    clip_wheels: true
    controller: {type: sqrt, kp: 83.33}
    sensing:
      mode: min
      sonars: [s0, s1, s2, s3, s4, s5, s6, s7]
    corner_turn: 0.35
    corner_pivot: true
    until:
      back_at_start: {radius: 0.07, after: 5.0, using: ground_truth}
    timeout: 450.0
- stop
