"""The library behind ``rob1a topic|node|param``, the ``ros2`` graph tools a pip install lacks.

:mod:`.message_yaml` (messages to and from YAML) and :mod:`.rate` (receive-rate
statistics) are pure; :mod:`.session` is the rclpy session a command opens on the graph;
:mod:`.errors` their error. The commands themselves, which print (``topic list|info|echo|
hz|pub``, ``node list``, ``param list|get|describe``: ros2cli's verbs, options and output
shapes, docs/tools.md), are :mod:`rob1a_bringup.cli.ros_tools`.
"""
