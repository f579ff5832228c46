# A student's program as the controller (rob1a run --program PROGRAM): the simulator in
# lockstep with one participant, `control`, the program bridge. The runner serves the
# program's remote API requests (rob1a_v02, vrep/sim, the official ZMQ client) over the
# bridge, which is the robot's RobotLink on these topics (src/rob1a_vrep/node.py).
# Raw sensors only: the program filters them itself, as in the lab.
name: program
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
  - name: control
    entry: rob1a_vrep.node:ProgramBridge
    parameters:
      use_sim_time: true
      robot: ${robot}
      time_limit: ${max_sim_time}  # the sim's duration: the tick at which the run is over
