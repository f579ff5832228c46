"""Reads every way a student's ZMQ program does, printing each value: a loop paced by
time.sleep, then a loop that reads without sleeping (time moves through the server's poll
budget); with ``stepping`` after the output file, a loop in stepping mode instead. What it
writes must not depend on where the reads are answered."""

import sys
import time

from coppeliasim_zmqremoteapi_client import RemoteAPIClient

client = RemoteAPIClient()
sim = client.require("sim")
left, right = sim.getObject("/PioneerP3DX/leftMotor"), sim.getObject("/PioneerP3DX/rightMotor")
body = sim.getObject("/PioneerP3DX")
sonars = [sim.getObject(f"/PioneerP3DX/ultrasonicSensor[{i}]") for i in range(16)]
stepping = sys.argv[2:] == ["stepping"]
if stepping:
    client.setStepping(True)
out = []
for tick in range(30):
    out += [repr(sim.readProximitySensor(h)) for h in sonars]
    out.append(repr(sim.getObjectPosition(body, sim.handle_world)))
    out.append(repr(sim.getObjectOrientation(body, -1)))
    sim.setJointTargetVelocity(left, 3.0)
    sim.setJointTargetVelocity(right, 1.0 + tick % 3)
    out.append(repr(sim.getObjectPosition(body, -1)))   # after the writes: still this tick's
    if stepping:
        sim.step()
    else:
        time.sleep(0.05)
if not stepping:
    for _ in range(450):   # no sleep: the server steps a tick every 200 calls
        out.append(repr(sim.readProximitySensor(sonars[3])) + " " + repr(sim.getObjectPosition(body, -1)))
with open(sys.argv[1], "w") as f:
    f.write("\n".join(out) + "\n")
