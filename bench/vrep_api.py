"""Speed of the V-REP front ends over SimulationLink, as a multiple of real time.

One 50 ms tick = 16 sonar reads + 2 wheel commands + 1 position read + 1 step, through:
- the official ZMQ client (``coppeliasim-zmqremoteapi-client``) in a subprocess, in
  stepping mode, against the server in this process (20 requests per tick);
- the legacy ``vrep`` module in a subprocess (streaming + buffer reads, paused
  communication for the two wheels, ``simxSynchronousTrigger``);
- a Lua child script in this process (reads in ``sysCall_sensing``, commands in
  ``sysCall_actuation``).
Targets (DESIGN.md): ZMQ >= 20x, legacy and Lua >= 50x. Also printed: the simulator core
alone and the raw REQ/REP round trip between two processes on this machine (the floor
under every remote call). The lead re-measures over ROS.

    python bench/vrep_api.py [--ticks 400]
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time

import zmq

from rob1a_vrep import ObjectModel, RemoteApiHandler, SimulationLink, ZmqServer
from rob1a_vrep.launch import legacy_folder
from rob1a_vrep.lua_host import ChildScript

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


def bench_subprocess(code: str, ticks: int, spin_us: int = 0) -> float:
    server = ZmqServer(RemoteApiHandler(ObjectModel(_link(ticks))), "tcp://127.0.0.1:0")
    port = server.endpoint.rsplit(":", 1)[1]
    proc = subprocess.Popen([sys.executable, "-c", code, port, str(ticks), str(legacy_folder())],
                            stdout=subprocess.PIPE, text=True)
    try:
        server.serve(until=lambda: proc.poll() is not None, timeout_s=600, poll_ms=5, spin_us=spin_us)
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


def raw_round_trip_us(count: int = 1000) -> float:
    """REQ/REP ping-pong between this process and a child: microseconds per round trip."""
    socket = zmq.Context.instance().socket(zmq.REP)
    port = socket.bind_to_random_port("tcp://127.0.0.1")
    code = (f"import zmq, time\nc = zmq.Context().socket(zmq.REQ); c.connect('tcp://127.0.0.1:{port}')\n"
            f"t = time.perf_counter()\nfor _ in range({count}): c.send(b'x'); c.recv()\n"
            "print((time.perf_counter() - t) / " + str(count) + " * 1e6)\n")
    proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    for _ in range(count):
        socket.send(socket.recv())
    out, _ = proc.communicate(timeout=60)
    socket.close()
    return float(out)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ticks", type=int, default=400, help="ticks per front end (default 400 = 20 s)")
    ns = parser.parse_args()
    rtt = raw_round_trip_us()
    print(f"raw zmq REQ/REP round trip between processes: {rtt:.0f} us "
          f"(20 per tick -> at most {TICK / (20 * rtt * 1e-6):.0f}x for 20 requests a tick)")
    print(f"simulator core alone (P3-DX, 16 sonars):      {bench_core(ns.ticks):7.1f}x real time")
    results = {
        "zmq (official client)": bench_subprocess(ZMQ_CLIENT, ns.ticks),
        "legacy vrep module": bench_subprocess(LEGACY_CLIENT, ns.ticks),
        "lua child script": bench_lua(ns.ticks),
    }
    for name, ratio in results.items():
        target = TARGETS[name]
        print(f"{name:24s} {ratio:7.1f}x real time   (target >= {target:.0f}x: "
              f"{'met' if ratio >= target else 'NOT met'})")


if __name__ == "__main__":
    main()
