"""By hand, in three terminals: rob1a-sim (realtime), rob1a-vrep-bridge, and `python lab.py`
(or `rob1a vrep-run lab.py`) unchanged on the wall clock (legacy vrep / sim modules, the
official ZMQ client)."""

from __future__ import annotations

import fcntl
import json
import os
import socket
import subprocess
import sys
import tempfile
import textwrap
import time
from contextlib import contextmanager
from pathlib import Path
from typing import Callable, Iterator

import pytest

from rob1a_bringup.cli import main as rob1a
from rob1a_interfaces.ros.domain import claim_domain
from ros_helpers import running_sim

pytestmark = pytest.mark.ros

BIN = Path(sys.executable).parent

LEGACY = '''
import json
import time

import {module} as vrep

vrep.simxFinish(-1)
clientID = vrep.simxStart("127.0.0.1", {port}, True, True, 5000, 5)
assert clientID != -1, "no connection"
_, left = vrep.simxGetObjectHandle(clientID, "Pioneer_p3dx_leftMotor", vrep.simx_opmode_blocking)
_, right = vrep.simxGetObjectHandle(clientID, "Pioneer_p3dx_rightMotor", vrep.simx_opmode_blocking)
_, body = vrep.simxGetObjectHandle(clientID, "Pioneer_p3dx", vrep.simx_opmode_blocking)
rc_unknown, _ = vrep.simxGetObjectHandle(clientID, "Pioneer_p3dx_camera", vrep.simx_opmode_blocking)
sensors = [vrep.simxGetObjectHandle(clientID, "Pioneer_p3dx_ultrasonicSensor%d" % i,
                                    vrep.simx_opmode_blocking)[1] for i in range(1, 17)]
first = [vrep.simxReadProximitySensor(clientID, s, vrep.simx_opmode_streaming)[0] for s in sensors]
_, start = vrep.simxGetObjectPosition(clientID, body, -1, vrep.simx_opmode_blocking)
time.sleep(0.2)
seen = 0
t0 = time.time()
while time.time() - t0 < 2.0:
    ranges = []
    for s in sensors:
        rc, state, point, _, _ = vrep.simxReadProximitySensor(clientID, s, vrep.simx_opmode_buffer)
        ranges.append(sum(c * c for c in point) ** 0.5 if rc == vrep.simx_return_ok and state else 0.0)
    seen += sum(1 for r in ranges if r > 0)
    vrep.simxSetJointTargetVelocity(clientID, left, {speed}, vrep.simx_opmode_oneshot)
    vrep.simxSetJointTargetVelocity(clientID, right, {speed}, vrep.simx_opmode_oneshot)
    time.sleep(0.05)
vrep.simxSetJointTargetVelocity(clientID, left, 0.0, vrep.simx_opmode_blocking)
vrep.simxSetJointTargetVelocity(clientID, right, 0.0, vrep.simx_opmode_blocking)
_, end = vrep.simxGetObjectPosition(clientID, body, -1, vrep.simx_opmode_blocking)
vrep.simxFinish(clientID)
print(json.dumps({{"first": first, "unknown": rc_unknown, "seen": seen, "start": start, "end": end}}))
'''

LEGACY_SYNCHRONOUS = '''
import json
import time

import vrep

clientID = vrep.simxStart("127.0.0.1", {port}, True, True, 5000, 5)
vrep.simxSynchronous(clientID, True)
vrep.simxSynchronousTrigger(clientID)
t0 = vrep.simxGetLastCmdTime(clientID)
time.sleep(0.5)   # the sim waits for the trigger (lockstep), whatever the wall clock does
t_wait = vrep.simxGetLastCmdTime(clientID)
for _ in range(20):
    vrep.simxSynchronousTrigger(clientID)
t1 = vrep.simxGetLastCmdTime(clientID)
vrep.simxFinish(clientID)
print(json.dumps({{"t0": t0, "t_wait": t_wait, "t1": t1}}))
'''

ZMQ = '''
import json

from coppeliasim_zmqremoteapi_client import RemoteAPIClient

client = RemoteAPIClient("localhost", {port})
sim = client.require("sim")
left = sim.getObject("/PioneerP3DX/leftMotor")
right = sim.getObject("/PioneerP3DX/rightMotor")
robot = sim.getObject("/PioneerP3DX")
sonars = [sim.getObject("/PioneerP3DX/ultrasonicSensor[%d]" % i) for i in range(16)]
try:
    sim.getObject("/PioneerP3DX/camera")
    unknown = ""
except Exception as exc:
    unknown = str(exc)
try:
    sim.getVisionSensorImg(1)   # not in the server's zmqRemoteApi.info: the client has no such attribute
    unsupported = ""
except AttributeError as exc:
    unsupported = str(exc)
try:
    client.call("sim.getVisionSensorImg", [1])
    no_such = ""
except Exception as exc:
    no_such = str(exc)
sim.setStepping(True)
sim.startSimulation()
start, t0 = sim.getObjectPosition(robot, sim.handle_world), sim.getSimulationTime()
seen = 0
for _ in range(40):
    readings = [sim.readProximitySensor(s) for s in sonars]
    seen += sum(1 for r in readings if r[0] > 0)
    sim.setJointTargetVelocity(left, 4.0)
    sim.setJointTargetVelocity(right, 4.0)
    sim.step()
t1 = sim.getSimulationTime()
sim.setJointTargetVelocity(left, 0.0)
sim.setJointTargetVelocity(right, 0.0)
sim.step()
end = sim.getObjectPosition(robot, sim.handle_world)
sim.setStepping(False)
print(json.dumps({{"seen": seen, "start": start, "end": end, "elapsed": t1 - t0, "unknown": unknown,
                  "unsupported": unsupported, "no_such": no_such}}))
'''


ZMQ_LEFT_STEPPING = '''
from coppeliasim_zmqremoteapi_client import RemoteAPIClient

sim = RemoteAPIClient("localhost", {port}).require("sim")
sim.setStepping(True)
for _ in range(3):
    sim.step()
raise SystemExit(3)   # gone without setStepping(False): the sim must not stay held for ever
'''


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def stop(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


def wait_for(what: Callable[[], bool], why: Callable[[], str], proc: subprocess.Popen | None = None,
             timeout: float = 60.0) -> None:
    """Wait until ``what()`` (a line in a log, say), failing with ``why()`` at the deadline or
    when ``proc`` ended first."""
    deadline = time.monotonic() + timeout
    while not what():
        assert time.monotonic() < deadline and (proc is None or proc.poll() is None), why()
        time.sleep(0.05)


@contextmanager
def started_sim_and_bridge(tmp_path: Path, bridge_params: list[str]) -> Iterator[Path]:
    """Terminal 1 and 2: the realtime sim and the bridge, as a learner starts them (on a ROS
    domain of their own: nothing else of the test session hears them); yields the bridge's
    log once it serves."""
    claim = claim_domain(use_exported=False)
    env = claim.pass_to(dict(os.environ))
    log = tmp_path / "bridge.out"
    try:
        with running_sim(tmp_path / "sim.err", "scene:=p3dx_arena", "lockstep:=true", "seed:=3", env=env,
                         command=[BIN / "rob1a-sim"]):
            params = [word for param in bridge_params for word in ("-p", param)]
            bridge = subprocess.Popen([str(BIN / "rob1a-vrep-bridge"), "--ros-args", *params], stdout=open(log, "w"),
                                      stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL, env=env)
            try:
                wait_for(lambda: "serving" in log.read_text(), log.read_text, bridge)
                yield log
            finally:
                stop(bridge)
    finally:
        claim.release()


@pytest.fixture()
def sim_and_bridge(tmp_path: Path) -> Iterator[tuple[int, int]]:
    zmq_port, legacy_port = free_port(), free_port()
    with started_sim_and_bridge(tmp_path, [f"zmq_port:={zmq_port}", f"legacy_ports:=[{legacy_port}]",
                                           "stepping_timeout:=1.0"]):
        yield zmq_port, legacy_port


@pytest.fixture()
def bridge_on_the_default_legacy_ports(tmp_path: Path) -> Iterator[tuple[int, Path]]:
    """The sim and a bridge started without ports (the legacy ones by default: 19997, 19999;
    the ZMQ one free). The lock keeps two test sessions of this machine off the fixed ports."""
    with open(Path(tempfile.gettempdir()) / "rob1a-test-legacy-ports.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        zmq_port = free_port()
        with started_sim_and_bridge(tmp_path, [f"zmq_port:={zmq_port}"]) as log:
            yield zmq_port, log


def run_by_hand(folder: Path, text: str, code: int = 0) -> dict:
    """Terminal 3: ``python lab.py`` in its folder, nothing of rob1a's launcher."""
    (folder / "lab.py").write_text(textwrap.dedent(text).lstrip())
    env = {k: v for k, v in os.environ.items() if k != "ROB1A_VREP_ENDPOINT"}
    result = subprocess.run([sys.executable, "lab.py"], cwd=folder, capture_output=True, text=True, timeout=60,
                            env=env, stdin=subprocess.DEVNULL)
    assert result.returncode == code, result.stderr
    return json.loads(result.stdout.strip().splitlines()[-1]) if code == 0 else {}


def vrep_run(folder: Path, text: str, *args: str) -> subprocess.Popen:
    """Terminal 3: ``rob1a vrep-run lab.py`` in a folder with no vrep.py (nothing copied)."""
    (folder / "lab.py").write_text(textwrap.dedent(text).lstrip())
    env = {k: v for k, v in os.environ.items() if k != "ROB1A_VREP_ENDPOINT"}
    return subprocess.Popen([str(BIN / "rob1a"), "vrep-run", "lab.py", *args], cwd=folder, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=env, stdin=subprocess.DEVNULL)


def moved(out: dict) -> float:
    return ((out["end"][0] - out["start"][0]) ** 2 + (out["end"][1] - out["start"][1]) ** 2) ** 0.5


def test_legacy_and_zmq_programs_by_hand_against_sim_and_bridge(sim_and_bridge, tmp_path, capsys):
    zmq_port, legacy_port = sim_and_bridge
    folder = tmp_path / "lab"
    assert rob1a(["vrep-files", str(folder)]) == 0   # vrep.py, sim.py next to the program, as in V-REP
    capsys.readouterr()

    started = time.monotonic()
    out = run_by_hand(folder, LEGACY.format(module="vrep", port=legacy_port, speed=4.0))
    wall = time.monotonic() - started
    assert out["first"] == [1] * 16          # simx_return_novalue_flag on the first streaming read
    assert out["unknown"] == 8               # simx_return_remote_error_flag for an unknown name
    assert out["seen"] > 30                  # buffered sonar reads came with detections (the wall 0.9 m north)
    assert 0.5 < moved(out) < 1.0            # 2 s of wall clock at 0.39 m/s: the sim ran in real time
    assert out["end"][0] > out["start"][0] + 0.5 and wall < 20   # forwards: east

    out = run_by_hand(folder, LEGACY.format(module="sim", port=legacy_port, speed=-4.0))  # CoppeliaSim's name
    assert out["first"] == [1] * 16 and out["end"][0] < out["start"][0] - 0.5   # backwards

    out = run_by_hand(folder, LEGACY_SYNCHRONOUS.format(port=legacy_port))
    assert out["t_wait"] == out["t0"] and out["t1"] - out["t0"] == 20 * 50   # 20 triggers = 20 ticks (ms)

    out = run_by_hand(folder, ZMQ.format(port=zmq_port))
    assert out["elapsed"] == pytest.approx(2.0)   # 40 steps = 40 ticks of 50 ms, exactly
    assert out["seen"] > 40 and 0.5 < moved(out) < 1.0
    assert "object does not exist" in out["unknown"] and "/PioneerP3DX/camera" in out["unknown"]
    assert "getVisionSensorImg" in out["unsupported"]   # as against CoppeliaSim, whose info lacks it too
    assert out["no_such"] == "No such function: sim.getVisionSensorImg"

    run_by_hand(folder, ZMQ_LEFT_STEPPING.format(port=zmq_port), code=3)
    out = run_by_hand(folder, LEGACY.format(module="sim", port=legacy_port, speed=-4.0))
    assert out["end"][0] < out["start"][0] - 0.3   # the bridge let the sim go on after stepping_timeout


NO_SERVER = '''
import sys
import sim

clientID = sim.simxStart("127.0.0.1", int(sys.argv[1]), True, True, 2000, 5)
sys.exit(5 if clientID == -1 else 0)
'''

ZMQ_ON_A_LEGACY_PORT = '''
from coppeliasim_zmqremoteapi_client import RemoteAPIClient

RemoteAPIClient("127.0.0.1", 19997).require("sim")   # the legacy port: no ZMQ server answers there
'''


def test_a_legacy_program_on_port_19999_runs_by_hand_with_vrep_run(bridge_on_the_default_legacy_ports, tmp_path):
    zmq_port, log = bridge_on_the_default_legacy_ports
    bridge_text = log.read_text
    assert "rob1a://127.0.0.1:19997" in bridge_text() and "rob1a://127.0.0.1:19999" in bridge_text()
    folder = tmp_path / "lab"
    folder.mkdir()

    program = vrep_run(folder, LEGACY.format(module="vrep", port=19999, speed=4.0))
    stdout, stderr = program.communicate(timeout=120)
    assert program.returncode == 0, stderr
    out = json.loads(stdout.strip().splitlines()[-1])
    assert not (folder / "vrep.py").exists()         # rob1a's own module, from its path
    assert out["first"] == [1] * 16 and out["seen"] > 30   # its sonars: streamed, then read with detections
    assert 0.5 < moved(out) < 1.0 and out["end"][0] > out["start"][0]   # 2 wall seconds forwards at 0.39 m/s
    text = bridge_text()
    assert text.index("(waiting for the sim's ticks)") < text.index("the sim is there")
    wait_for(lambda: "left rob1a://127.0.0.1:19999" in bridge_text(), bridge_text)   # its simxFinish
    assert "a client connected from 127.0.0.1:" in text and "to rob1a://127.0.0.1:19999" in text

    # A port nothing listens on: the program's own exit code, and one line saying so at once.
    port = free_port()
    program = vrep_run(folder, NO_SERVER, str(port))
    _, stderr = program.communicate(timeout=60)
    assert program.returncode == 5
    assert f"simxStart('127.0.0.1', {port}, ...) returned -1: nothing listens on 127.0.0.1:{port}" in stderr
    assert "19997 and 19999" in stderr and "Traceback" not in stderr

    # The official client sent to a legacy port: the bridge names it, vrep-run says what is wrong.
    program = vrep_run(folder, ZMQ_ON_A_LEGACY_PORT)
    try:
        assert program.stderr is not None
        line = program.stderr.readline()   # the client itself would wait for ever, silently
        assert "tcp://127.0.0.1:19997 closed the program's ZMQ connection" in line, line
    finally:
        stop(program)
    wait_for(lambda: "does not speak rob1a's framing" in bridge_text(), bridge_text)
    assert "to rob1a://127.0.0.1:19997" in bridge_text().split("does not speak rob1a's framing")[1].splitlines()[0]
