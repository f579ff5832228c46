"""Runs that cannot hear each other (issue 12): claimed ROS domains, runs and grading
batches side by side with the same exported ROS_DOMAIN_ID, and foreign traffic in a run's
domain making it void."""

from __future__ import annotations

import csv
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from conftest import SESSION_DOMAIN
from ros_helpers import running_sim, start_cli
from rob1a_interfaces.ros.domain import CLAIMED_ENV, claim_domain

pytestmark = pytest.mark.ros

CLAIM_AND_WAIT = """
import sys, time
from rob1a_interfaces.ros.domain import claim_domain
claim = claim_domain()
print(claim.domain_id, claim.note, flush=True)
time.sleep(float(sys.argv[1]))
"""


def unclaimed_env(domain: int) -> dict[str, str]:
    """The environment of a user's shell that exported ROS_DOMAIN_ID=domain."""
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain))
    env.pop(CLAIMED_ENV, None)
    return env


def claim_in_child(domain: int, hold: float = 0.0) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-c", CLAIM_AND_WAIT, str(hold)], env=unclaimed_env(domain),
                            stdout=subprocess.PIPE, text=True)


def test_the_exported_domain_is_used_when_free_and_another_is_said_when_not():
    probe = claim_domain(use_exported=False)
    free = probe.domain_id
    probe.release()
    first = claim_in_child(free, hold=600.0)   # held until killed below, however slow the second start
    try:
        line = first.stdout.readline().split(maxsplit=1)
        assert int(line[0]) == free and len(line) == 1   # free: taken, nothing said
        second = claim_in_child(free)
        out, _ = second.communicate(timeout=30)
        other, note = out.split(maxsplit=1)
        assert int(other) != free
        assert note.strip() == f"ROS domain {free} is in use by another rob1a run: this run uses domain {other}"
    finally:
        first.kill()
        first.wait()
    # The killed claimer's domain is free again at once.
    third = claim_in_child(free)
    out, _ = third.communicate(timeout=30)
    assert out.split() == [str(free)]


def test_the_test_session_has_a_claimed_domain_of_its_own():
    assert os.environ["ROS_DOMAIN_ID"] == str(SESSION_DOMAIN.domain_id) == os.environ[CLAIMED_ENV]
    again = claim_in_child(SESSION_DOMAIN.domain_id)
    out, _ = again.communicate(timeout=30)
    assert int(out.split()[0]) != SESSION_DOMAIN.domain_id   # held by this session


def wait_for_publisher(domain: int, topic: str, proc: subprocess.Popen, timeout: float = 60.0) -> None:
    """Until a publisher of ``topic`` is in the graph of ``domain`` (seen by a node of this
    process, which leaves the domain before returning); fails if ``proc`` ends first."""
    import rclpy
    from rclpy.context import Context
    from rclpy.node import Node

    context = Context()
    rclpy.init(context=context, domain_id=domain)
    try:
        node = Node("publisher_probe", context=context)
        deadline = time.monotonic() + timeout
        while node.count_publishers(topic) == 0:
            assert proc.poll() is None, f"the process ended with code {proc.returncode} before publishing {topic}"
            assert time.monotonic() < deadline, f"no publisher of {topic} on domain {domain} after {timeout:g} s"
            time.sleep(0.05)
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)


def finish(proc: subprocess.Popen, timeout: float = 400.0) -> tuple[int, str, str]:
    out, err = proc.communicate(timeout=timeout)
    return proc.returncode, out, err


def run_result(folder: Path) -> tuple[str, float | None, float]:
    s = json.loads((folder / "summary.json").read_text())
    return s["result"], s["score"], s["sim_time_s"]


RUNS = {3: ["--scene", "qualify1", "--scenario", "qualify1", "--seed", "3"],
        4: ["--scene", "qualify1", "--scenario", "qualify1", "--seed", "4"]}


@pytest.mark.slow
def test_runs_and_grading_batches_side_by_side_give_their_solo_results(tmp_path):
    # The shell of both users exported the same ROS_DOMAIN_ID (this session's, held: so
    # both runs say they take another one).
    env = unclaimed_env(SESSION_DOMAIN.domain_id)
    solo = {}
    for seed, args in RUNS.items():
        code, _, err = finish(start_cli("run", *args, "--quiet", "-o", f"solo{seed}", cwd=tmp_path, env=env))
        assert code == 0, err
        solo[seed] = run_result(tmp_path / f"solo{seed}")
    assert solo[3][0] == solo[4][0] == "succeeded" and solo[3][2] != solo[4][2]

    together = {seed: start_cli("run", *args, "--quiet", "-o", f"both{seed}", cwd=tmp_path, env=env)
                for seed, args in RUNS.items()}
    notes = []
    for seed, proc in together.items():
        code, _, err = finish(proc)
        assert code == 0, err
        assert run_result(tmp_path / f"both{seed}") == solo[seed]
        notes.append(next(line for line in err.splitlines() if "is in use by another rob1a run" in line))
    assert len({note.rsplit(" ", 1)[1] for note in notes}) == 2   # two different domains

    batches = {seed: start_cli("grade", "--challenge", "qualify1", "--tracks", "qualify1", "--seeds", str(seed),
                               "-o", f"grade{seed}", cwd=tmp_path, env=env) for seed in RUNS}
    for seed, proc in batches.items():
        code, _, err = finish(proc)
        assert code == 0, err
        (row,) = csv.DictReader((tmp_path / f"grade{seed}" / "marks.csv").open())
        assert (row["result"], float(row["score"]), float(row["sim_time_s"])) == \
            (solo[seed][0], solo[seed][1], pytest.approx(solo[seed][2], abs=0.006))


@pytest.mark.slow
def test_a_stray_publisher_in_the_runs_domain_makes_it_void(tmp_path):
    import rclpy
    from geometry_msgs.msg import Twist
    from rclpy.context import Context
    from rclpy.node import Node

    probe = claim_domain(use_exported=False)
    domain = probe.domain_id
    probe.release()
    context = Context()
    rclpy.init(context=context, domain_id=domain)
    try:
        stray = Node("stray", context=context)
        publisher = stray.create_publisher(Twist, "cmd_vel", 10)
        # Realtime: the run lasts its sim time on the wall clock (a lap of the arena), so it
        # cannot end before the stray publisher is found, however fast the machine.
        proc = start_cli("run", "--scenario", "wall_follow_basic", "--mode", "realtime", "--quiet", "-o", "run",
                         cwd=tmp_path, env=unclaimed_env(domain))
        deadline = time.monotonic() + 300
        while proc.poll() is None and time.monotonic() < deadline:
            publisher.publish(Twist())
            time.sleep(0.2)
        code, out, err = finish(proc, timeout=30)
    finally:
        rclpy.try_shutdown(context=context)
    assert code == 3, err
    assert f"rob1a run: error: foreign ROS traffic on domain {domain}: node /stray publishes /cmd_vel; " \
           "the run is void" in err
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert summary["result"] == "void" and summary["score"] is None and summary["marks"] == {}


@pytest.mark.slow
def test_a_sim_started_by_hand_in_the_runs_domain_makes_it_void(tmp_path):
    probe = claim_domain(use_exported=False)
    domain = probe.domain_id
    probe.release()
    env = unclaimed_env(domain)
    with running_sim(tmp_path / "stray_sim.log", "scene:=qualify2", env=env) as stray:
        wait_for_publisher(domain, "/clock", stray.proc)   # the stray sim is in the domain before the run starts
        # Realtime: the run cannot end before the stray sim is found.
        code, _, err = finish(start_cli("run", "--scenario", "wall_follow_basic", "--mode", "realtime", "--quiet",
                                        "-o", "run", cwd=tmp_path, env=env), timeout=300)
    assert code == 3, err
    assert f"foreign ROS traffic on domain {domain}: " in err and "the run is void" in err
    assert json.loads((tmp_path / "run" / "summary.json").read_text())["result"] == "void"
