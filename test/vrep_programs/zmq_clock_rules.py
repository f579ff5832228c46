"""The official client beside the sim clock: time.time() after ZMQ calls that move sim time, and after ones that do not."""

import time

from coppeliasim_zmqremoteapi_client import RemoteAPIClient

sim = RemoteAPIClient().require("sim")
sensor = sim.getObject("/PioneerP3DX/ultrasonicSensor[3]")
t0 = time.time()
for _ in range(5):
    sim.readProximitySensor(sensor)
assert time.time() == t0, "reads moved the clock"
sim.step()                      # one tick, stepping mode or not
assert abs(time.time() - t0 - 0.05) < 1e-6, time.time() - t0
sim.wait(0.1)
assert abs(time.time() - t0 - 0.15) < 1e-6, time.time() - t0
time.sleep(0.05)                # the sim clock's own step: the server's poll budget starts again
before = sim.getSimulationTime()
for _ in range(250):            # the server steps a tick at its 200th call without a step
    sim.getSimulationTime()
after = sim.getSimulationTime()
assert abs(after - before - 0.05) < 1e-9, (before, after)
assert abs(time.monotonic() - after) < 1e-9, (time.monotonic(), after)   # the clock saw that step
print("clock follows the ZMQ calls, sim time", round(time.monotonic(), 2))
