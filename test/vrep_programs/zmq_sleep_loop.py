"""The official client without stepping mode: the program's time.sleep drives the sim."""

import time

from coppeliasim_zmqremoteapi_client import RemoteAPIClient

sim = RemoteAPIClient().require("sim")
left = sim.getObject("/PioneerP3DX/leftMotor")
right = sim.getObject("/PioneerP3DX/rightMotor")
t_sim0, t0 = sim.getSimulationTime(), time.time()
for k in range(1, 41):
    sim.setJointTargetVelocity(left, 2.0)
    sim.setJointTargetVelocity(right, 2.0)
    time.sleep(0.05)
    assert abs(sim.getSimulationTime() - t_sim0 - 0.05 * k) < 1e-9, (k, sim.getSimulationTime())
    assert abs(time.time() - t0 - 0.05 * k) < 1e-6
print("slept 40 ticks, sim time", round(sim.getSimulationTime(), 2))
