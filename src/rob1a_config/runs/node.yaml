# A learner's own node as the controller (rob1a run --node MODULE:CLASS or --node-cmd CMD;
# docs/own_controller.md): the simulator and the filter node, so filtered/sonar/<name> and
# filtered/heading exist for a node that wants them. The learner's node takes the place of
# the control node (of any run description given with --run). Before the sim starts the run
# looks at the node: one that declares the parameter `participant` (LockstepController)
# is waited for under that name; any other runs with the sim in realtime, without lockstep.
name: node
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
