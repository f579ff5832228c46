# Parameters of the control node (rob1a-control --ros-args --params-file config/params/control.yaml).
# Every parameter is read-only once the node runs; see docs/control.md.
control:
  ros__parameters:
    scenario: square        # name under config/scenarios/ or a path to a scenario file
    robot: ""               # "" = the scenario's robot; or rob1a, p3dx, a path
    period: 0.0             # control period in sim seconds; 0.0 = the scenario's period
    participant: control    # name in the lockstep acks (the sim's lockstep_participants)
    lockstep: true          # one iteration per completed sim tick, acknowledged
    mode: fast              # set like the sim's mode: realtime = a timed loop on the sim's tick grid
    real_time_factor: 1.0   # the sim's real_time_factor (realtime mode)
    realtime_offset: 0.01   # realtime: wall s from a tick's expected arrival to its iteration
    use_filtered: true      # read filtered/sonar/* and filtered/heading, wait for filters/tick
    use_sim_time: true
