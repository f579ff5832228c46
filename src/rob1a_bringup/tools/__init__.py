"""The ``ros2`` graph tools a pip install lacks, behind ``rob1a topic|node|param``.

``rob1a topic list|info|echo|hz|pub``, ``rob1a node list``, ``rob1a param list|get|describe``:
ros2cli's verbs, options and output shapes (docs/tools.md). :mod:`.message_yaml` (messages
to and from YAML) and :mod:`.rate` (receive-rate statistics) are pure; :mod:`.topic` and
:mod:`.node_param` are the thin rclpy commands; their command line is
:mod:`rob1a_bringup.cli.ros_tools`.
"""
