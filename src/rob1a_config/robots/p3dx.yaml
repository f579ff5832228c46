# Pioneer P3-DX (seeds 001-003), datasheet geometry.
# Wheel diameter 195 mm, top speed 1.2 m/s, 16 sonars: 8 front at +90 +50 +30 +10 -10 -30
# -50 -90 deg and 8 rear mirrored, positions from the Pioneer operations manual (mm
# converted to m, relative to the wheel axle centre). V-REP's sonar model reaches 1 m.
# Wheels are commanded as joint speeds in rad/s as in V-REP.
name: p3dx
body:
  length: 0.455            # m, datasheet
  width: 0.381             # m, datasheet
  mass: 9.0                # kg, datasheet
  # The body is not centred on the axle: it reaches further back than forward.
  offset_x: -0.045
reference_point: [0.0, 0.0]
wheels:
  radius: 0.0975           # m, datasheet (195 mm)
  track: 0.331             # m, distance between the wheels
  max_speed: 12.31         # rad/s: 1.2 m/s / 0.0975 m
  command_unit: rad/s
  ticks_per_rev: 9850      # 500-line encoder x 19.7:1 gearbox
battery:
  min: 1.0                 # the P3-DX labs have no battery effect
  max: 1.0
sonar_defaults:
  fov: 0.26                # rad, chosen (about 15 deg)
  rays: 5
  min_range: 0.02
  max_range: 1.0           # V-REP model
  period: 0.05             # s, chosen
  noise:
    sigma: 0.005
    bias: 0.0
    spike_prob: 0.0
    dropout_prob: 0.0
sonars:
  - {name: s0, x: 0.069, y: 0.136, angle: 90.0}
  - {name: s1, x: 0.114, y: 0.119, angle: 50.0}
  - {name: s2, x: 0.148, y: 0.078, angle: 30.0}
  - {name: s3, x: 0.166, y: 0.027, angle: 10.0}
  - {name: s4, x: 0.166, y: -0.027, angle: -10.0}
  - {name: s5, x: 0.148, y: -0.078, angle: -30.0}
  - {name: s6, x: 0.114, y: -0.119, angle: -50.0}
  - {name: s7, x: 0.069, y: -0.136, angle: -90.0}
  - {name: s8, x: -0.157, y: -0.136, angle: -90.0}
  - {name: s9, x: -0.203, y: -0.119, angle: -130.0}
  - {name: s10, x: -0.237, y: -0.078, angle: -150.0}
  - {name: s11, x: -0.255, y: -0.027, angle: -170.0}
  - {name: s12, x: -0.255, y: 0.027, angle: 170.0}
  - {name: s13, x: -0.237, y: 0.078, angle: 150.0}
  - {name: s14, x: -0.203, y: 0.119, angle: 130.0}
  - {name: s15, x: -0.157, y: 0.136, angle: 90.0}
compass:
  period: 0.05
  sigma_deg: 0.5
  bias_max_deg: 0.0
