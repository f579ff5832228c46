"""rob1a's pytest plugin and rob1a.testing, as a test author uses them: a sim stepped by
hand, the whole stack with one's own controller node, bounded waits, assertion messages."""

from __future__ import annotations

import importlib.util
import math
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

import rob1a
from rob1a import testing

pytestmark = pytest.mark.ros

EXAMPLE_NODE = Path(__file__).resolve().parents[3] / "docs" / "examples" / "stop_at_wall_node.py"


def load_example_node():
    spec = importlib.util.spec_from_file_location("stop_at_wall_node", EXAMPLE_NODE)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_session_domain_is_claimed_and_exported(rob1a_domain, ros_context):
    assert os.environ["ROS_DOMAIN_ID"] == str(rob1a_domain)
    assert os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST"
    assert ros_context.get_domain_id() == rob1a_domain


def test_a_sim_stepped_tick_by_tick_by_hand(rob1a_sim):
    sim = rob1a_sim(scene="basic", seed=1)
    driver = sim.driver
    assert driver.wait_first_tick() == 0.0
    start = driver.pose
    assert set(driver.latest) >= {"sonar/front", "heading", "wheel_ticks", "odom", "ground_truth"}
    t = driver.step(0.2, 0.0, ticks=40)
    # In lockstep the sim stepped exactly once per acknowledged tick.
    assert t == pytest.approx(2.0) and sim.time_s == pytest.approx(2.0)
    moved = math.hypot(driver.pose.x - start.x, driver.pose.y - start.y)
    assert 0.2 < moved < 0.45          # 0.2 m/s for 2 s, times the run's battery level
    assert len(driver.trajectory) == 41
    testing.assert_topic_rate(driver, "sonar/front", 10.0)   # a new sonar reading every 100 ms
    testing.assert_topic_rate(driver, "ground_truth", 20.0)  # every tick
    with pytest.raises(AssertionError, match=r"sonar/front published at 10\.00 Hz .* expected 20 Hz"):
        testing.assert_topic_rate(driver, "sonar/front", 20.0)
    assert testing.assert_reached(driver, (start.x, start.y), within=0.01) == 0.0


def test_a_wait_with_no_sim_fails_with_a_clear_message_instead_of_hanging(ros_context):
    from rob1a_bringup.testing.harness import LockstepDriver
    from rob1a_interfaces.ros.entry import events_executor

    executor = events_executor(context=ros_context)
    driver = LockstepDriver(ros_context, executor, sonars=("front",))
    try:
        with pytest.raises(testing.WaitTimeout, match=r"timed out after 0\.5 s wall waiting for the next complete "
                           r"lockstep tick \(no tick complete yet: is a SimNode in lockstep"):
            driver.wait_first_tick(timeout=0.5)
    finally:
        driver.close()
        executor.shutdown()


def test_own_controller_node_in_the_whole_stack(rob1a_stack):
    example = load_example_node()
    stack = rob1a_stack(scene="lite1", seed=2, controller=example.StopAtWall, controller_params={"stop_at": 0.35})
    outcome = stack.run_to_end(timeout=90)
    testing.assert_succeeded(outcome)
    assert "stopped" in outcome.reason and outcome.scenario == "stop_at_wall"
    testing.assert_collisions(outcome)
    # The sim stops stepping at the result, at the tick the node still drove in: not "at rest".
    with pytest.raises(AssertionError, match=r"never came to rest: still moving at the end of the run"):
        testing.assert_stopped(outcome, by=outcome.sim_time_s)
    # In lockstep the sim waited for every command: stopped within one control period of
    # 0.35 m (0.2 m/s x 0.05 s = 1 cm), on the front sonar's noise.
    assert 0.30 < stack.sim.sim.true_sonar_ranges()["front"] < 0.36
    assert stack.sim.stalls == 0
    # It reached the first corner's waypoint (the end of the first straight), no more.
    testing.assert_reached(outcome, "wp1", within=0.45)
    with pytest.raises(AssertionError, match=r"never came within 0\.45 m of waypoint wp2 at \(-3\.33, -2\.50\): "
                       r"closest approach [0-9.]+ m at t = [0-9.]+ s") as missed:
        testing.assert_reached(outcome, "wp2", within=0.45)
    print(f"\n{missed.value}")
    with pytest.raises(AssertionError, match=r"marks [0-9.]+ / 8, expected at least 8\.00 .*short: wp2 0\.00, "
                       r"closest"):
        testing.assert_marks(outcome, 8.0)


def test_bad_stack_arguments_are_one_line_run_errors(rob1a_stack):
    with pytest.raises(rob1a.RunError, match=r"^override for unknown node 'nobody'"):
        rob1a_stack(scene="basic", params={"nobody.x": 1})
    with pytest.raises(rob1a.RunError, match=r"^unknown scene 'atlantis'"):
        rob1a_stack(scene="atlantis")


def test_assertion_messages_say_what_happened():
    poses = tuple(rob1a.Pose(t * 0.1, min(t, 50) * 0.01, 0.0, 0.0) for t in range(101))
    outcome = rob1a.Outcome(
        result="failed", reason="wall contact", scene="s", robot="rob1a", scenario="x", seed=0,
        marks=rob1a.Marks({"wp1": 0.25}, 0.25, 0.5, 2.0, True),
        waypoints=(rob1a.Waypoint("wp1", 1.0, 0.3, 0.12, 0.45, "stop", 0.25),), trajectory=poses, log=(),
        sim_time_s=10.0, wall_time_s=1.0, distance_m=0.5, collisions=2, collision_times_s=(3.1, 4.25), summary={})
    with pytest.raises(AssertionError, match=r"^2 wall contact\(s\), at most 0 allowed: at t = 3\.10 s, 4\.25 s$"):
        testing.assert_collisions(outcome)
    testing.assert_collisions(outcome, at_most=2)
    assert testing.assert_stopped(outcome, by=5.0) == pytest.approx(5.0)
    with pytest.raises(AssertionError, match=r"not stopped by t = 4\.00 s: it came to rest only at t = 5\.00 s"):
        testing.assert_stopped(outcome, by=4.0)
    with pytest.raises(AssertionError, match=r"^run failed: wall contact \(at t = 10\.00 s\)$"):
        testing.assert_succeeded(outcome)
    with pytest.raises(AssertionError, match=r"^marks 0\.50 / 2, expected at least 1\.50 \(failed: wall contact\); "
                       r"short: wp1 0\.25, closest 0\.58 m at t = 5\.00 s$"):
        testing.assert_marks(outcome, 1.5)
    moving = rob1a.Outcome(**{**outcome.__dict__, "trajectory": poses[:40]})
    with pytest.raises(AssertionError, match=r"never came to rest: still moving at the end of the run"):
        testing.assert_stopped(moving, by=100.0)


DOCS = Path(__file__).resolve().parents[3] / "docs"


def example_from_the_docs() -> str:
    """The example test file as docs/testing.md shows it (the code block after its marker)."""
    text = (DOCS / "testing.md").read_text()
    _, _, rest = text.partition("<!-- example: docs/examples/test_my_controller.py -->\n```python\n")
    code, found, _ = rest.partition("```\n")
    assert found, "docs/testing.md lost its example block"
    return code


def run_example(tmp_path: Path, *args: str) -> subprocess.CompletedProcess:
    folder = tmp_path / "my_project"
    folder.mkdir()
    (folder / "test_my_controller.py").write_text(example_from_the_docs())
    env = {k: v for k, v in os.environ.items() if not k.startswith(("PYTEST_", "COV_"))}
    return subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", *args], cwd=folder,
                          env=env, capture_output=True, text=True, timeout=600, stdin=subprocess.DEVNULL)


def test_the_docs_example_is_the_example_file():
    assert example_from_the_docs() == (DOCS / "examples" / "test_my_controller.py").read_text()


def test_the_docs_example_passes_with_pytest_in_a_fresh_folder(tmp_path):
    proc = run_example(tmp_path)
    assert proc.returncode == 0, proc.stdout[-4000:] + proc.stderr[-2000:]
    assert re.search(r"\b3 passed\b", proc.stdout)


@pytest.mark.skipif(importlib.util.find_spec("xdist") is None, reason="pytest-xdist is not installed")
def test_the_docs_example_passes_with_two_workers_side_by_side(tmp_path):
    proc = run_example(tmp_path, "-n", "2")
    assert proc.returncode == 0, proc.stdout[-4000:] + proc.stderr[-2000:]
    assert re.search(r"\b3 passed\b", proc.stdout)


def test_the_stack_fixture_runs_a_scenario_as_rob1a_run_does(rob1a_stack):
    stack = rob1a_stack(scene="qualify1", scenario="qualify1", seed=3)
    outcome = stack.run_to_end(timeout=120)
    testing.assert_succeeded(outcome)
    assert testing.assert_marks(outcome, at_least=2.0) == 2.0 and outcome.scenario == "qualify1"
    testing.assert_reached(outcome, "wp1")   # inside its green disk
    stack.close()   # its nodes share this test's domain: gone before the next run starts
    reference = rob1a.run(scene="qualify1", scenario="qualify1", seed=3)
    assert outcome.marks.per_waypoint == reference.marks.per_waypoint
    # The same lockstep run, tick for tick (the recorder only ever holds tick 0).
    assert len(outcome.trajectory) == len(reference.trajectory)
    assert all(math.isclose(a.x, b.x, abs_tol=2e-6) and math.isclose(a.y, b.y, abs_tol=2e-6)
               for a, b in zip(outcome.trajectory, reference.trajectory))
