# Report 001's world: a room with obstacles for the P3-DX's subsumption behaviour and
# sonar mapping (6 m x 5 m; a box, a pillar and a wall piece standing free in it).
name: p3dx_room
description: Report 001 room - 6 m x 5 m with three obstacles, for subsumption (avoid, follow edge, wander) and mapping
robot: p3dx
lab: mapping                # judges a program's run here by the lab's rules (docs/p3dx.md)
walls:
  - points: [[0.0, 0.0], [6.0, 0.0], [6.0, 5.0], [0.0, 5.0]]
    closed: true
    thickness: 0.05
  - points: [[1.5, 1.2], [2.5, 1.2], [2.5, 2.0], [1.5, 2.0]]     # a box
    closed: true
    thickness: 0.05
  - points: [[4.2, 3.2], [4.6, 3.2], [4.6, 3.6], [4.2, 3.6]]     # a pillar
    closed: true
    thickness: 0.05
  - points: [[1.2, 3.8], [3.0, 3.8]]                             # a free-standing wall piece
    thickness: 0.05
start: {x: 3.5, y: 1.0, heading: 0.0}
