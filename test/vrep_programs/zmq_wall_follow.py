"""A P3-DX wall follower with CoppeliaSim's official ZMQ remote API client, in stepping mode."""

from coppeliasim_zmqremoteapi_client import RemoteAPIClient

client = RemoteAPIClient()  # the default, localhost:23000
sim = client.require("sim")
left = sim.getObject("/PioneerP3DX/leftMotor")
right = sim.getObject("/PioneerP3DX/rightMotor")
sonars = [sim.getObject(f"/PioneerP3DX/ultrasonicSensor[{i}]") for i in range(16)]
sim.setStepping(True)
sim.startSimulation()
R, TRACK = 0.0975, 0.331
while sim.getSimulationState() != sim.simulation_stopped:
    z = []
    for h in sonars:
        result, distance, point, obj, normal = sim.readProximitySensor(h)
        z.append(distance if result > 0 else 1.0)
    front = min(z[3], z[4], z[2] * 1.2, z[5] * 1.2)
    side = min(z[7], z[6] * 0.8 if z[6] < 1.0 else 1.0)
    if front < 0.5:
        v, w = 0.05, 0.9
    elif side > 0.9:
        v, w = 0.3, 0.0
    else:
        v, w = 0.3, max(-0.9, min(0.9, -2.5 * (side - 0.4)))
    sim.setJointTargetVelocity(left, (v - TRACK / 2 * w) / R)
    sim.setJointTargetVelocity(right, (v + TRACK / 2 * w) / R)
    sim.step()
print("stopped at", round(sim.getSimulationTime(), 2))
