"""The view next to an in-process stack (``start_live_view`` on the test's executor): a
P3-DX with its 16 cones, an occupancy grid from a mapper, two tabs at once."""

from __future__ import annotations

import math
import threading
import time

import numpy as np
import pytest

from view_browser import canvas_pixels, changed_pixels, chromium, drawn_robot, open_view

pytestmark = pytest.mark.ros


class SpinThread:
    """Spins an executor in the background while the browser holds the main thread."""

    def __init__(self, executor) -> None:
        self._executor = executor
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _spin(self) -> None:
        while not self._stop.is_set():
            self._executor.spin_once(timeout_sec=0.02)

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(5.0)


def occupancy_grid():
    """2 m x 1 m at (-2.5, -2.5): the left half occupied, the right half free."""
    from nav_msgs.msg import OccupancyGrid

    grid = OccupancyGrid()
    grid.header.frame_id = "map"
    grid.info.resolution, grid.info.width, grid.info.height = 0.1, 20, 10
    grid.info.origin.position.x, grid.info.origin.position.y = -2.5, -2.5
    grid.info.origin.orientation.w = 1.0
    grid.data = [100 if col < 10 else 0 for _ in range(10) for col in range(20)]
    return grid


def test_p3dx_sixteen_cones_occupancy_grid_and_two_tabs(ros_context):
    from geometry_msgs.msg import Twist
    from nav_msgs.msg import OccupancyGrid
    from rclpy.node import Node
    from rclpy.parameter import Parameter

    from rob1a_bringup.view import start_live_view
    from rob1a_bringup.view.ros_bridge import MAP_QOS
    from rob1a_interfaces import topics
    from rob1a_interfaces.ros import qos
    from rob1a_interfaces.ros.entry import events_executor
    from rob1a_sim.node import SimNode

    sim = SimNode(context=ros_context, parameter_overrides=[
        Parameter("scene", value="basic"), Parameter("robot", value="p3dx"), Parameter("mode", value="realtime"),
        Parameter("real_time_factor", value=2.0)])
    driver = Node("test_driver", context=ros_context)
    cmd = driver.create_publisher(Twist, topics.CMD_VEL, qos.COMMAND)
    twist = Twist()
    twist.linear.x, twist.angular.z = 0.25, 0.4   # a circle of 0.6 m radius above the start
    driver.create_timer(0.05, lambda: cmd.publish(twist))
    mapper = driver.create_publisher(OccupancyGrid, topics.MAP, MAP_QOS)
    mapper.publish(occupancy_grid())
    executor = events_executor(context=ros_context)
    executor.add_node(sim)
    executor.add_node(driver)
    url, stop_view = start_live_view(ros_context, executor, "127.0.0.1", 0)
    assert url.startswith("http://127.0.0.1:")
    spinner = SpinThread(executor)
    try:
        with chromium() as browser:
            tabs = [open_view(browser, url), open_view(browser, url)]
            for page in tabs:
                page.wait_for_function("() => { const v = window.rob1aView; return v.frame && v.drawn && v.map"
                                       " && Object.keys(v.frame.sonars).length === 16; }", timeout=30_000)
            page = tabs[0]
            assert page.text_content("#scene-name") == "basic (p3dx)"
            assert page.evaluate("window.rob1aView.scene.robot.sonars.length") == 16
            assert len(page.query_selector_all("#sonars tr[data-key]")) == 16
            before, first = canvas_pixels(page), drawn_robot(page)
            time.sleep(1.0)
            after, second = canvas_pixels(page), drawn_robot(page)
            assert math.hypot(second["px"] - first["px"], second["py"] - first["py"]) > 3
            assert changed_pixels(before, after) > 50
            # The grid is drawn: dark where occupied, light where free, under the scene.
            t = page.evaluate("window.rob1aView.transform")

            def pixel(x: float, y: float):
                return after[round(t["oy"] - y * t["s"]), round(t["ox"] + x * t["s"])]
            assert pixel(-2.0, -2.0).max() < 90          # occupied
            assert pixel(-1.0, -2.0).min() > 200         # free
            # Both tabs follow the same live state.
            frames = [p.evaluate("window.rob1aView.frames") for p in tabs]
            time.sleep(0.5)
            assert all(p.evaluate("window.rob1aView.frames") > n for p, n in zip(tabs, frames))
            assert tabs[1].evaluate("window.rob1aView.frame.sim_time") > 0
            assert all(p.view_errors == [] for p in tabs)
    finally:
        spinner.stop()
        stop_view()
        executor.shutdown()
        driver.destroy_node()
        sim.destroy_node()


def test_the_task_line_names_a_repeat_and_the_finish_label_is_not_under_the_robot(ros_context, tmp_path):
    """A robot standing by the finish, where the label used to go (right of the red circle),
    and a lite-style repeat on control/state: the panel names the repeat, its round and
    inner task; the finish label is drawn where the robot is not, and can be seen."""
    from rclpy.node import Node
    from rclpy.parameter import Parameter
    from std_msgs.msg import String

    from rob1a_bringup.view import start_live_view
    from rob1a_interfaces import topics
    from rob1a_interfaces.ros import qos
    from rob1a_interfaces.ros.entry import events_executor
    from rob1a_sim.node import SimNode

    scene = tmp_path / "by_the_finish.yaml"
    scene.write_text("name: by_the_finish\npoints: 2.0\nwalls:\n"
                     "  - {points: [[-3, -3], [3, -3], [3, 3], [-3, 3]], closed: true, thickness: 0.05}\n"
                     "start: {x: 0.0, y: 0.0, heading: 90.0}\n"
                     "waypoints:\n  - {name: finish, x: -0.5, y: 0.0, green_radius: 0.12, red_radius: 0.45,"
                     " kind: stop}\n")
    sim = SimNode(context=ros_context, parameter_overrides=[Parameter("scene", value=str(scene)),
                                                            Parameter("mode", value="realtime")])
    control = Node("control", context=ros_context)
    state = control.create_publisher(String, topics.CONTROL_STATE, qos.STATE)
    state.publish(String(data="0 corners round 3 move approaching"))
    executor = events_executor(context=ros_context)
    executor.add_node(sim)
    executor.add_node(control)
    url, stop_view = start_live_view(ros_context, executor, "127.0.0.1", 0)
    spinner = SpinThread(executor)
    try:
        with chromium() as browser:
            page = open_view(browser, url, width=900, height=600)
            page.wait_for_function("() => { const v = window.rob1aView; return v.drawn && v.labels.length === 1"
                                   " && v.frame.task; }", timeout=30_000)
            assert page.text_content("#task") == "0 corners (repeat), round 3: move"
            assert page.text_content("#state") == "approaching"
            label, robot = page.evaluate("window.rob1aView.labels[0]"), drawn_robot(page)["box"]
            assert label["text"] == "finish 0.00"
            apart = (label["x1"] <= robot["x0"] or robot["x1"] <= label["x0"]
                     or label["y1"] <= robot["y0"] or robot["y1"] <= label["y0"])
            assert apart, (label, robot)
            # What the user sees: the label's dark text in its box, and no robot blue there.
            pixels = canvas_pixels(page)
            scale = pixels.shape[1] / page.evaluate("document.querySelector('#view').clientWidth")
            box = pixels[int(label["y0"] * scale):int(label["y1"] * scale) + 1,
                         int(label["x0"] * scale):int(label["x1"] * scale) + 1]
            assert (box.max(axis=2) < 90).sum() > 20                                   # text drawn
            blue = (np.abs(box - np.array([36, 99, 235])).sum(axis=2) < 60).sum()
            assert blue == 0
            assert page.view_errors == []
    finally:
        spinner.stop()
        stop_view()
        executor.shutdown()
        control.destroy_node()
        sim.destroy_node()
