# The lab run: simulator, filters and control, wired like a launch file.
# ${name} is replaced by the run's settings (rob1a run --scene/--robot/--scenario/--seed/
# --mode/--rtf/--max-time); a value that is exactly "${name}" keeps its type.
# Nodes are found from `entry` (module:Class, constructed in-process, or `python -m module`
# in its own process with --processes); their parameters go in as ROS parameters.
name: lab
nodes:
  - name: sim
    entry: rob1a_sim.node:SimNode
    parameters:
      scene: ${scene}
      robot: ${robot}
      seed: ${seed}
      mode: ${mode}
      real_time_factor: ${real_time_factor}
      markers: ${markers}          # markers/world and markers/robot (rob1a run --no-markers: off)
      lockstep: true
      lockstep_participants: [control]
      duration: ${max_sim_time}
      stop_on_result: true
      lockstep_resend: 0.05        # start-up: re-send tick 0 often while the nodes join
  - name: filters
    entry: rob1a_filters.node:FilterNode
    parameters:
      use_sim_time: true
      sonars: ${sonars}            # every sonar of the robot: one filter chain each
  - name: control
    entry: rob1a_control.node:ControlNode
    parameters:
      use_sim_time: true
      scenario: ${scenario}
      robot: ${robot}
      mode: ${mode}                # realtime: a timed loop on the sim's tick grid
      real_time_factor: ${real_time_factor}
