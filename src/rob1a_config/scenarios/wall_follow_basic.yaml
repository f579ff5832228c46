# Rob1A on the basic scene: drive to the east wall, turn left, then follow the wall on the
# right (counter-clockwise round the room) with a PD controller until the odometry says the
# robot is back where the wall following started.
name: wall_follow_basic
description: Follow the basic scene's outer wall once round (PD, right side, back at start).
robot: rob1a
period: 0.05
tasks:
  - move: {until_front: 0.3, speed: 70}
  - turn: {by_deg: -90}
  - wall_follow:
      side: right
      set_point: 0.3
      speed: 50
      controller: {type: pd, kp: 100.0, kd: 80.0, delta_max: 20.0}
      sensing: {mode: min, sonars: [right]}
      corner_turn: 0.35          # inside corner: spin left until the front clears
      until:
        back_at_start: {radius: 0.2, after: 20.0}
      timeout: 300
  - stop: {duration: 1.0}
