"""A P3-DX controller in the style of lab report 003: the robot's parts found from the
V-REP object tree, a compass from the body orientation, odometry from joint positions,
and a scenario run as a task list (turn, move, wall follow, stop)."""

import math
import time

import vrep


class Helper:
    def __init__(self):
        self.client_id = vrep.simxStart("127.0.0.1", 19999, True, True, 5000, 5)
        self.tree = {}

    def handle(self, name):
        code, handle = vrep.simxGetObjectHandle(self.client_id, name, vrep.simx_opmode_oneshot_wait)
        return handle if code == 0 else -1

    def build_tree(self, handle):
        self.tree[handle] = []
        index = 0
        while True:
            code, child = vrep.simxGetObjectChild(self.client_id, handle, index, vrep.simx_opmode_blocking)
            if child == -1:
                break
            self.tree[handle].append(child)
            self.build_tree(child)
            index += 1

    def names(self):
        res, handles, _, _, names = vrep.simxGetObjectGroupData(
            self.client_id, vrep.sim_appobj_object_type, 0, vrep.simx_opmode_blocking)
        return dict(zip(handles, names)) if res == vrep.simx_return_ok else {}


h = Helper()
assert h.client_id != -1
body = h.handle("Pioneer_p3dx")
assert h.handle("Pioneer_p3dx_missing") == -1
h.build_tree(body)
names = h.names()
motors = {c: names[c] for c in h.tree[body] if "Motor" in names[c]}
sonars = [c for c in h.tree[body] if "ultrasonic" in names[c]]
assert len(motors) == 2 and len(sonars) == 16, (motors, len(sonars))
for s in sonars:
    vrep.simxReadProximitySensor(h.client_id, s, vrep.simx_opmode_streaming)
vrep.simxGetObjectOrientation(h.client_id, body, -1, vrep.simx_opmode_streaming)
turns = {m: 0.0 for m in motors}
previous = {m: vrep.simxGetJointPosition(h.client_id, m, vrep.simx_opmode_streaming)[1] for m in motors}


def sense():
    out = []
    for s in sonars:
        res, state, point, _, _ = vrep.simxReadProximitySensor(h.client_id, s, vrep.simx_opmode_buffer)
        out.append(math.sqrt(sum(c * c for c in point)) if state else 1.0)
    return out


def bearing():
    res, euler = vrep.simxGetObjectOrientation(h.client_id, body, -1, vrep.simx_opmode_buffer)
    return round(360 * (math.pi + euler[2]) / (2 * math.pi), 2)


def odometry():
    for m in motors:
        res, pos = vrep.simxGetJointPosition(h.client_id, m, vrep.simx_opmode_streaming)
        diff = pos - previous[m]
        diff = math.fmod(diff + math.pi, 2 * math.pi) - math.pi if diff >= 0 else math.fmod(diff - math.pi, 2 * math.pi) + math.pi
        turns[m] += diff / (2 * math.pi)
        previous[m] = pos
    return sum(turns.values()) / 2 * 0.0975 * 2 * math.pi


def set_speed(left, right):
    for m, name in motors.items():
        v = left if "left" in name else right
        vrep.simxSetJointTargetVelocity(h.client_id, m, min(v, 1.2) / 0.0975, vrep.simx_opmode_streaming)


def task_turn(state, degrees):
    if "target" not in state:
        state["target"] = (bearing() + degrees) % 360
    set_speed(-0.1, 0.1) if degrees > 0 else set_speed(0.1, -0.1)
    return abs(bearing() - state["target"]) < 1.0


def task_move(state, seconds):
    state.setdefault("t0", time.time())
    set_speed(0.4, 0.4)
    z = sense()
    return time.time() - state["t0"] > seconds or min(z[3], z[4]) < 0.4


def task_wall_follow(state, seconds):
    state.setdefault("t0", time.time())
    z = sense()
    front, side = min(z[2:6]), min(z[6], z[7])
    if front < 0.5:
        set_speed(0.0, 0.25)
    elif side > 0.9:
        set_speed(0.3, 0.3)
    else:
        e = side - 0.4
        set_speed(0.3 + 0.5 * e, 0.3 - 0.5 * e)
    return time.time() - state["t0"] > seconds


def task_stop(state):
    set_speed(0.0, 0.0)
    return True


scenario = [(task_turn, (90,)), (task_move, (20,)), (task_wall_follow, (45,)), (task_stop, ())]
start = time.time()
for task, args in scenario:
    state = {}
    while not task(state, *args):
        odometry()
        time.sleep(0.004)
    print(task.__name__, "done at", round(time.time() - start, 2), "odometry", round(odometry(), 2))
vrep.simxStopSimulation(h.client_id, vrep.simx_opmode_blocking)
vrep.simxFinish(h.client_id)
