# Report 003's Table II at its own scale: p3dx_arena's layout (a room with an L-shaped
# corner cut out, top right, and a T-shaped wall configuration standing out of the south
# wall into the middle) grown so that one wall-follow loop at report 003's 0.23 m is about
# the 88.5 m its Table II travelled. Every wall is connected, so the loop meets report
# 003's three corner kinds: 90 deg inside (the room's corners, the T's feet and its stem
# on the bar), 90 deg outside (the L) and 180 deg outside (the two ends of the T's bar).
# The robot starts in the open middle, north of the T, as the report's runs did; x east,
# y north, metres.
name: p3dx_table2
description: Report 003 Table II arena - 20 m x 11 m room, L-shaped corner, central T wall; a 0.23 m loop is about 88.5 m with 90 deg inside, 90 deg outside and 180 deg outside corners
robot: p3dx
lab: wall_follow                # judges a program's run here by the lab's rules (docs/p3dx.md)
walls:
  - points: [[0.0, 0.0], [20.0, 0.0], [20.0, 6.5], [16.0, 6.5], [16.0, 11.0], [0.0, 11.0]]
    closed: true
    thickness: 0.05
  - points: [[10.0, 0.0], [10.0, 4.0]]       # the T's stem, from the south wall
    thickness: 0.05
  - points: [[4.3, 4.0], [15.7, 4.0]]        # the T's bar: two 180 deg outside corners
    thickness: 0.05
start: {x: 10.0, y: 7.5, heading: 90.0}
