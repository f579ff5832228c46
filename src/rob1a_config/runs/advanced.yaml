# The advanced challenge's run: the lab run (config/runs/lab.yaml) with the filter chains
# the advanced sonars need (5 % spikes, 1 % dropouts): a median of 5 readings first
# (outliers out; a median of 3 lets two spikes in a row through), then iir:0.6 (1.55 Hz
# at 10 Hz); a sonar's chain restarts only after 5 missing readings in a row, so that a
# single dropout does not empty the median window (the next reading would be taken alone).
#   rob1a run --run advanced --scenario advanced --scene advanced1
name: advanced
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
      sonar_chain: ['median:5', 'iir:0.6']
      heading_chain: ['iir:0.6']
      sonar_reset_gap: 5
  - name: control
    entry: rob1a_control.node:ControlNode
    parameters:
      use_sim_time: true
      scenario: ${scenario}
      robot: ${robot}
      mode: ${mode}                # realtime: a timed loop on the sim's tick grid
      real_time_factor: ${real_time_factor}
