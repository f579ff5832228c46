# Report 001's behaviour on the P3-DX: three layers running together every tick, the
# highest active one in control: avoid (something within 0.4 m ahead) > follow edge (a wall
# within 0.8 m on a side; PID 5 / 0.015 / 2.5 at 0.5 m) > wander (seeded). Three sim
# minutes in the room; the state says which layer drives. Its run is `mapping` (the lab
# run with rob1a-mapper): the bag records the occupancy grid, the run folder gets the map.
#   rob1a run --scene p3dx_room --scenario p3dx_subsumption
name: p3dx_subsumption
description: Report 001 - subsumption (avoid > follow edge > wander) for 180 s, stop.
robot: p3dx
period: 0.05
max_collisions: 0
run: mapping
tasks:
  - subsumption: {duration: 180, speed: 30, avoid_below: 0.4, follow_within: 0.8, set_point: 0.5, kp: 5.0, ki: 0.015, kd: 2.5, gain: 12.0, seed: 1}
  - stop
