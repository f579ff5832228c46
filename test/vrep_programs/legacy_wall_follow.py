"""A P3-DX wall follower in the style of lab report 002: legacy API, fixed-step loop."""

import math
import sys
import time

import vrep

PERIOD = 0.05
WHEEL_RADIUS = 0.0975
TRACK = 0.331


class Idle:
    """Keeps each loop iteration PERIOD long; counts overruns."""

    def __init__(self, period):
        self.period = period
        self.start = time.time()
        self.overruns = 0

    def task(self):
        elapsed = time.time() - self.start
        if elapsed < self.period:
            time.sleep(self.period - elapsed)
        else:
            self.overruns += 1
        self.start = time.time()
        return elapsed


client = vrep.simxStart("127.0.0.1", 19999, True, True, 5000, 5)
if client == -1:
    sys.exit("no connection")
rc, left = vrep.simxGetObjectHandle(client, "Pioneer_p3dx_leftMotor", vrep.simx_opmode_blocking)
rc, right = vrep.simxGetObjectHandle(client, "Pioneer_p3dx_rightMotor", vrep.simx_opmode_blocking)
rc, body = vrep.simxGetObjectHandle(client, "Pioneer_p3dx", vrep.simx_opmode_blocking)
sensors = []
for i in range(1, 17):
    rc, handle = vrep.simxGetObjectHandle(client, "Pioneer_p3dx_ultrasonicSensor" + str(i), vrep.simx_opmode_blocking)
    assert rc == vrep.simx_return_ok
    sensors.append(handle)
    vrep.simxReadProximitySensor(client, handle, vrep.simx_opmode_streaming)
vrep.simxGetObjectPosition(client, body, -1, vrep.simx_opmode_streaming)


def sense():
    out = []
    for h in sensors:
        rc, valid, point, _, _ = vrep.simxReadProximitySensor(client, h, vrep.simx_opmode_buffer)
        out.append(math.sqrt(sum(c * c for c in point)) if valid else 1.0)
    return out


def move(v, w):
    vrep.simxPauseCommunication(client, True)
    vrep.simxSetJointTargetVelocity(client, right, (v + TRACK / 2 * w) / WHEEL_RADIUS, vrep.simx_opmode_oneshot)
    vrep.simxSetJointTargetVelocity(client, left, (v - TRACK / 2 * w) / WHEEL_RADIUS, vrep.simx_opmode_oneshot)
    vrep.simxPauseCommunication(client, False)


idle = Idle(PERIOD)
while vrep.simxGetConnectionId(client) != -1:
    z = sense()
    front = min(z[3], z[4], z[2] * 1.2, z[5] * 1.2)
    side = min(z[7], z[6] * 0.8 if z[6] < 1.0 else 1.0)
    if front < 0.5:
        v, w = 0.05, 0.9
    elif side > 0.9:  # no wall on the right yet: straight on
        v, w = 0.3, 0.0
    else:
        v, w = 0.3, max(-0.9, min(0.9, -2.5 * (side - 0.4)))
    move(v, w)
    rc, pos = vrep.simxGetObjectPosition(client, body, -1, vrep.simx_opmode_buffer)
    idle.task()
