# Example parameters of the filter node (rob1a-filters), a ROS 2 params file:
#   rob1a-filters --ros-args --params-file config/params/filters.yaml
# `/**` applies to the node whatever its name or namespace. See docs/filters.md.
/**:
  ros__parameters:
    # Sonars to filter: sonar/<name> -> filtered/sonar/<name>, one chain instance each.
    sonars: [front, back, left, right]
    # Chain of each sonar, stages in order. A 3-sample median removes isolated spikes,
    # then a first-order IIR low-pass with b0 = 0.6 (cutoff about 1.55 Hz at 10 Hz sampling).
    sonar_chain: ["median:3", "iir:0.6"]
    # Compass chain (angle mode: 359 and 1 average to 0). For a stronger low-pass use
    # "iir:0.22" (about 0.4 Hz at 10 Hz); to correct the compass bias against a known start
    # heading, put e.g. "bias:40:90.0" first (robot at standstill, facing East).
    heading_chain: ["iir:0.6"]
    # Restart a sonar's chain when a detection returns after this many no-detection readings.
    sonar_reset_gap: 1
    # Take part in the lockstep protocol (hold outputs until the sim's tick completes).
    lockstep: true
