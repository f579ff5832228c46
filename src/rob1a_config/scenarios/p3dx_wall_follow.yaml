# The P3-DX wall follower of report 003 as a task list: wander with a random (seeded)
# bearing until a wall is 0.5 m ahead, turn to the side with more room, follow the wall on
# the nearer side with the weighted front sonars (report 003's weights) and a PID
# controller, then stop after 15 m.
name: p3dx_wall_follow
description: Wander, turn, weighted multi-sensor PID wall following for 15 m, stop.
robot: p3dx
period: 0.05
tasks:
  - wander: {seed: 3, max_turn_deg: 180, speed: 30, stop_at: 0.5}
  - turn_side: {angle_deg: 90}
  - wall_follow:
      side: auto
      set_point: 0.3
      speed: 30
      controller: {type: pid, kp: 60.0, ki: 5.0, kd: 40.0, integral_max: 0.5, delta_max: 15.0}
      sensing:
        mode: weighted
        sonars: {s0: 0.75, s1: 0.55, s2: 0.5, s3: 0.25, s4: 0.25, s5: 0.5, s6: 0.55, s7: 0.75}
      corner_turn: 0.45
      until: {distance: 15.0}
      timeout: 200
  - stop
