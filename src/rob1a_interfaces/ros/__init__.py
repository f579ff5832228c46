"""The rclpy side shared by the thin node wrappers: QoS (:mod:`.qos`), described and
validated parameters (:mod:`.params`), the Jazzy ``main()`` (:mod:`.entry`), per-tick
messages as bytes (:mod:`.serialized`), the lockstep adapters (:mod:`.lockstep`), the
helper that makes your own node a lockstep participant (:mod:`.controller`), claimed ROS
domains (:mod:`.domain`), stale shared-memory clean-up (:mod:`.shm_cleanup`) and the log
lines a callback may write at any severity without raising (:mod:`.node_log`).

Import the submodules you need; nothing is imported here, so that importing one does not
pull in the others.
"""
