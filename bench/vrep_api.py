"""Speed of the V-REP front ends, as a multiple of real time: over ROS, and alone.

One 50 ms tick = 16 sonar reads + 2 wheel commands + 1 position read + 1 step, through:
- the official ZMQ client (``coppeliasim-zmqremoteapi-client``) in stepping mode (20
  requests per tick);
- the legacy ``vrep`` module (streaming + buffer reads, paused communication for the two
  wheels, ``simxSynchronousTrigger``);
- a Lua child script (reads in ``sysCall_sensing``, commands in ``sysCall_actuation``).

Over ROS (the real paths, the figures the targets are about): each front end as the
controller of a whole ``rob1a run`` in fast lockstep (sim node, program bridge, recorder,
monitor; ``--program`` for the ZMQ and legacy programs, a child process; ``--lua`` for the
script), on p3dx_arena for ``--sim-time`` sim seconds. Printed: the run's running real-time
factor (first tick to result, from summary.json; n/a for a run that ended without a result,
as the stock scenario cut off by a short ``--sim-time`` does), for the programs also their
own steady rate (wall clock read with ``os.times``, which the sim-time patch leaves alone,
from their 20th tick on), the steady state's sim seconds per wall and per CPU second (a
short run's taken off), and, measured in the same invocation, the same stack with the stock
control node (``p3dx_wall_follow``) as the reference: the ratio of the steady wall rates
says what the front end costs whatever the machine's load. A figure that could not be
measured is printed n/a, never divided by.

Alone (``SimulationLink``, no ROS): the server in this process, the clients in a child
(the official client over ZMQ; the legacy module over rob1a's own transport, rob1a://, as
``rob1a run`` and the servers' legacy port give it); the simulator core alone and the raw
round trips between two processes, ZMQ REQ/REP and rob1a:// (the floors under every remote
call), and the official client's own cost: a call against a server that does nothing, over
pyzmq and against a ZMTP peer written on a plain socket (what any server could give at best).

Targets (DESIGN.md): ZMQ >= 20x, legacy and Lua >= 50x.

    python bench/vrep_api.py [--ticks 400] [--sim-time 60] [--no-ros]
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import socket
import struct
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


def bench_subprocess(code: str, ticks: int, *, stream: bool = False) -> float:
    """The client ``code`` in a child against a server here: ZMQ, or with ``stream`` rob1a's
    own transport (rob1a://, what the legacy modules get from ``rob1a run`` and the servers'
    legacy port)."""
    handler = RemoteApiHandler(ObjectModel(_link(ticks)))
    server: ZmqServer | StreamServer
    server = StreamServer(handler, "rob1a://127.0.0.1:0") if stream else ZmqServer(handler, "tcp://127.0.0.1:0")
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


def _zmtp_frame(body: bytes, flags: int = 0) -> bytes:
    if len(body) > 255:
        return bytes([flags | 0x02]) + struct.pack(">Q", len(body)) + body
    return bytes([flags, len(body)]) + body


def _zmtp_read(conn: socket.socket, size: int) -> bytes:
    data = b""
    while len(data) < size:
        chunk = conn.recv(size - len(data))
        if not chunk:
            raise EOFError("the client went away")
        data += chunk
    return data


def _zmtp_read_frame(conn: socket.socket) -> tuple[int, bytes]:
    flags = _zmtp_read(conn, 1)[0]
    size = struct.unpack(">Q", _zmtp_read(conn, 8))[0] if flags & 0x02 else _zmtp_read(conn, 1)[0]
    return flags, _zmtp_read(conn, size)


def official_client_floor_without_libzmq_us(count: int = 2000) -> float:
    """The same floor against a REP peer written here on a plain socket (ZMTP 3.0, NULL
    mechanism: greeting, READY, then an empty delimiter frame and the body each way), so
    no libzmq thread wakes on the server's side: what any server could give at best."""
    listener = socket.create_server(("127.0.0.1", 0))
    proc = _floor_client(listener.getsockname()[1], count)
    conn, _ = listener.accept()
    conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
    conn.sendall(b"\xff" + bytes(8) + b"\x7f" + bytes([3, 0]) + b"NULL" + bytes(16) + b"\x01" + bytes(31))
    _zmtp_read(conn, 64)   # the client's greeting
    kind = b"REP"
    conn.sendall(_zmtp_frame(bytes([5]) + b"READY" + bytes([11]) + b"Socket-Type" + struct.pack(">I", len(kind)) + kind,
                             0x04))
    _zmtp_read_frame(conn)   # the client's READY
    reply = _zmtp_frame(b"", 0x01) + _zmtp_frame(_CANNED_REPLY)
    for _ in range(count + 1):
        while _zmtp_read_frame(conn)[0] & 0x01:   # the delimiter (more frames follow), then the body
            pass
        conn.sendall(reply)
    out, _ = proc.communicate(timeout=60)
    conn.close()
    listener.close()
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


def bench_run(folder: Path, name: str, args: list[str], sim_time: float) -> RunFigures:
    """A whole ``rob1a run`` in fast lockstep (a child process, as a user starts it), once for
    ``sim_time`` and once for :data:`SHORT_RUN_S`. The running real-time factor exists only
    for a run that ended with a result (a stock scenario cut off by ``--max-time`` has none);
    the wall and CPU figures of the steady state (the short run taken off) always can be."""
    runs = []
    for label, limit in ((name, sim_time), (f"{name}-short", SHORT_RUN_S)):
        out = folder / label
        cmd = [sys.executable, "-m", "rob1a_bringup.cli", "run", "--quiet", "--scene", "p3dx_arena", "--seed", "1",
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


def bench_ros(sim_time: float) -> None:
    """The front ends over ROS, with the stock control node's run as the reference."""
    with tempfile.TemporaryDirectory(prefix="rob1a-bench-vrep-") as tmp:
        folder = Path(tmp)
        (folder / "zmq_tick.py").write_text(ZMQ_PROGRAM)
        (folder / "legacy_tick.py").write_text(LEGACY_PROGRAM)
        (folder / "lua_tick.lua").write_text(LUA_SCRIPT)
        print(f"over ROS: rob1a run --scene p3dx_arena --max-time {sim_time:g}, fast lockstep, one process, recorded")
        print("  running: the run's running real-time factor (n/a: the run ended without a result); own: the")
        print("  program's steady rate; wall, cpu: sim seconds per wall / CPU second (runner + program) of the")
        print(f"  steady state (a {SHORT_RUN_S:g} s run's taken off); ratios: wall to the reference's wall")
        reference = bench_run(folder, "reference", ["--scenario", "p3dx_wall_follow"], sim_time)
        print(f"  {'reference: stock control node':30s} running {_x(reference.running)} {' ' * 13} "
              f"wall {_x(reference.wall)} cpu {_x(reference.cpu)}")
        runs = {
            "zmq (official client)": bench_run(folder, "zmq", ["--program", str(folder / "zmq_tick.py")], sim_time),
            "legacy vrep module": bench_run(folder, "legacy", ["--program", str(folder / "legacy_tick.py")],
                                            sim_time),
            "lua child script": bench_run(folder, "lua", ["--lua", str(folder / "lua_tick.lua")], sim_time),
        }
        for name, run in runs.items():
            target = TARGETS[name]
            own = f"(own {_x(run.steady)})" if run.steady is not None else " " * 13
            best = max((v for v in (run.running, run.steady) if v is not None), default=None)
            ratio = (f"{run.wall / reference.wall:4.2f} x the reference's wall"
                     if run.wall is not None and reference.wall is not None else "ratio to the reference: n/a")
            print(f"  {name:30s} running {_x(run.running)} {own} wall {_x(run.wall)} cpu {_x(run.cpu)}; {ratio}"
                  f"   (target >= {target:.0f}x: running/own {_met(best, target)}, cpu {_met(run.cpu, target)})")
    print(f"  (load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores while measuring)")


def main() -> None:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--ticks", type=int, default=400, help="ticks per front end alone (default 400 = 20 s)")
    parser.add_argument("--sim-time", type=float, default=60.0, help="sim seconds of each run over ROS (default 60)")
    parser.add_argument("--no-ros", action="store_true", help="only the front ends alone (no rob1a run)")
    ns = parser.parse_args()
    if not ns.no_ros:
        bench_ros(ns.sim_time)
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
    print(f"  ... against a plain-socket ZMTP peer (no libzmq on the server's side): {floor:.0f} us a call "
          f"(at most {TICK / (20 * floor * 1e-6):.1f}x, whatever the server)")
    print(f"simulator core alone (P3-DX, 16 sonars):      {bench_core(ns.ticks):7.1f}x real time")
    results = {
        "zmq (official client)": bench_subprocess(ZMQ_CLIENT, ns.ticks),
        "legacy vrep module": bench_subprocess(LEGACY_CLIENT, ns.ticks, stream=True),
        "lua child script": bench_lua(ns.ticks),
    }
    for name, ratio in results.items():
        target = TARGETS[name]
        print(f"{name:24s} {ratio:7.1f}x real time   (target >= {target:.0f}x: "
              f"{'met' if ratio >= target else 'NOT met'})")


if __name__ == "__main__":
    main()
