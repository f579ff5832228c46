"""Speed of the V-REP front ends, as a multiple of real time: over ROS, and alone.

One 50 ms tick = 16 sonar reads + 2 wheel commands + 1 position read + 1 step, through:
- the official ZMQ client (``coppeliasim-zmqremoteapi-client``) in stepping mode (20
  requests per tick), and student-style: no stepping mode, the loop paced by ``time.sleep``
  (20 ZMQ requests, plus the sim clock's reads and sleep over rob1a://);
- the legacy ``vrep`` module: student-style (streamed sonars and position, one-shot wheel
  commands, a loop paced by ``time.sleep``), and synchronous (paused communication for the
  two wheels, ``simxSynchronousTrigger``);
- a Lua child script (reads in ``sysCall_sensing``, commands in ``sysCall_actuation``).

Over ROS (the real paths, the figures the targets are about), in ONE invocation: the Rob1A
stack (lite1, the stock lite scenario: sim, filters, control, recording), the P3-DX stock
stack (p3dx_arena, ``p3dx_wall_follow``), and each front end as the controller of a whole
``rob1a run`` on p3dx_arena in fast lockstep (sim node, program bridge, recorder, monitor;
``--program`` for the ZMQ and legacy programs, a child process; ``--lua`` for the script),
``--rounds`` alternating rounds of each, each figure's median kept (a steady figure is the
difference of a long and a short run: on a loaded machine one round can be far off either
way). Printed: the run's running real-time factor (first tick to
result, from summary.json; n/a for a run that ended without a result, as the stock scenario
cut off by a short ``--max-time`` does), for the programs also their own steady rate (wall
clock read with ``os.times``, which the sim-time patch leaves alone, from their 20th tick
on), the steady state's sim seconds per wall and per CPU second (a short run's taken off),
and that steady wall rate as a ratio to the P3-DX stock stack's, plus P3-DX stack / Rob1A
stack: ratios measured side by side say what a front end costs whatever the machine's load.
Targets (issue 26): ZMQ programs >= 0.3x and legacy programs >= 1x the P3-DX stack; the
P3-DX stack >= 60 % of the Rob1A stack. A figure that could not be measured is n/a, never
divided by.

Alone (``SimulationLink``, no ROS): the server in this process, the clients in a child
(the official client over ZMQ, against rob1a's ZMTP server as a run serves it and against
a libzmq REP socket as the bridge by hand does; the legacy module over rob1a's own
transport, rob1a://, as ``rob1a run`` and the servers' legacy port give it); the simulator
core alone and the raw round trips between two processes, ZMQ REQ/REP and rob1a:// (the
floors under every remote call), and the official client's own cost: a call against a
server that does nothing, a libzmq REP socket and rob1a's ZMTP server on a plain socket.

Targets (DESIGN.md): ZMQ >= 20x, legacy and Lua >= 50x.

    python bench/vrep_api.py [--ticks 400] [--sim-time 60] [--rounds 3] [--no-ros | --no-alone]
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import cbor2
import zmq

from rob1a_vrep import ObjectModel, RemoteApiHandler, SimulationLink, ZmqServer
from rob1a_vrep.launch import legacy_folder
from rob1a_vrep.lua_host import ChildScript
from rob1a_vrep.stream_transport import StreamServer
from rob1a_vrep.zmtp_transport import ZmtpServer

TICK = 0.05
TARGETS = {"zmq (official client)": 20.0, "legacy vrep module": 50.0, "lua child script": 50.0}

ZMQ_CLIENT = """
import sys, time
from coppeliasim_zmqremoteapi_client import RemoteAPIClient
sim = RemoteAPIClient("127.0.0.1", int(sys.argv[1])).require("sim")
ticks = int(sys.argv[2])
left, right = sim.getObject("/PioneerP3DX/leftMotor"), sim.getObject("/PioneerP3DX/rightMotor")
body = sim.getObject("/PioneerP3DX")
sonars = [sim.getObject(f"/PioneerP3DX/ultrasonicSensor[{i}]") for i in range(16)]
sim.setStepping(True)
start = time.perf_counter()
for i in range(ticks):
    z = [sim.readProximitySensor(h)[1] for h in sonars]
    sim.setJointTargetVelocity(left, 3.0)
    sim.setJointTargetVelocity(right, 2.5)
    sim.getObjectPosition(body, -1)
    sim.step()
print(time.perf_counter() - start)
"""

LEGACY_CLIENT = """
import sys, time
sys.path.insert(0, sys.argv[3])
import vrep
cid = vrep.simxStart("127.0.0.1", int(sys.argv[1]), True, True, 5000, 5)
ticks = int(sys.argv[2])
_, left = vrep.simxGetObjectHandle(cid, "Pioneer_p3dx_leftMotor", vrep.simx_opmode_blocking)
_, right = vrep.simxGetObjectHandle(cid, "Pioneer_p3dx_rightMotor", vrep.simx_opmode_blocking)
_, body = vrep.simxGetObjectHandle(cid, "Pioneer_p3dx", vrep.simx_opmode_blocking)
sonars = [vrep.simxGetObjectHandle(cid, f"Pioneer_p3dx_ultrasonicSensor{i}", vrep.simx_opmode_blocking)[1]
          for i in range(1, 17)]
for h in sonars:
    vrep.simxReadProximitySensor(cid, h, vrep.simx_opmode_streaming)
vrep.simxGetObjectPosition(cid, body, -1, vrep.simx_opmode_streaming)
vrep.simxSynchronous(cid, True)
start = time.perf_counter()
for i in range(ticks):
    z = [vrep.simxReadProximitySensor(cid, h, vrep.simx_opmode_buffer) for h in sonars]
    vrep.simxPauseCommunication(cid, True)
    vrep.simxSetJointTargetVelocity(cid, left, 3.0, vrep.simx_opmode_oneshot)
    vrep.simxSetJointTargetVelocity(cid, right, 2.5, vrep.simx_opmode_oneshot)
    vrep.simxPauseCommunication(cid, False)
    vrep.simxGetObjectPosition(cid, body, -1, vrep.simx_opmode_buffer)
    vrep.simxSynchronousTrigger(cid)
print(time.perf_counter() - start)
"""

# The same ticks as programs of a rob1a run: they loop until the run is over and print their
# own steady rate (ticks per wall second from their 20th tick, os.times: not sim time).
ZMQ_PROGRAM = """
import os
from coppeliasim_zmqremoteapi_client import RemoteAPIClient
sim = RemoteAPIClient().require("sim")
left, right = sim.getObject("/PioneerP3DX/leftMotor"), sim.getObject("/PioneerP3DX/rightMotor")
body = sim.getObject("/PioneerP3DX")
sonars = [sim.getObject(f"/PioneerP3DX/ultrasonicSensor[{i}]") for i in range(16)]
sim.setStepping(True)
ticks, t20 = 0, None
while sim.getSimulationState() != sim.simulation_stopped:
    z = [sim.readProximitySensor(h)[1] for h in sonars]
    sim.setJointTargetVelocity(left, 0.0)
    sim.setJointTargetVelocity(right, 0.0)
    sim.getObjectPosition(body, -1)
    sim.step()
    ticks += 1
    if ticks == 20:
        t20 = os.times().elapsed
print("steady", (ticks - 20) * 0.05 / (os.times().elapsed - t20), flush=True)
"""

LEGACY_PROGRAM = """
import os
import vrep
cid = vrep.simxStart("127.0.0.1", 19997, True, True, 5000, 5)
_, left = vrep.simxGetObjectHandle(cid, "Pioneer_p3dx_leftMotor", vrep.simx_opmode_blocking)
_, right = vrep.simxGetObjectHandle(cid, "Pioneer_p3dx_rightMotor", vrep.simx_opmode_blocking)
_, body = vrep.simxGetObjectHandle(cid, "Pioneer_p3dx", vrep.simx_opmode_blocking)
sonars = [vrep.simxGetObjectHandle(cid, f"Pioneer_p3dx_ultrasonicSensor{i}", vrep.simx_opmode_blocking)[1]
          for i in range(1, 17)]
for h in sonars:
    vrep.simxReadProximitySensor(cid, h, vrep.simx_opmode_streaming)
vrep.simxGetObjectPosition(cid, body, -1, vrep.simx_opmode_streaming)
vrep.simxSynchronous(cid, True)
ticks, t20 = 0, None
try:
    while vrep.simxGetConnectionId(cid) != -1:
        z = [vrep.simxReadProximitySensor(cid, h, vrep.simx_opmode_buffer) for h in sonars]
        vrep.simxPauseCommunication(cid, True)
        vrep.simxSetJointTargetVelocity(cid, left, 0.0, vrep.simx_opmode_oneshot)
        vrep.simxSetJointTargetVelocity(cid, right, 0.0, vrep.simx_opmode_oneshot)
        vrep.simxPauseCommunication(cid, False)
        vrep.simxGetObjectPosition(cid, body, -1, vrep.simx_opmode_buffer)
        vrep.simxSynchronousTrigger(cid)
        ticks += 1
        if ticks == 20:
            t20 = os.times().elapsed
finally:
    print("steady", (ticks - 20) * 0.05 / (os.times().elapsed - t20), flush=True)
"""

# Student-style programs (seed 002's fixed-period loop): read the 16 sonars and the position,
# set both wheels, sleep what is left of the 50 ms period (time.* follow sim time in a run).
ZMQ_STUDENT_PROGRAM = """
import os, time
from coppeliasim_zmqremoteapi_client import RemoteAPIClient
sim = RemoteAPIClient().require("sim")
left, right = sim.getObject("/PioneerP3DX/leftMotor"), sim.getObject("/PioneerP3DX/rightMotor")
body = sim.getObject("/PioneerP3DX")
sonars = [sim.getObject(f"/PioneerP3DX/ultrasonicSensor[{i}]") for i in range(16)]
ticks, t20, overruns = 0, None, 0
try:
    while sim.getSimulationState() != sim.simulation_stopped:
        start = time.time()
        dist = []
        for h in sonars:
            state, d, point, obj, normal = sim.readProximitySensor(h)
            dist.append(d if state > 0 else 1.0)
        x, y, z = sim.getObjectPosition(body, -1)
        v = 0.0 if min(dist) < 2.0 else 0.1
        sim.setJointTargetVelocity(left, v)
        sim.setJointTargetVelocity(right, v)
        elapsed = time.time() - start
        if elapsed > 0.05:
            overruns += 1
        time.sleep(max(0.0, 0.05 - elapsed))
        ticks += 1
        if ticks == 20:
            t20 = os.times().elapsed
finally:
    print("steady", (ticks - 20) * 0.05 / (os.times().elapsed - t20), flush=True)
"""

LEGACY_STUDENT_PROGRAM = """
import os, time
import vrep
cid = vrep.simxStart("127.0.0.1", 19997, True, True, 5000, 5)
_, left = vrep.simxGetObjectHandle(cid, "Pioneer_p3dx_leftMotor", vrep.simx_opmode_blocking)
_, right = vrep.simxGetObjectHandle(cid, "Pioneer_p3dx_rightMotor", vrep.simx_opmode_blocking)
_, body = vrep.simxGetObjectHandle(cid, "Pioneer_p3dx", vrep.simx_opmode_blocking)
sonars = [vrep.simxGetObjectHandle(cid, f"Pioneer_p3dx_ultrasonicSensor{i}", vrep.simx_opmode_blocking)[1]
          for i in range(1, 17)]
for h in sonars:
    vrep.simxReadProximitySensor(cid, h, vrep.simx_opmode_streaming)
vrep.simxGetObjectPosition(cid, body, -1, vrep.simx_opmode_streaming)
ticks, t20 = 0, None
try:
    while vrep.simxGetConnectionId(cid) != -1:
        start = time.time()
        dist = []
        for h in sonars:
            code, state, point, obj, normal = vrep.simxReadProximitySensor(cid, h, vrep.simx_opmode_buffer)
            dist.append(point[2] if state else 1.0)
        code, pos = vrep.simxGetObjectPosition(cid, body, -1, vrep.simx_opmode_buffer)
        v = 0.0 if min(dist) < 2.0 else 0.1
        vrep.simxSetJointTargetVelocity(cid, left, v, vrep.simx_opmode_oneshot)
        vrep.simxSetJointTargetVelocity(cid, right, v, vrep.simx_opmode_oneshot)
        time.sleep(max(0.0, 0.05 - (time.time() - start)))
        ticks += 1
        if ticks == 20:
            t20 = os.times().elapsed
finally:
    print("steady", (ticks - 20) * 0.05 / (os.times().elapsed - t20), flush=True)
"""

LUA_SCRIPT = """
function sysCall_init()
    s = {}
    for i = 1, 16 do s[i] = sim.getObject('/PioneerP3DX/ultrasonicSensor[' .. (i - 1) .. ']') end
    l, r = sim.getObject('/PioneerP3DX/leftMotor'), sim.getObject('/PioneerP3DX/rightMotor')
    body = sim.getObject('/PioneerP3DX')
end
function sysCall_sensing()
    for i = 1, 16 do local res, dist = sim.readProximitySensor(s[i]) end
    local p = sim.getObjectPosition(body, -1)
end
function sysCall_actuation()
    sim.setJointTargetVelocity(l, 3.0)
    sim.setJointTargetVelocity(r, 2.5)
end
"""


def _link(ticks: int) -> SimulationLink:
    return SimulationLink("p3dx", "basic", 1, time_limit=(ticks + 10) * TICK)


def bench_core(ticks: int) -> float:
    link = _link(ticks)
    link.set_wheel_speeds(3.0, 2.5)
    start = time.perf_counter()
    for _ in range(ticks):
        link.step()
        link.readings()
    return ticks * TICK / (time.perf_counter() - start)


def bench_subprocess(code: str, ticks: int, *, stream: bool = False, libzmq: bool = False) -> float:
    """The client ``code`` in a child against a server here: ZMQ (ZMTP on a plain socket, as
    ``rob1a run`` serves it; ``libzmq``: a libzmq REP socket, as the bridge by hand), or with
    ``stream`` rob1a's own transport (rob1a://, what the legacy modules get from ``rob1a run``
    and the servers' legacy port)."""
    handler = RemoteApiHandler(ObjectModel(_link(ticks)))
    server: ZmqServer | ZmtpServer | StreamServer
    if stream:
        server = StreamServer(handler, "rob1a://127.0.0.1:0")
    else:
        server = (ZmqServer if libzmq else ZmtpServer)(handler, "tcp://127.0.0.1:0")
    port = server.endpoint.rsplit(":", 1)[1]
    env = dict(os.environ, ROB1A_VREP_ENDPOINT=server.endpoint) if stream else None
    proc = subprocess.Popen([sys.executable, "-c", code, port, str(ticks), str(legacy_folder())],
                            stdout=subprocess.PIPE, text=True, env=env)
    try:
        server.serve(until=lambda: proc.poll() is not None, timeout_s=600, poll_ms=5)
        out, _ = proc.communicate(timeout=30)
    finally:
        server.close()
    if proc.returncode != 0:
        raise SystemExit(f"client failed with exit code {proc.returncode}")
    return ticks * TICK / float(out.strip().splitlines()[-1])


def bench_lua(ticks: int) -> float:
    script = ChildScript(ObjectModel(_link(ticks)), LUA_SCRIPT)
    script.init()
    start = time.perf_counter()
    for _ in range(ticks):
        script.tick()
    return ticks * TICK / (time.perf_counter() - start)


def raw_stream_round_trip_us(count: int = 1000) -> float:
    """The same ping-pong over rob1a's own transport (a plain socket, no libzmq threads)."""
    class Echo:
        def handle(self, raw: bytes) -> bytes:
            return raw

    server = StreamServer(Echo(), "rob1a://127.0.0.1:0")
    code = ("import time, sys\nfrom rob1a_vrep.stream_transport import StreamConnection\n"
            f"c = StreamConnection({server.endpoint!r}); c.call(b'x', 10)\n"
            f"t = time.perf_counter()\nfor _ in range({count}): c.call(b'x', 10)\n"
            "print((time.perf_counter() - t) / " + str(count) + " * 1e6)\n")
    proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    server.serve(until=lambda: proc.poll() is not None, timeout_s=60, poll_ms=5)
    out, _ = proc.communicate(timeout=60)
    server.close()
    return float(out)


_CANNED_REPLY = cbor2.dumps({"ret": [1, 0.5, [0.0, 0.0, 0.5], 17, [0.0, 0.0, -1.0]]})
"""What the do-nothing servers send back: a readProximitySensor value."""


def _floor_client(port: int, count: int) -> subprocess.Popen:
    """The official client in a child: one call, then ``count`` timed calls to ``port``; it
    prints microseconds per call."""
    code = ("import time\nfrom coppeliasim_zmqremoteapi_client import RemoteAPIClient\n"
            f"c = RemoteAPIClient('127.0.0.1', {port}); c.call('sim.getSimulationTime', [])\n"
            f"t = time.perf_counter()\nfor _ in range({count}): c.call('sim.readProximitySensor', [18])\n"
            f"print((time.perf_counter() - t) / {count} * 1e6)\n")
    return subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)


def official_client_floor_us(count: int = 2000) -> float:
    """The official client's own cost: microseconds per ``call`` against a ZMQ server that does
    nothing (a REP socket sending back one canned reply). No server can answer it faster, so
    20 calls a tick cap the ZMQ front end at 50 ms / (20 x this)."""
    rep = zmq.Context.instance().socket(zmq.REP)
    proc = _floor_client(rep.bind_to_random_port("tcp://127.0.0.1"), count)
    for _ in range(count + 1):
        rep.recv()
        rep.send(_CANNED_REPLY)
    out, _ = proc.communicate(timeout=60)
    rep.close()
    return float(out)


class _Canned:
    """A handler that answers every request with :data:`_CANNED_REPLY`."""

    def handle(self, raw: bytes) -> bytes:
        return _CANNED_REPLY


def official_client_floor_without_libzmq_us(count: int = 2000) -> float:
    """The same floor against rob1a's ZMTP server on a plain socket (a run's ZMQ server,
    :class:`ZmtpServer`) with the do-nothing handler: no libzmq thread wakes on the server's
    side, what any server could give at best."""
    server = ZmtpServer(_Canned(), "tcp://127.0.0.1:0")
    proc = _floor_client(int(server.endpoint.rsplit(":", 1)[1]), count)
    server.serve(until=lambda: proc.poll() is not None, timeout_s=60, poll_ms=5)
    out, _ = proc.communicate(timeout=60)
    server.close()
    return float(out)


def raw_round_trip_us(count: int = 1000) -> float:
    """REQ/REP ping-pong between this process and a child: microseconds per round trip."""
    rep = zmq.Context.instance().socket(zmq.REP)
    port = rep.bind_to_random_port("tcp://127.0.0.1")
    code = (f"import zmq, time\nc = zmq.Context().socket(zmq.REQ); c.connect('tcp://127.0.0.1:{port}')\n"
            f"t = time.perf_counter()\nfor _ in range({count}): c.send(b'x'); c.recv()\n"
            "print((time.perf_counter() - t) / " + str(count) + " * 1e6)\n")
    proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    for _ in range(count):
        rep.send(rep.recv())
    out, _ = proc.communicate(timeout=60)
    rep.close()
    return float(out)


SHORT_RUN_S = 3.0
"""Sim seconds of the short run whose CPU time (start-up, shutdown, summary, plot) is taken
off the long run's, so the CPU figure is the steady state's."""


def _children_cpu() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)   # every reaped descendant: runner and program
    return usage.ru_utime + usage.ru_stime


@dataclass(frozen=True)
class RunFigures:
    """What one front end's pair of runs measured; None where a figure was not measured."""

    running: float | None   # the long run's running real-time factor (summary.json; None: no result)
    steady: float | None    # the program's own steady rate (program.log), programs only
    wall: float | None      # sim seconds per wall second of the long run minus the short one
    cpu: float | None       # sim seconds per CPU second of the long run minus the short one


def _per_second(sim_s: float, seconds: float) -> float | None:
    """sim_s / seconds, or None when the denominator was not measured (none, or not positive)."""
    return sim_s / seconds if seconds > 0 else None


def _run_once(cmd: list[str], out: Path) -> tuple[dict, float, float | None]:
    """One ``rob1a run``: its summary, the CPU it and its program took, the program's steady rate."""
    cpu = _children_cpu()
    subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, timeout=900, check=False)
    cpu = _children_cpu() - cpu
    summary = json.loads((out / "summary.json").read_text())
    steady = None
    log = out / "program.log"
    if log.is_file():
        lines = [line for line in log.read_text().splitlines() if line.startswith("steady ")]
        steady = float(lines[-1].split()[1]) if lines else None
    return summary, cpu, steady


def bench_run(folder: Path, name: str, args: list[str], sim_time: float, scene: str = "p3dx_arena") -> RunFigures:
    """A whole ``rob1a run`` in fast lockstep (a child process, as a user starts it), once for
    ``sim_time`` and once for :data:`SHORT_RUN_S`. The running real-time factor exists only
    for a run that ended with a result (a stock scenario cut off by ``--max-time`` has none);
    the wall and CPU figures of the steady state (the short run taken off) always can be."""
    runs = []
    for label, limit in ((name, sim_time), (f"{name}-short", SHORT_RUN_S)):
        out = folder / label
        cmd = [sys.executable, "-m", "rob1a_bringup.cli", "run", "--quiet", "--scene", scene, "--seed", "1",
               "--max-time", str(limit), "-o", str(out), *args]
        runs.append(_run_once(cmd, out))
    (long, cpu_long, steady), (short, cpu_short, _) = runs
    sim = float(long["run_sim_time_s"]) - float(short["run_sim_time_s"])
    running = long.get("real_time_factor")
    return RunFigures(running=float(running) if running else None, steady=steady,
                      wall=_per_second(sim, float(long["wall_time_s"]) - float(short["wall_time_s"])),
                      cpu=_per_second(sim, cpu_long - cpu_short))


def _x(value: float | None, width: int = 6) -> str:
    """A factor, or n/a for one not measured."""
    return f"{value:{width}.1f}x" if value is not None else f"{'n/a':>{width + 1}s}"


def _met(value: float | None, target: float) -> str:
    return "not measured" if value is None else "met" if value >= target else "NOT met"


def _ratio(value: float | None, reference: float | None) -> str:
    """value / reference, or n/a when either was not measured."""
    return f"{value / reference:5.2f}" if value is not None and reference else "  n/a"


P3DX_STACK = "P3-DX stock stack"
ROB1A_STACK = "Rob1A stack"
RATIO_TARGETS = {"legacy": 1.0, "zmq": 0.3}
"""The issue's targets, as a ratio to the P3-DX stock stack's steady wall rate (same invocation)."""


def ros_entries(folder: Path) -> dict[str, tuple[str, list[str]]]:
    """What runs over ROS: name -> (scene, rob1a run arguments); the programs written to ``folder``."""
    files = {"zmq_tick.py": ZMQ_PROGRAM, "zmq_student.py": ZMQ_STUDENT_PROGRAM, "legacy_tick.py": LEGACY_PROGRAM,
             "legacy_student.py": LEGACY_STUDENT_PROGRAM, "lua_tick.lua": LUA_SCRIPT}
    for file, text in files.items():
        (folder / file).write_text(text)
    program = {name: ["--lua" if name.endswith(".lua") else "--program", str(folder / name)] for name in files}
    return {
        ROB1A_STACK: ("lite1", ["--scenario", "lite"]),
        P3DX_STACK: ("p3dx_arena", ["--scenario", "p3dx_wall_follow"]),
        "legacy, student-style (sleep)": ("p3dx_arena", program["legacy_student.py"]),
        "legacy, synchronous trigger": ("p3dx_arena", program["legacy_tick.py"]),
        "zmq, official client, 20/tick": ("p3dx_arena", program["zmq_tick.py"]),
        "zmq, student-style (sleep)": ("p3dx_arena", program["zmq_student.py"]),
        "lua child script": ("p3dx_arena", program["lua_tick.lua"]),
    }


def _median(values: list[float | None]) -> float | None:
    measured = [v for v in values if v is not None]
    return statistics.median(measured) if measured else None


def _typical(figures: list[RunFigures]) -> RunFigures:
    """Each figure's median over the rounds: the steady figures are differences of two runs
    (a long and a short one), so on a loaded machine one round can be far off either way,
    and the best of them would pick exactly that round."""
    return RunFigures(running=_median([f.running for f in figures]), steady=_median([f.steady for f in figures]),
                      wall=_median([f.wall for f in figures]), cpu=_median([f.cpu for f in figures]))


def bench_ros(sim_time: float, rounds: int) -> None:
    """The stacks and the front ends over ROS, each as a ratio to the P3-DX stock stack."""
    with tempfile.TemporaryDirectory(prefix="rob1a-bench-vrep-") as tmp:
        folder = Path(tmp)
        entries = ros_entries(folder)
        print(f"over ROS: rob1a run --max-time {sim_time:g}, fast lockstep, one process, recorded; the median of "
              f"{rounds} alternating rounds")
        print("  running: the run's running real-time factor (n/a: no result); own: the program's steady rate;")
        print("  wall, cpu: sim seconds per wall / CPU second (runner + program) of the steady state (a")
        print(f"  {SHORT_RUN_S:g} s run's taken off); x P3-DX: the steady wall rate over the P3-DX stock stack's")
        measured: dict[str, list[RunFigures]] = {name: [] for name in entries}
        for r in range(rounds):
            for i, (name, (scene, args)) in enumerate(entries.items()):
                measured[name].append(bench_run(folder, f"r{r}-{i}", args, sim_time, scene))
        best = {name: _typical(figures) for name, figures in measured.items()}
        reference = best[P3DX_STACK].wall
        for name, run in best.items():
            own = f"(own {_x(run.steady)})" if run.steady is not None else " " * 13
            kind = next((k for k in RATIO_TARGETS if name.startswith(k)), None)
            target = f"   (target >= {RATIO_TARGETS[kind]:.1f}x P3-DX)" if kind else ""
            scene = entries[name][0]
            print(f"  {name:30s} {scene:10s} running {_x(run.running)} {own} wall {_x(run.wall)} "
                  f"cpu {_x(run.cpu)}  x P3-DX {_ratio(run.wall, reference)}{target}")
        print(f"  {P3DX_STACK} / {ROB1A_STACK}: {_ratio(reference, best[ROB1A_STACK].wall)} "
              "(target >= 0.60, the P3-DX stack's own issue)")
    print(f"  (load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores while measuring)")


def main() -> None:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--ticks", type=int, default=400, help="ticks per front end alone (default 400 = 20 s)")
    parser.add_argument("--sim-time", type=float, default=60.0, help="sim seconds of each run over ROS (default 60)")
    parser.add_argument("--rounds", type=int, default=3, help="alternating rounds over ROS, the median kept (default 3)")
    parser.add_argument("--no-ros", action="store_true", help="only the front ends alone (no rob1a run)")
    parser.add_argument("--no-alone", action="store_true", help="only the runs over ROS")
    ns = parser.parse_args()
    if not ns.no_ros:
        bench_ros(ns.sim_time, max(1, ns.rounds))
    if ns.no_alone:
        return
    print("alone (SimulationLink, no ROS):")
    rtt = raw_round_trip_us()
    print(f"raw zmq REQ/REP round trip between processes: {rtt:.0f} us "
          f"(20 per tick -> at most {TICK / (20 * rtt * 1e-6):.0f}x for 20 requests a tick)")
    print(f"raw rob1a:// round trip between processes:    {raw_stream_round_trip_us():.0f} us "
          "(the legacy modules' transport)")
    floor = official_client_floor_us()
    print(f"official client against a server that does nothing: {floor:.0f} us a call "
          f"(20 a tick -> at most {TICK / (20 * floor * 1e-6):.1f}x with this server's libzmq)")
    floor = official_client_floor_without_libzmq_us()
    print(f"  ... against rob1a's ZMTP server on a plain socket (no libzmq on the server's side): {floor:.0f} us a call "
          f"(at most {TICK / (20 * floor * 1e-6):.1f}x, whatever the server)")
    print(f"simulator core alone (P3-DX, 16 sonars):      {bench_core(ns.ticks):7.1f}x real time")
    results = {
        "zmq (official client)": bench_subprocess(ZMQ_CLIENT, ns.ticks),
        "zmq, libzmq REP server": bench_subprocess(ZMQ_CLIENT, ns.ticks, libzmq=True),
        "legacy vrep module": bench_subprocess(LEGACY_CLIENT, ns.ticks, stream=True),
        "lua child script": bench_lua(ns.ticks),
    }
    for name, ratio in results.items():
        target = TARGETS.get(name, TARGETS["zmq (official client)"])
        print(f"{name:24s} {ratio:7.1f}x real time   (target >= {target:.0f}x: "
              f"{'met' if ratio >= target else 'NOT met'})")


if __name__ == "__main__":
    main()
