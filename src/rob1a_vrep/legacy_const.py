"""Constants of the legacy remote API (``vrepConst.py`` / ``simConst.py``), the real values."""

# operation modes
simx_opmode_oneshot = 0x000000
simx_opmode_blocking = 0x010000
simx_opmode_oneshot_wait = 0x010000
simx_opmode_continuous = 0x020000
simx_opmode_streaming = 0x020000
simx_opmode_oneshot_split = 0x030000
simx_opmode_continuous_split = 0x040000
simx_opmode_streaming_split = 0x040000
simx_opmode_discontinue = 0x050000
simx_opmode_buffer = 0x060000
simx_opmode_remove = 0x070000

# return codes (bit flags)
simx_return_ok = 0x000000
simx_return_novalue_flag = 0x000001
simx_return_timeout_flag = 0x000002
simx_return_illegal_opmode_flag = 0x000004
simx_return_remote_error_flag = 0x000008
simx_return_split_progress_flag = 0x000010
simx_return_local_error_flag = 0x000020
simx_return_initialize_error_flag = 0x000040
simx_error_noerror = 0x000000
simx_error_novalue_flag = 0x000001
simx_error_timeout_flag = 0x000002
simx_error_illegal_opmode_flag = 0x000004
simx_error_remote_error_flag = 0x000008
simx_error_split_progress_flag = 0x000010
simx_error_local_error_flag = 0x000020
simx_error_initialize_error_flag = 0x000040

# handles
sim_handle_all = -2
sim_handle_all_except_explicit = -3
sim_handle_self = -4
sim_handle_main_script = -5
sim_handle_tree = -6
sim_handle_chain = -7
sim_handle_single = -8
sim_handle_default = -9
sim_handle_all_except_self = -10
sim_handle_parent = -11

# scene object types
sim_object_shape_type = 0
sim_object_joint_type = 1
sim_object_graph_type = 2
sim_object_camera_type = 3
sim_object_dummy_type = 4
sim_object_proximitysensor_type = 5
sim_object_reserved1 = 6
sim_object_reserved2 = 7
sim_object_path_type = 8
sim_object_visionsensor_type = 9
sim_object_volume_type = 10
sim_object_mill_type = 11
sim_object_forcesensor_type = 12
sim_object_light_type = 13
sim_object_mirror_type = 14

# general object types
sim_appobj_object_type = 109
sim_appobj_collision_type = 110
sim_appobj_distance_type = 111
sim_appobj_simulation_type = 112
sim_appobj_ik_type = 113
sim_appobj_constraintsolver_type = 114
sim_appobj_collection_type = 115
sim_appobj_ui_type = 116
sim_appobj_script_type = 117
sim_appobj_pathplanning_type = 118
sim_appobj_texture_type = 120

# simulation states
sim_simulation_stopped = 0x00
sim_simulation_paused = 0x08
sim_simulation_advancing = 0x10
sim_simulation_advancing_firstafterstop = 0x10
sim_simulation_advancing_running = 0x11
sim_simulation_advancing_lastbeforepause = 0x13
sim_simulation_advancing_firstafterpause = 0x14
sim_simulation_advancing_abouttostop = 0x15
sim_simulation_advancing_lastbeforestop = 0x16
