# The "basic" scene of the lab: a free 6 m x 6 m driving area inside four walls,
# with a square obstacle, for trying turns, straight moves and wall following.
name: basic
walls:
  - {points: [[-3, -3], [3, -3], [3, 3], [-3, 3]], closed: true, thickness: 0.05}
  - {points: [[1.0, 0.5], [1.6, 0.5], [1.6, 1.1], [1.0, 1.1]], closed: true, thickness: 0.05}
start: {x: 0.0, y: 0.0, heading: 90.0}   # compass degrees: 90 = East = +x
waypoints: []
