"""The controllers a run can have, each behind one protocol the run engine drives.

A scenario (rob1a's control node), a student's program (``program``, ``program_log``), a
CoppeliaSim Lua child script (``lua``), a learner's rclpy node in this process
(``node_in_process``) or as its own command (``node_command``); ``node_spec`` parses how a
learner names a node.
"""
