"""The public participant helper, through the example node of docs/lockstep.md: a learner's
own rclpy node in lockstep with a real SimNode, in one process."""

from __future__ import annotations

import importlib.util
import json
import math
from pathlib import Path

import pytest
from rclpy.parameter import Parameter


pytestmark = pytest.mark.ros

EXAMPLE = Path(__file__).resolve().parents[2] / "docs" / "examples" / "stop_at_wall_node.py"


def load_example():
    spec = importlib.util.spec_from_file_location("stop_at_wall_node", EXAMPLE)
    module = importlib.util.module_from_spec(spec)
    assert spec.loader is not None
    spec.loader.exec_module(module)
    return module


def test_the_example_node_drives_in_lockstep_and_stops_before_the_wall(rob1a_sim, ros_context):
    from rclpy.node import Node
    from std_msgs.msg import String

    from rob1a_interfaces import topics
    from rob1a_interfaces.ros import qos

    example = load_example()
    # The plugin's sim, without its driver: the example node is the control participant.
    sim = rob1a_sim(scene="lite1", seed=2, driver=False, params={"stop_on_result": True})
    sim.add_node(example.StopAtWall(context=ros_context, parameter_overrides=[Parameter("stop_at", value=0.35)]))
    probe = sim.add_node(Node("probe", context=ros_context))
    results: list[str] = []
    probe.create_subscription(String, topics.CONTROL_RESULT, lambda m: results.append(m.data), qos.STATUS)
    sim.spin_until(lambda: bool(results) and sim.node.finished, timeout=60.0, what="the node's result")
    result = json.loads(results[0])
    assert result["result"] == "succeeded" and "stopped" in result["reason"]
    # In lockstep the sim waited for every command: the node stopped within one
    # control period of 0.35 m (0.2 m/s x 0.05 s = 1 cm), on the front sonar's noise.
    true_front = sim.node.sim.true_sonar_ranges()["front"]
    assert 0.30 < true_front < 0.36
    assert sim.time_s > 1.0 and sim.node.stalls == 0


def test_without_lockstep_the_step_runs_on_a_timer(ros_context):
    example = load_example()
    node = example.StopAtWall(context=ros_context, parameter_overrides=[Parameter("lockstep", value=False)])
    try:
        assert node.lockstep.lockstep is False and node.lockstep.period == pytest.approx(0.05)
        assert node.front == math.inf
    finally:
        node.destroy_node()
