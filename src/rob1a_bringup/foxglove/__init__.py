"""Foxglove, the viewer ROS users already use, on a run: live and from its bag (docs/tools.md#foxglove).

- :mod:`.server`: :class:`FoxgloveServer` (foxglove-sdk's WebSocket server, the Foxglove
  protocol) with one channel per ROS topic: CDR bytes as on the wire, ``ros2msg`` schemas
  (:mod:`.schemas`, from the recorder's own definitions), latched topics kept for late clients.
- :mod:`.tap`: :class:`RecorderRelay`, fed by a run's recorder (``rob1a run --foxglove``).
- :mod:`.relay`: :class:`TopicRelayNode`, an rclpy node relaying every topic of a ROS
  domain (``rob1a foxglove``, for a stack started by hand).
- :mod:`.replay`: :class:`BagReplay`, a bag through the same server (``rob1a foxglove BAG``).
- :mod:`.layout`: the shipped Foxglove layouts (``rob1a foxglove --layout PATH``).

Its command line is :mod:`rob1a_bringup.cli.foxglove`. Importing this package loads neither
rclpy nor foxglove-sdk: import the module you need.
"""

from rob1a_bringup.foxglove.errors import FoxgloveError
from rob1a_bringup.foxglove.layout import LAYOUTS, layout_data, layout_text, layout_topics, write_layout

__all__ = ["FoxgloveError", "LAYOUTS", "layout_data", "layout_text", "layout_topics", "write_layout"]
