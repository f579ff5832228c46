# Report 003's arena, in its spirit: a room of 15 m^2 of floor (5.4 m x 3.0 m less a 1.0 m x 1.2 m
# L-shaped corner, top right) with a T-shaped wall configuration standing out of the south
# wall into the middle. Every wall is connected, so one loop along them meets 90 deg
# inside corners (the room's corners, the T's feet), a 90 deg outside corner (the L) and
# two 180 deg outside corners (the ends of the T's bar). The robot starts in the open
# middle, as in the report; x east, y north, metres.
name: p3dx_arena
description: Report 003 arena - 15 m^2 room, L-shaped corner, central T wall; one loop has 90 deg inside, 90 deg outside and 180 deg outside corners
robot: p3dx
lab: wall_follow                # judges a program's run here by the lab's rules (docs/p3dx.md)
walls:
  - points: [[0.0, 0.0], [5.4, 0.0], [5.4, 1.8], [4.4, 1.8], [4.4, 3.0], [0.0, 3.0]]
    closed: true
    thickness: 0.05
  - points: [[2.6, 0.0], [2.6, 1.1]]        # the T's stem, from the south wall
    thickness: 0.05
  - points: [[1.4, 1.1], [3.8, 1.1]]        # the T's bar: two 180 deg outside corners
    thickness: 0.05
start: {x: 2.6, y: 2.1, heading: 90.0}
