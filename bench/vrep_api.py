"""Speed of the V-REP front ends, as a multiple of real time: over ROS, and alone.

One 50 ms tick = 16 sonar reads + 2 wheel commands + 1 position read + 1 step, through:
- the official ZMQ client (``coppeliasim-zmqremoteapi-client``) in stepping mode (21
  requests per tick), and student-style: no stepping mode, the loop paced by ``time.sleep``
  (20 requests, plus the sleep; the sim clock's reads need no round trip);
- the legacy ``vrep`` module: student-style (streamed sonars and position, one-shot wheel
  commands, a loop paced by ``time.sleep``), and synchronous (paused communication for the
  two wheels, ``simxSynchronousTrigger``);
- a Lua child script (reads in ``sysCall_sensing``, commands in ``sysCall_actuation``).

Over ROS (the real paths, the figures the targets are about), in ONE invocation: the Rob1A
stack (lite1, the stock lite scenario: sim, filters, control, recording), the P3-DX stock
stack (p3dx_arena, ``p3dx_wall_follow``), and each front end as the controller of a whole
``rob1a run`` on p3dx_arena in fast lockstep (sim node, program bridge, recorder, monitor;
``--program`` for the ZMQ and legacy programs, a child process; ``--lua`` for the script),
``--rounds`` rounds of each, alternating the order, each figure's median kept. Printed:
each run's running real-time factor (first tick to result, summary.json: start-up and
shutdown left out; the stacks run to their own result, the programs to ``--sim-time``,
where their result comes); for the programs also their own steady rate (wall clock read
with ``os.times``, which the sim-time patch leaves alone, from their 20th tick on) and the
steady state's sim seconds per wall second (a short run's taken off, so start-up cancels
out: both runs of a program end the same way, a stack's do not, see :func:`bench_run`);
for all, sim seconds per CPU second (runner and program) of the steady state. Compared,
as a ratio to the P3-DX stock stack's running figure: each program's steady wall rate, each
stack's running figure (as ``bench/p3dx_stack.py`` compares the stacks), and P3-DX stack /
Rob1A stack: ratios measured side by side say what a front end costs whatever the
machine's load. Beneath, each ratio round by round (a round's figure over the same round's
P3-DX stack) and their median: the spread says how far one invocation's ratio can be
trusted on a shared machine (one afternoon here: 0.91-1.45 for one program in three rounds). Targets (issue 26): ZMQ programs >= 0.3x and legacy programs >= 1x the
P3-DX stack; the P3-DX stack >= 60 % of the Rob1A stack. A figure that could not be
measured is n/a, never divided by.

Alone (``SimulationLink``, no ROS): the server in this process, the clients in a child
(the official client over ZMQ, against rob1a's ZMTP server and against a libzmq REP socket
as the bridge by hand does, and over rob1a:// as ``rob1a run`` carries it; the legacy module
over rob1a's own transport, rob1a://, as ``rob1a run`` and the servers' legacy port give
it); the simulator core alone and the raw round trips between two processes, ZMQ REQ/REP
and rob1a:// (the floors under every remote call), and the official client's own cost: a
call against a server that does nothing, a libzmq REP socket, rob1a's ZMTP server on a
plain socket, and over rob1a://.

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

def _indent(text: str, spaces: int) -> str:
    return "".join(" " * spaces + line + "\n" for line in text.strip("\n").splitlines())


# The handles every ZMQ / legacy program takes first; {connect} is the client's address.
ZMQ_SETUP = """
from coppeliasim_zmqremoteapi_client import RemoteAPIClient
sim = RemoteAPIClient({connect}).require("sim")
left, right = sim.getObject("/PioneerP3DX/leftMotor"), sim.getObject("/PioneerP3DX/rightMotor")
body = sim.getObject("/PioneerP3DX")
sonars = [sim.getObject(f"/PioneerP3DX/ultrasonicSensor[{{i}}]") for i in range(16)]
"""
LEGACY_SETUP = """
import vrep
cid = vrep.simxStart({connect}, True, True, 5000, 5)
_, left = vrep.simxGetObjectHandle(cid, "Pioneer_p3dx_leftMotor", vrep.simx_opmode_blocking)
_, right = vrep.simxGetObjectHandle(cid, "Pioneer_p3dx_rightMotor", vrep.simx_opmode_blocking)
_, body = vrep.simxGetObjectHandle(cid, "Pioneer_p3dx", vrep.simx_opmode_blocking)
sonars = [vrep.simxGetObjectHandle(cid, f"Pioneer_p3dx_ultrasonicSensor{{i}}", vrep.simx_opmode_blocking)[1]
          for i in range(1, 17)]
for h in sonars:
    vrep.simxReadProximitySensor(cid, h, vrep.simx_opmode_streaming)
vrep.simxGetObjectPosition(cid, body, -1, vrep.simx_opmode_streaming)
"""

# One tick of each front end ({left}, {right}: the wheel speeds' text).
ZMQ_TICK = """
z = [sim.readProximitySensor(h)[1] for h in sonars]
sim.setJointTargetVelocity(left, {left})
sim.setJointTargetVelocity(right, {right})
sim.getObjectPosition(body, -1)
sim.step()
"""
LEGACY_TICK = """
z = [vrep.simxReadProximitySensor(cid, h, vrep.simx_opmode_buffer) for h in sonars]
vrep.simxPauseCommunication(cid, True)
vrep.simxSetJointTargetVelocity(cid, left, {left}, vrep.simx_opmode_oneshot)
vrep.simxSetJointTargetVelocity(cid, right, {right}, vrep.simx_opmode_oneshot)
vrep.simxPauseCommunication(cid, False)
vrep.simxGetObjectPosition(cid, body, -1, vrep.simx_opmode_buffer)
vrep.simxSynchronousTrigger(cid)
"""
# Student-style ticks (seed 002's fixed-period loop): read the 16 sonars and the position,
# set both wheels, sleep what is left of the 50 ms period (time.* follow sim time in a run).
ZMQ_STUDENT_TICK = """
start = time.time()
dist = []
for h in sonars:
    state, d, point, obj, normal = sim.readProximitySensor(h)
    dist.append(d if state > 0 else 1.0)
x, y, z = sim.getObjectPosition(body, -1)
v = 0.0 if min(dist) < 2.0 else 0.1
sim.setJointTargetVelocity(left, v)
sim.setJointTargetVelocity(right, v)
time.sleep(max(0.0, 0.05 - (time.time() - start)))
"""
LEGACY_STUDENT_TICK = """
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
"""


def alone_client(setup: str, connect: str, start: str, tick: str) -> str:
    """A client for the figures alone: argv = port, ticks, legacy folder; it prints the
    seconds its ``ticks`` took."""
    return ("import sys, time\nsys.path.insert(0, sys.argv[3])\n" + setup.format(connect=connect) + start
            + "ticks = int(sys.argv[2])\nstart = time.perf_counter()\nfor i in range(ticks):\n"
            + _indent(tick.format(left="3.0", right="2.5"), 4) + "print(time.perf_counter() - start)\n")


def run_program(setup: str, connect: str, start: str, running: str, tick: str) -> str:
    """A program of a rob1a run: it loops while ``running`` and prints its own steady rate
    (ticks per wall second from its 20th tick, os.times: not sim time)."""
    return ("import os, time\n" + setup.format(connect=connect) + start + "ticks, t20 = 0, None\ntry:\n"
            + f"    while {running}:\n" + _indent(tick.format(left="0.0", right="0.0"), 8)
            + "        ticks += 1\n        if ticks == 20:\n            t20 = os.times().elapsed\nfinally:\n"
            + '    print("steady", (ticks - 20) * 0.05 / (os.times().elapsed - t20), flush=True)\n')


ALONE = '"127.0.0.1", int(sys.argv[1])'
ZMQ_IN_RUN, LEGACY_IN_RUN = "", '"127.0.0.1", 19997'
ZMQ_RUNNING = "sim.getSimulationState() != sim.simulation_stopped"
LEGACY_RUNNING = "vrep.simxGetConnectionId(cid) != -1"
STEPPING, SYNCHRONOUS = "sim.setStepping(True)\n", "vrep.simxSynchronous(cid, True)\n"

ZMQ_CLIENT = alone_client(ZMQ_SETUP, ALONE, STEPPING, ZMQ_TICK)
LEGACY_CLIENT = alone_client(LEGACY_SETUP, ALONE, SYNCHRONOUS, LEGACY_TICK)
ZMQ_PROGRAM = run_program(ZMQ_SETUP, ZMQ_IN_RUN, STEPPING, ZMQ_RUNNING, ZMQ_TICK)
LEGACY_PROGRAM = run_program(LEGACY_SETUP, LEGACY_IN_RUN, SYNCHRONOUS, LEGACY_RUNNING, LEGACY_TICK)
ZMQ_STUDENT_PROGRAM = run_program(ZMQ_SETUP, ZMQ_IN_RUN, "", ZMQ_RUNNING, ZMQ_STUDENT_TICK)
LEGACY_STUDENT_PROGRAM = run_program(LEGACY_SETUP, LEGACY_IN_RUN, "", LEGACY_RUNNING,
                                     LEGACY_STUDENT_TICK)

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


def _over_stream(code: str, endpoint: str, stream_endpoint: str) -> str:
    """``code`` with the official client's requests over ``stream_endpoint`` (rob1a://), as
    ``rob1a_vrep.launch --zmq-over-stream`` gives a program of a run."""
    return (f"from rob1a_vrep.launch import redirect_default_port\n"
            f"redirect_default_port({endpoint!r}, over={stream_endpoint!r})\n" + code)


def bench_subprocess(code: str, ticks: int, *, stream: bool = False, libzmq: bool = False,
                     over_stream: bool = False) -> float:
    """The client ``code`` in a child against a server here: ZMQ (ZMTP on a plain socket;
    ``libzmq``: a libzmq REP socket, as the bridge by hand), with ``stream`` rob1a's own
    transport (rob1a://, what the legacy modules get from ``rob1a run`` and the servers'
    legacy port), with ``over_stream`` the official client's requests over rob1a://, as
    ``rob1a run`` carries them."""
    handler = RemoteApiHandler(ObjectModel(_link(ticks)))
    server: ZmqServer | ZmtpServer | StreamServer
    if stream or over_stream:
        server = StreamServer(handler, "rob1a://127.0.0.1:0")
    else:
        server = (ZmqServer if libzmq else ZmtpServer)(handler, "tcp://127.0.0.1:0")
    port = server.endpoint.rsplit(":", 1)[1]
    env = dict(os.environ, ROB1A_VREP_ENDPOINT=server.endpoint) if stream else None
    if over_stream:
        code = _over_stream(code, f"tcp://127.0.0.1:{port}", server.endpoint)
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


def _floor_client(port: int, count: int, *, over: str | None = None) -> subprocess.Popen:
    """The official client in a child: one call, then ``count`` timed calls to ``port`` (with
    ``over``, carried over that rob1a:// endpoint); it prints microseconds per call."""
    code = ("import time\nfrom coppeliasim_zmqremoteapi_client import RemoteAPIClient\n"
            f"c = RemoteAPIClient('127.0.0.1', {port}); c.call('sim.getSimulationTime', [])\n"
            f"t = time.perf_counter()\nfor _ in range({count}): c.call('sim.readProximitySensor', [18])\n"
            f"print((time.perf_counter() - t) / {count} * 1e6)\n")
    if over is not None:
        code = _over_stream(code, f"tcp://127.0.0.1:{port}", over)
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


def official_client_floor_without_libzmq_us(count: int = 2000, *, over_stream: bool = False) -> float:
    """The same floor against rob1a's ZMTP server on a plain socket (a run's ZMQ server,
    :class:`ZmtpServer`) with the do-nothing handler: no libzmq thread wakes on the server's
    side, what any ZMQ server could give at best; ``over_stream``: the client's requests over
    rob1a:// instead (no libzmq on either side), against a :class:`StreamServer`."""
    server: ZmtpServer | StreamServer
    server = StreamServer(_Canned(), "rob1a://127.0.0.1:0") if over_stream else ZmtpServer(_Canned(), "tcp://127.0.0.1:0")
    proc = _floor_client(int(server.endpoint.rsplit(":", 1)[1]), count,
                         over=server.endpoint if over_stream else None)
    server.serve(until=lambda: proc.poll() is not None, timeout_s=60, poll_ms=5)
    out, _ = proc.communicate(timeout=60)
    server.close()
    return float(out)


def official_client_floor_over_stream_us(count: int = 2000) -> float:
    """The official client's floor over rob1a:// (see :func:`official_client_floor_without_libzmq_us`)."""
    return official_client_floor_without_libzmq_us(count, over_stream=True)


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
STACK_LIMIT_S = 300.0
"""--max-time of a stack's run: more than its scenario needs (lite ends at 78.6 s, p3dx_wall_follow
at 52.1 s with seed 1), so it ends with its result, as the running real-time factor needs."""


def _children_cpu() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)   # every reaped descendant: runner and program
    return usage.ru_utime + usage.ru_stime


@dataclass(frozen=True)
class RunFigures:
    """What one front end's pair of runs measured; None where a figure was not measured."""

    running: float | None   # the long run's running real-time factor (summary.json; None: no result)
    own: float | None       # the program's own steady rate (program.log), programs only
    wall: float | None      # sim seconds per wall second of the long run minus the short one (same end only)
    cpu: float | None       # sim seconds per CPU second of the long run minus the short one

    @property
    def compared(self) -> float | None:
        """What x P3-DX divides: the steady wall rate where it can be measured, else the
        running real-time factor."""
        return self.wall if self.wall is not None else self.running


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


@dataclass(frozen=True)
class Entry:
    """One line over ROS: ``rob1a run`` on ``scene`` with ``args`` for ``limit`` sim seconds."""

    scene: str
    args: list[str]
    limit: float


def bench_run(folder: Path, name: str, entry: Entry) -> RunFigures:
    """A whole ``rob1a run`` in fast lockstep (a child process, as a user starts it), once for
    ``entry.limit`` and once for :data:`SHORT_RUN_S`.

    The steady wall rate (the long run's sim and wall time minus the short one's: start-up,
    shutdown and the program's own start-up cancel out) is kept only when both runs ended the
    same way, as a program's two runs do (its result comes at the time limit). A stack's do
    not: its long run ends with its result, its short one without, and a run without a
    result waits a wall second after the sim stopped before it says so
    (rob1a_bringup.run.watch); that difference put the P3-DX stack at 132x beside a running
    24x ("P3-DX / Rob1A" 1.45-2.87). A stack is compared by its running real-time factor
    instead, first tick to result (summary.json; start-up and shutdown left out), as
    bench/p3dx_stack.py compares the stacks. The CPU figure is always the difference (an
    idle wall second costs next to no CPU)."""
    runs = []
    for label, limit in ((name, entry.limit), (f"{name}-short", SHORT_RUN_S)):
        out = folder / label
        cmd = [sys.executable, "-m", "rob1a_bringup.cli", "run", "--quiet", "--scene", entry.scene, "--seed", "1",
               "--max-time", str(limit), "-o", str(out), *entry.args]
        runs.append(_run_once(cmd, out))
    (long, cpu_long, own), (short, cpu_short, _) = runs
    sim = float(long["run_sim_time_s"]) - float(short["run_sim_time_s"])
    running = long.get("real_time_factor")
    wall = float(long["wall_time_s"]) - float(short["wall_time_s"])
    same_end = bool(long.get("real_time_factor")) == bool(short.get("real_time_factor"))
    cpu = cpu_long - cpu_short
    return RunFigures(running=float(running) if running else None, own=own,
                      wall=sim / wall if same_end and wall > 0 else None, cpu=sim / cpu if cpu > 0 else None)


def _x(value: float | None, width: int = 6) -> str:
    """A factor, or n/a for one not measured."""
    return f"{value:{width}.1f}x" if value is not None else f"{'n/a':>{width + 1}s}"


def _ratio(value: float | None, reference: float | None) -> str:
    """value / reference, or n/a when either was not measured."""
    return f"{value / reference:5.2f}" if value is not None and reference else "  n/a"


P3DX_STACK = "P3-DX stock stack"
ROB1A_STACK = "Rob1A stack"
RATIO_TARGETS = {"legacy": 1.0, "zmq": 0.3}
"""The issue's targets, as a ratio to the P3-DX stock stack's running real-time factor (same invocation)."""


def ros_entries(folder: Path, sim_time: float) -> dict[str, Entry]:
    """What runs over ROS, by name; the programs written to ``folder``."""
    files = {"zmq_tick.py": ZMQ_PROGRAM, "zmq_student.py": ZMQ_STUDENT_PROGRAM, "legacy_tick.py": LEGACY_PROGRAM,
             "legacy_student.py": LEGACY_STUDENT_PROGRAM, "lua_tick.lua": LUA_SCRIPT}
    for file, text in files.items():
        (folder / file).write_text(text)

    def program(name: str) -> Entry:
        return Entry("p3dx_arena", ["--lua" if name.endswith(".lua") else "--program", str(folder / name)], sim_time)

    return {
        ROB1A_STACK: Entry("lite1", ["--scenario", "lite"], STACK_LIMIT_S),
        P3DX_STACK: Entry("p3dx_arena", ["--scenario", "p3dx_wall_follow"], STACK_LIMIT_S),
        "legacy, student-style (sleep)": program("legacy_student.py"),
        "legacy, synchronous trigger": program("legacy_tick.py"),
        "zmq, official client, 20/tick": program("zmq_tick.py"),
        "zmq, student-style (sleep)": program("zmq_student.py"),
        "lua child script": program("lua_tick.lua"),
    }


def _median(values: list[float | None]) -> float | None:
    measured = [v for v in values if v is not None]
    return statistics.median(measured) if measured else None


def _typical(figures: list[RunFigures]) -> RunFigures:
    """Each figure's median over the rounds: on a shared machine one round can be far off
    either way, and the best of them would pick exactly that round."""
    return RunFigures(running=_median([f.running for f in figures]), own=_median([f.own for f in figures]),
                      wall=_median([f.wall for f in figures]), cpu=_median([f.cpu for f in figures]))


def _round_ratios(figures: list[RunFigures], reference: list[RunFigures]) -> list[float]:
    """Each round's compared figure over the same round's P3-DX stack (running), where both were measured."""
    return [f.compared / ref.running for f, ref in zip(figures, reference)
            if f.compared is not None and ref.running]


def bench_ros(sim_time: float, rounds: int) -> None:
    """The stacks and the front ends over ROS, each as a ratio to the P3-DX stock stack."""
    with tempfile.TemporaryDirectory(prefix="rob1a-bench-vrep-") as tmp:
        folder = Path(tmp)
        entries = ros_entries(folder, sim_time)
        print(f"over ROS: rob1a run, fast lockstep, one process, recorded; programs --max-time {sim_time:g}, the "
              f"stacks to their result; the median of {rounds} alternating rounds")
        print("  running: the run's running real-time factor, first tick to result; own: the program's own")
        print("  steady rate from its 20th tick; wall, cpu: sim seconds per wall / CPU second (runner + program)")
        print(f"  of the steady state (a {SHORT_RUN_S:g} s run's taken off; wall only where both runs end the same")
        print("  way: not the stacks'); x P3-DX: wall (else running) over the P3-DX stack's running")
        measured: dict[str, list[RunFigures]] = {name: [] for name in entries}
        for r in range(rounds):
            # Alternate the order, so no entry always meets the same moment of a round.
            for i, name in enumerate(list(entries) if r % 2 == 0 else list(entries)[::-1]):
                measured[name].append(bench_run(folder, f"r{r}-{i}", entries[name]))
        typical = {name: _typical(figures) for name, figures in measured.items()}
        reference = typical[P3DX_STACK].running
        for name, run in typical.items():
            own = f"(own {_x(run.own)})" if run.own is not None else " " * 13
            kind = next((k for k in RATIO_TARGETS if name.startswith(k)), None)
            target = f"   (target >= {RATIO_TARGETS[kind]:.1f}x P3-DX)" if kind else ""
            print(f"  {name:30s} {entries[name].scene:10s} running {_x(run.running)} {own} wall {_x(run.wall)} "
                  f"cpu {_x(run.cpu)}  x P3-DX {_ratio(run.compared, reference)}{target}")
        print("  x P3-DX round by round (each round's figure over the same round's P3-DX stack; the machine's")
        print("  speed drifts between rounds, less within one):")
        for name, figures in measured.items():
            if name == P3DX_STACK:
                continue
            ratios = _round_ratios(figures, measured[P3DX_STACK])
            shown = " ".join(f"{r:.2f}" for r in ratios) or "n/a"
            median = f"median {statistics.median(ratios):.2f}" if ratios else ""
            print(f"    {name:30s} {shown:24s} {median}")
        print(f"  {P3DX_STACK} / {ROB1A_STACK}: {_ratio(reference, typical[ROB1A_STACK].running)} "
              "(target >= 0.60, the P3-DX stack's own issue; bench/p3dx_stack.py measures it the same way)")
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
    bench_alone(ns.ticks)


def _cap(us: float) -> str:
    """What ``us`` microseconds a call allow a 20-call tick at most."""
    return f"{us:4.0f} us a call (20 a tick -> at most {TICK / (20 * us * 1e-6):5.1f}x)"


def bench_alone(ticks: int) -> None:
    """The floors under every remote call, then the front ends against a server here."""
    print("alone (SimulationLink, no ROS):")
    floors = {
        "raw zmq REQ/REP round trip between processes": raw_round_trip_us(),
        "raw rob1a:// round trip between processes (the legacy modules' transport)": raw_stream_round_trip_us(),
        "official client against a do-nothing libzmq REP server": official_client_floor_us(),
        "  ... against rob1a's ZMTP server on a plain socket (no libzmq on the server's side)":
            official_client_floor_without_libzmq_us(),
        "  ... over rob1a:// (launch --zmq-over-stream, as rob1a run carries it)": official_client_floor_over_stream_us(),
    }
    for name, us in floors.items():
        print(f"{name:86s} {_cap(us)}")
    print(f"simulator core alone (P3-DX, 16 sonars): {bench_core(ticks):7.1f}x real time")
    results = {
        "zmq (official client)": bench_subprocess(ZMQ_CLIENT, ticks),
        "zmq, official client over rob1a://": bench_subprocess(ZMQ_CLIENT, ticks, over_stream=True),
        "zmq, libzmq REP server": bench_subprocess(ZMQ_CLIENT, ticks, libzmq=True),
        "legacy vrep module": bench_subprocess(LEGACY_CLIENT, ticks, stream=True),
        "lua child script": bench_lua(ticks),
    }
    for name, ratio in results.items():
        target = TARGETS.get(name, TARGETS["zmq (official client)"])
        print(f"{name:36s} {ratio:7.1f}x real time   (target >= {target:.0f}x: "
              f"{'met' if ratio >= target else 'NOT met'})")


if __name__ == "__main__":
    main()
