# Rob1A, the lab robot of the handout (seed 000).
# Facts from the handout: two driven wheels commanded in % of full speed (-100..100),
# odometers with 200 ticks per wheel turn (perfect, start at 0, count down backwards),
# 4 sonars (front, back, left, right) with a new reading every 100 ms and no detection
# beyond 1.5 m, a compass 0-360 deg (0 = North, 90 = East) that is biased and noisy, and
# a battery level drawn per run that scales the actual speed.
# Figures the handout does not give were chosen here (V-REP model proportions) and are
# marked "chosen".
name: rob1a
body:
  # Footprint in the robot frame (REP 103: x forward, y left), metres; chosen.
  length: 0.18
  width: 0.14
  mass: 1.0                # kg, chosen
reference_point: [0.0, 0.0]  # the "yellow square": the wheel axle centre
wheels:
  radius: 0.03             # m, chosen
  track: 0.15              # m between the two wheel contact points, chosen
  max_speed: 12.0          # rad/s at 100 % (0.36 m/s at full battery), chosen
  command_unit: percent    # set_speed(left %, right %)
  ticks_per_rev: 200       # handout
battery:
  min: 0.70                # actual speed = command x level, level drawn per run; chosen
  max: 1.00
sonar_defaults:
  fov: 0.35                # rad, full cone angle, chosen
  rays: 5                  # rays across the cone; the nearest hit wins
  min_range: 0.02          # m, chosen
  max_range: 1.5           # m, handout: nothing within 1.5 m -> no detection
  period: 0.1              # s, handout: a new reading every 100 ms
  noise:
    sigma: 0.01            # m, Gaussian; scenes may override
    bias: 0.0              # m
    spike_prob: 0.0        # probability that a reading is an outlier
    dropout_prob: 0.0      # probability that a detection is lost (reads +inf)
sonars:
  - {name: front, x: 0.09, y: 0.0, angle: 0.0}
  - {name: back, x: -0.09, y: 0.0, angle: 180.0}
  - {name: left, x: 0.0, y: 0.07, angle: 90.0}
  - {name: right, x: 0.0, y: -0.07, angle: -90.0}
compass:
  period: 0.05             # s, chosen: one reading per 50 ms
  sigma_deg: 2.0           # Gaussian noise, chosen
  bias_max_deg: 10.0       # per-run bias drawn uniformly in [-max, max], chosen
