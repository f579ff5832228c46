# Advanced (handout): a 1 m corridor of 5 to 7 bends of 30 to 75 degrees either way;
# waypoints at the bend centres (green disk 0.25 m), the finish in the dead end, 0.5 m
# from its end wall. The sonars spike (5 % of the readings are outliers anywhere in
# 0.02..1.5 m) and drop out (1 %). Run it with the advanced run description (filters
# median:5 then iir:0.6, a chain reset only after 5 missing readings):
#   rob1a run --run advanced --scenario advanced --scene advanced2
#
# PD wall following on the left wall at 0.43 m (side sonar 0.07 m off the axle: the
# corridor's middle), tuned on the advanced noise: kp 60 %/m, kd 70 %/(m/s), correction
# limited to 10 % (larger limits let the derivative kicks of outliers through).
# - far_limit 0.6: a wall farther than 0.6 m (or lost) counts as 0.6 m: at an inside bend,
#   where the left wall goes away, one steady left turn of about 10 %.
# - lost_hold 0.15: a single missing reading (dropout) keeps the previous one.
# - front_hold 0.3: the front must read < corner_turn for 0.3 s before a corner spin, so
#   an outlier that got through the median does not start one.
# - corner_turn 0.4 / corner_clear 0.75: at an outside bend the robot spins right until
#   the front sonar reads more than 0.75 m (the way on).
# - until dead_end_spin 120: a corner whose spin turns 120 deg without the front clearing
#   is the dead end at the finish (at a bend the front clears within about 60 deg); the
#   spin is on the spot where the front read 0.4 m, i.e. at the finish.
name: advanced
description: PD wall following on the left wall through the bends until the dead end, stop.
robot: rob1a
period: 0.05
tasks:
  - wall_follow:
      name: follow_left
      side: left
      set_point: 0.43
      speed: 50
      controller: {type: pd, kp: 60, kd: 70, delta_max: 10}
      far_limit: 0.6
      lost_hold: 0.15
      front_hold: 0.3
      corner_turn: 0.4
      corner_clear: 0.75
      turn_speed: 30
      until: {dead_end_spin: 120}
      timeout: 400
  - stop: {duration: 1.0}
