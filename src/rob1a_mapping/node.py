"""MapperNode (``rob1a-mapper``): sonar ranges + a pose -> ``nav_msgs/OccupancyGrid`` on ``map``.

Subscribes ``sonar/<name>`` (``sensor_msgs/Range``; ``filtered/sonar/<name>`` with
``use_filtered``) for every sonar of the robot, and the pose from ``ground_truth``
(``geometry_msgs/PoseStamped``) or ``odom`` (``nav_msgs/Odometry``), chosen by the
``pose_source`` parameter; each range updates the grid at the latest pose (the pure
:class:`rob1a_mapping.grid.OccupancyGrid`). A sonar updates the grid at most every
``update_period`` sim seconds; the grid is published (latched) every ``publish_every``
updates. With a ``scene`` the grid covers its walls (0.5 m
around) and odometry, which starts at the start pose (docs/topics.md), is placed at the
scene's start, so both pose sources map in the world (``map``) frame. Only message
conversion lives here.
"""

from __future__ import annotations

import functools
import math
import sys

from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import OccupancyGrid as GridMsg
from nav_msgs.msg import Odometry
from rclpy.node import Node
from sensor_msgs.msg import Range

from rob1a_interfaces import topics
from rob1a_interfaces.heading import compass_to_yaw, quaternion_to_yaw
from rob1a_interfaces.robot import load_robot
from rob1a_interfaces.ros import local_delivery, qos
from rob1a_interfaces.ros.entry import run_node
from rob1a_interfaces.ros.params import ParamSpec, declare_parameters
from rob1a_mapping.grid import GridSpec, OccupancyGrid
from rob1a_sim import load_scene

__all__ = ["MapperNode", "PARAMETERS", "main"]

PARAMETERS = (
    ParamSpec("robot", "p3dx", "robot name or file (its sonar mounts)", read_only=True),
    ParamSpec("pose_source", "ground_truth", "where the pose comes from", read_only=True,
              choices=("ground_truth", "odom")),
    ParamSpec("use_filtered", False, "subscribe filtered/sonar/<name> instead of sonar/<name>", read_only=True),
    ParamSpec("scene", "", "scene name or file: the grid covers its walls, odometry starts at its start pose "
              "(empty: origin/width/height, odometry at the origin)", read_only=True),
    ParamSpec("resolution", 0.05, "cell size (m)", read_only=True, minimum=0.01, maximum=1.0),
    ParamSpec("origin_x", -1.0, "world x of the grid's lower-left corner (m)", read_only=True),
    ParamSpec("origin_y", -1.0, "world y of the grid's lower-left corner (m)", read_only=True),
    ParamSpec("width", 10.0, "grid width (m)", read_only=True, minimum=0.0, exclusive_minimum=True),
    ParamSpec("height", 10.0, "grid height (m)", read_only=True, minimum=0.0, exclusive_minimum=True),
    ParamSpec("update_period", 0.2, "sim seconds (by the ranges' stamps) between two updates of the grid from "
              "one sonar: the sim repeats a reading every tick, and each cone costs numpy work", minimum=0.0),
    ParamSpec("publish_every", 80, "publish the map after this many grid updates", minimum=1),
)


class MapperNode(Node):
    """Builds the occupancy grid from sonar ranges and the chosen pose; publishes it on ``map``."""

    def __init__(self, **kwargs) -> None:
        super().__init__("mapper", **kwargs)
        self.params = declare_parameters(self, PARAMETERS)
        self.robot = load_robot(self.params["robot"])
        res = float(self.params["resolution"])
        self.odom_start = (0.0, 0.0, 0.0)   # where the odom frame sits in the map frame
        if self.params["scene"]:
            scene = load_scene(self.params["scene"])
            spec = GridSpec.around(scene.walls, resolution=res)
            self.odom_start = (scene.start.x, scene.start.y, compass_to_yaw(scene.start.heading))
        else:
            spec = GridSpec(float(self.params["origin_x"]), float(self.params["origin_y"]),
                            max(1, round(self.params["width"] / res)), max(1, round(self.params["height"] / res)), res)
        self.grid = OccupancyGrid(spec)
        self.pose: tuple[float, float, float] | None = None
        self._count = 0
        self._last_update: dict[str, float] = {}   # sim time of each sonar's last grid update
        self.map_pub = local_delivery.create_publisher(self, GridMsg, "map", qos.STATE)
        if self.params["pose_source"] == "ground_truth":
            self.create_subscription(PoseStamped, topics.GROUND_TRUTH, self._on_pose_stamped, qos.SENSOR)
        else:
            self.create_subscription(Odometry, topics.ODOM, self._on_odom, qos.SENSOR)
        for spec in self.robot.sonars:
            topic = topics.sonar(spec.name)
            if self.params["use_filtered"]:
                topic = topics.filtered(topic)
            self.create_subscription(Range, topic, functools.partial(self._on_range, spec), qos.SENSOR)

    def _on_pose_stamped(self, msg: PoseStamped) -> None:
        o = msg.pose.orientation
        self.pose = (msg.pose.position.x, msg.pose.position.y, quaternion_to_yaw(o.x, o.y, o.z, o.w))

    def _on_odom(self, msg: Odometry) -> None:
        p, o = msg.pose.pose.position, msg.pose.pose.orientation
        x0, y0, yaw0 = self.odom_start
        c, s = math.cos(yaw0), math.sin(yaw0)
        self.pose = (x0 + c * p.x - s * p.y, y0 + s * p.x + c * p.y, yaw0 + quaternion_to_yaw(o.x, o.y, o.z, o.w))

    def _on_range(self, spec, msg: Range) -> None:
        if self.pose is None:
            return
        t = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
        last = self._last_update.get(spec.name)
        if last is not None and t < last + float(self.params["update_period"]) - 1e-9:
            return
        self._last_update[spec.name] = t
        self.grid.update_cone(spec, self.pose, float(msg.range))
        self._count += 1
        if self._count % int(self.params["publish_every"]) == 0:
            self.publish_map(msg.header.stamp)

    def publish_map(self, stamp=None) -> None:
        """Publish the grid now (0-100 per cell, -1 unknown)."""
        spec = self.grid.spec
        msg = GridMsg()
        msg.header.frame_id = "map"
        if stamp is not None:
            msg.header.stamp = stamp
        msg.info.resolution = float(spec.resolution)
        msg.info.width = spec.width
        msg.info.height = spec.height
        msg.info.origin.position.x = float(spec.x0)
        msg.info.origin.position.y = float(spec.y0)
        msg.info.origin.orientation.w = 1.0
        msg.data = self.grid.occupancy_values()
        self.map_pub.publish(msg)


def main(args: list[str] | None = None) -> int:
    """``rob1a-mapper``: run the mapper until Ctrl-C; a bad parameter exits 2 with one line."""
    return run_node("rob1a-mapper", MapperNode, args)


if __name__ == "__main__":
    sys.exit(main())
