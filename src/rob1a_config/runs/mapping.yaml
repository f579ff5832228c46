# The lab run with report 001's mapper beside it: the simulator, filters and control of
# config/runs/lab.yaml, and rob1a-mapper (rob1a_mapping.node:MapperNode), which turns every
# raw sonar range into log-odds along its cone and publishes nav_msgs/OccupancyGrid on
# `map` (recorded in the bag, drawn by the live view). The run folder then also gets
# grid.png (the last recorded grid), hits.csv, hits.png and the map's score.
#   rob1a run --scene p3dx_room --scenario p3dx_subsumption     # its scenario names this run
#   rob1a run --run mapping --scene maze1 --scenario maze_explorer -p mapper.pose_source=odom
name: mapping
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
      sonars: ${sonars}
  - name: control
    entry: rob1a_control.node:ControlNode
    parameters:
      use_sim_time: true
      scenario: ${scenario}
      robot: ${robot}
      mode: ${mode}
      real_time_factor: ${real_time_factor}
  - name: mapper
    entry: rob1a_mapping.node:MapperNode
    parameters:
      use_sim_time: true
      robot: ${robot}
      scene: ${scene}              # the grid covers the scene's walls; odometry starts at its start
      pose_source: ground_truth    # or odom: dead reckoning from the wheel ticks
      publish_every: 80            # a grid every 80 updates: 1 s of 16 sonars, each every 0.2 s
