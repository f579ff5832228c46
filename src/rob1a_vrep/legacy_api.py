"""The legacy remote API (V-REP 3's ``vrep.py``, CoppeliaSim's legacy ``sim.py``) over rob1a.

Same functions, arguments, return tuples, return codes and operation modes as the real
modules (see ``legacy_const``), spoken to rob1a's remote API server through
:mod:`rob1a_vrep.client`:

- ``simx_opmode_blocking`` (= ``oneshot_wait``): one round trip, the value now;
- ``simx_opmode_streaming`` (and ``oneshot`` for reads): the command is sent and the
  previous reply returned, so the first call answers ``simx_return_novalue_flag``; from then
  on ``simx_opmode_buffer`` reads return the latest value (all streamed values travel
  together with the step that makes them, so a legacy tick costs one round trip);
- ``simx_opmode_buffer`` on a command never streamed: ``simx_return_novalue_flag``;
- set commands (``simxSetJointTargetVelocity``) are queued and sent with the next round
  trip, so they take effect at the next step; ``simxPauseCommunication(id, True)`` holds
  them, ``simxPauseCommunication(id, False)`` lets them go, all in one message; a
  non-blocking set answers ``novalue`` the first time (no reply yet) and ``ok`` after;
- an unknown object name or handle gives ``simx_return_remote_error_flag``, never an exception;
- ``simxSynchronousTrigger`` steps exactly one tick;
- ``simxGetObjectHandle``, ``simxGetObjectChild``/``Parent``, ``simxGetObjects`` and
  ``simxGetObjectGroupData`` answer at once whatever the operation mode (as blocking).
"""

from __future__ import annotations

import atexit
import time as _time
from dataclasses import dataclass, field
from typing import Any, Callable

from rob1a_vrep import legacy_const as C
from rob1a_vrep.client import ENDPOINT_ENV, RemoteError, RunFinished, ServerUnreachable, Session, get_session

__all__ = [
    "simxAddStatusbarMessage", "simxFinish", "simxGetConnectionId", "simxGetInMessageInfo", "simxGetJointPosition",
    "simxGetLastCmdTime", "simxGetObjectChild", "simxGetObjectGroupData", "simxGetObjectHandle",
    "simxGetObjectOrientation", "simxGetObjectParent", "simxGetObjectPosition", "simxGetObjects",
    "simxGetPingTime", "simxPauseCommunication", "simxReadProximitySensor", "simxSetJointTargetVelocity",
    "simxStart", "simxStartSimulation", "simxStopSimulation", "simxSynchronous", "simxSynchronousTrigger",
    "simxGetJointForce",
]

_perf = _time.perf_counter  # the real clock, even under a sim-time patch
_STREAMED = (C.simx_opmode_streaming, C.simx_opmode_oneshot, C.simx_opmode_streaming_split,
             C.simx_opmode_oneshot_split)
_Key = tuple[Any, ...]
_BUFFER = C.simx_opmode_buffer


@dataclass
class _Connection:
    session: Session
    sets_seen: set[_Key] = field(default_factory=set)
    open: bool = True

    @property
    def synchronous(self) -> bool:
        """Stepping mode: the session's (its one client is what the server holds in stepping)."""
        return self.session.synchronous


_connections: dict[int, _Connection] = {}
_next_id = 0


@dataclass(frozen=True)
class ConnectFailure:
    """A ``simxStart`` that returned -1: what the program asked for and why no server answered."""

    address: str
    port: int
    timeout_s: float
    endpoint: str            # where it was sought (``rob1a://address:port`` by hand)
    reason: str
    nothing_listens: bool    # no connection could be opened at all (not: one opened, no answer)


_connect_failure_hook: Callable[[ConnectFailure], None] | None = None


def on_connect_failure(hook: Callable[[ConnectFailure], None] | None) -> None:
    """Have ``hook`` told of every ``simxStart`` that returns -1 (``rob1a vrep-run`` says why
    on stderr; the real module, and this one without a hook, only return -1). Not one of the
    ``simx*`` functions: ``import vrep`` does not give it."""
    global _connect_failure_hook
    _connect_failure_hook = hook


def _conn(client_id: int) -> _Connection | None:
    conn = _connections.get(client_id)
    return conn if conn is not None and conn.open else None


def simxStart(connectionAddress: str, connectionPort: int, waitUntilConnected: bool,
              doNotReconnectOnceDisconnected: bool, timeOutInMs: int, commThreadCycleInMs: int) -> int:
    """Connect; returns the client ID, or -1 when no server answered within the timeout.
    Under ``rob1a`` the run's endpoint (``$ROB1A_VREP_ENDPOINT``) replaces address and port;
    otherwise the server's legacy port speaks rob1a's own framing (``rob1a://``, as V-REP's
    legacy port spoke its own protocol, not ZMQ)."""
    import os
    global _next_id
    endpoint = os.environ.get(ENDPOINT_ENV) or f"rob1a://{connectionAddress}:{int(connectionPort)}"
    timeout = abs(timeOutInMs) / 1000.0 if timeOutInMs > 0 else 5.0
    session = get_session(endpoint)
    try:
        session.client.call_raw("rob1a.time", [], timeout_s=timeout)
    except (ServerUnreachable, RemoteError) as exc:
        if _connect_failure_hook is not None:
            _connect_failure_hook(ConnectFailure(str(connectionAddress), int(connectionPort), timeout, endpoint,
                                                 str(exc), isinstance(exc, ServerUnreachable) and exc.nothing_listens))
        return -1
    client_id = _next_id
    _next_id += 1
    _connections[client_id] = _Connection(session)
    return client_id


def simxFinish(clientID: int) -> None:
    """End a connection (-1: all of them), sending what is still queued."""
    ids = list(_connections) if clientID == -1 else [clientID]
    for cid in ids:
        conn = _connections.get(cid)
        if conn is not None and conn.open:
            try:
                conn.session.paused = False
                conn.session.flush()
                if conn.synchronous:
                    conn.session.client.call_raw("sim.setStepping", [False], timeout_s=1.0)
                    conn.session.synchronous = False
            except (RemoteError, ServerUnreachable, RunFinished):
                pass
            conn.open = False


def simxGetConnectionId(clientID: int) -> int:
    """The connection ID, -1 when not connected (or the run is over)."""
    conn = _conn(clientID)
    return clientID if conn is not None and conn.session.running else -1


# -- the machinery of operation modes -------------------------------------------------------

def _blocking(conn: _Connection, func: str, args: list[Any]) -> tuple[int, Any]:
    try:
        results = conn.session.fetch([[func, args]])
    except RemoteError:
        return C.simx_return_remote_error_flag, None
    failed, value = results[0]
    return (C.simx_return_remote_error_flag, None) if failed else (C.simx_return_ok, value)


def _read(client_id: int, func: str, args: list[Any], opmode: int) -> tuple[int, Any]:
    conn = _connections.get(client_id)
    if conn is None or not conn.open:
        return C.simx_return_initialize_error_flag, None
    session = conn.session
    mode = opmode & 0xFF0000
    key: _Key = (func, *args)
    if mode == C.simx_opmode_buffer:
        session.poll()
        return _buffered(session, key)
    if mode == C.simx_opmode_blocking:
        session.poll()  # a loop of blocking reads that never sleeps still advances
        rc, value = _blocking(conn, func, args)
        session.forget(key)
        return rc, value
    if mode in _STREAMED:
        known = key in session.streams
        session.streams[key] = [func, args]
        if not known and session.stored(key) is None:
            return C.simx_return_novalue_flag, None
    elif mode == C.simx_opmode_discontinue:
        session.streams.pop(key, None)
    elif mode == C.simx_opmode_remove:
        session.forget(key)
        return C.simx_return_ok, None
    else:
        return C.simx_return_illegal_opmode_flag, None
    session.poll()
    cached = session.stored(key)
    if key in session.streams and (cached is None or cached[0] != session.mark()):
        session.refresh_streams()
        cached = session.stored(key)
    if cached is None:
        return C.simx_return_novalue_flag, None
    if mode == C.simx_opmode_discontinue:
        session.forget(key)
    return (C.simx_return_ok, cached[2]) if cached[1] else (C.simx_return_remote_error_flag, None)


def _buffered(session: Session, key: _Key) -> tuple[int, Any]:
    """``simx_opmode_buffer`` after its poll: the latest value of a streamed read."""
    cached = session.stored(key)
    if cached is None or (cached[0] != session.mark() and key in session.streams):
        if key in session.streams:
            session.refresh_streams()
            cached = session.stored(key)
        if cached is None:
            return C.simx_return_novalue_flag, None
    return (C.simx_return_ok, cached[2]) if cached[1] else (C.simx_return_remote_error_flag, None)


def _set(client_id: int, func: str, args: list[Any], opmode: int, key: _Key) -> int:
    conn = _conn(client_id)
    if conn is None:
        return C.simx_return_initialize_error_flag
    if opmode & 0xFF0000 == C.simx_opmode_blocking:
        conn.sets_seen.add(key)
        return _blocking(conn, func, args)[0]
    conn.session.pending.append([func, args])
    if not conn.session.stepped:
        conn.session.flush()  # on the wall clock the sim does not wait for the next round trip
    if key in conn.sets_seen:
        return C.simx_return_ok
    conn.sets_seen.add(key)
    return C.simx_return_novalue_flag


# -- objects ---------------------------------------------------------------------------------

def simxGetObjectHandle(clientID: int, objectName: str, operationMode: int) -> tuple[int, int]:
    """(returnCode, handle); an unknown name gives simx_return_remote_error_flag and 0."""
    conn = _conn(clientID)
    if conn is None:
        return C.simx_return_initialize_error_flag, 0
    rc, value = _blocking(conn, "getObjectHandle", [objectName])
    return (rc, int(value)) if rc == C.simx_return_ok else (rc, 0)


def simxGetObjectChild(clientID: int, parentObjectHandle: int, childIndex: int, operationMode: int) -> tuple[int, int]:
    """(returnCode, childHandle); -1 past the last child."""
    conn = _conn(clientID)
    if conn is None:
        return C.simx_return_initialize_error_flag, -1
    rc, value = _blocking(conn, "getObjectChild", [parentObjectHandle, childIndex])
    return (rc, int(value)) if rc == C.simx_return_ok else (rc, -1)


def simxGetObjectParent(clientID: int, objectHandle: int, operationMode: int) -> tuple[int, int]:
    """(returnCode, parentHandle); -1 for a top object."""
    conn = _conn(clientID)
    if conn is None:
        return C.simx_return_initialize_error_flag, -1
    rc, value = _blocking(conn, "getObjectParent", [objectHandle])
    return (rc, int(value)) if rc == C.simx_return_ok else (rc, -1)


def _objects(conn: _Connection) -> list[list[Any]]:
    return list(conn.session.client.call_raw("rob1a.objects", [])[0])


def simxGetObjects(clientID: int, objectType: int, operationMode: int) -> tuple[int, list[int]]:
    """(returnCode, handles) of all objects (sim_handle_all) or of one object type."""
    conn = _conn(clientID)
    if conn is None:
        return C.simx_return_initialize_error_flag, []
    return C.simx_return_ok, [o[0] for o in _objects(conn) if objectType == C.sim_handle_all or o[4] == objectType]


def simxGetObjectGroupData(clientID: int, objectType: int, dataType: int,
                           operationMode: int) -> tuple[int, list[int], list[int], list[float], list[str]]:
    """(returnCode, handles, intData, floatData, stringData) for all objects
    (sim_appobj_object_type) or one type. dataType: 0 names, 1 types, 2 parents,
    3/4 positions (abs/local), 5/6 Euler angles, 9/10 both, 20 aliases, 21 paths."""
    conn = _conn(clientID)
    if conn is None:
        return C.simx_return_initialize_error_flag, [], [], [], []
    objects = [o for o in _objects(conn) if objectType == C.sim_appobj_object_type or o[4] == objectType]
    handles = [int(o[0]) for o in objects]
    ints: list[int] = []
    floats: list[float] = []
    strings: list[str] = []
    if dataType == 0:
        strings = [o[1] for o in objects]
    elif dataType == 1:
        ints = [int(o[4]) for o in objects]
    elif dataType == 2:
        ints = [int(o[5]) for o in objects]
    elif dataType == 20:
        strings = [o[3] for o in objects]
    elif dataType == 21:
        strings = [o[2] for o in objects]
    elif dataType in (3, 4, 5, 6, 9, 10):
        local = dataType in (4, 6, 10)
        calls: list[list[Any]] = []
        for h in handles:
            rel = C.sim_handle_parent if local else -1
            if dataType in (3, 4, 9, 10):
                calls.append(["getObjectPosition", [h, rel]])
            if dataType in (5, 6, 9, 10):
                calls.append(["getObjectOrientation", [h, rel]])
        for failed, value in conn.session.fetch(calls):
            floats.extend([0.0, 0.0, 0.0] if failed else value)
    else:
        return C.simx_return_illegal_opmode_flag | C.simx_return_remote_error_flag, [], [], [], []
    return C.simx_return_ok, handles, ints, floats, strings


# -- sensors, joints, poses -------------------------------------------------------------------

def simxReadProximitySensor(clientID: int, sensorHandle: int,
                            operationMode: int) -> tuple[int, bool, list[float], int, list[float]]:
    """(returnCode, detectionState, detectedPoint, detectedObjectHandle, detectedSurfaceNormalVector);
    the point is in the sensor frame, on its axis: its norm is the distance."""
    conn = _connections.get(clientID)
    if operationMode == _BUFFER and conn is not None and conn.open:
        # A streamed sonar read every tick (16 a P3-DX tick): the shortest way, when it is fresh.
        session = conn.session
        key = ("readProximitySensor", sensorHandle)
        value = session.latest(key)
        if value is not None:   # its point and normal are new lists (rebuilt at each read)
            return C.simx_return_ok, bool(value[0]), value[2], value[3], value[4]
        rc, value = _buffered(session, key)
    else:
        rc, value = _read(clientID, "readProximitySensor", [sensorHandle], operationMode)
    if value is None:
        return rc, False, [0.0, 0.0, 0.0], 0, [0.0, 0.0, 0.0]
    result, _, point, obj, normal = value
    return rc, bool(result), list(point), int(obj), list(normal)


def simxGetJointPosition(clientID: int, jointHandle: int, operationMode: int) -> tuple[int, float]:
    """(returnCode, position): the wheel angle in radians, wrapped to [-pi, pi)."""
    rc, value = _read(clientID, "getJointPosition", [jointHandle], operationMode)
    return rc, 0.0 if value is None else float(value)


def simxGetJointForce(clientID: int, jointHandle: int, operationMode: int) -> tuple[int, float]:
    """(returnCode, force): rob1a's wheels report no torque (0.0)."""
    rc, value = _read(clientID, "getJointPosition", [jointHandle], operationMode)
    return rc, 0.0


def simxGetObjectPosition(clientID: int, objectHandle: int, relativeToObjectHandle: int,
                          operationMode: int) -> tuple[int, list[float]]:
    """(returnCode, [x, y, z]) in metres, world frame (-1) or relative to an object."""
    conn = _connections.get(clientID)
    if operationMode == _BUFFER and conn is not None and conn.open:
        session = conn.session
        key = ("getObjectPosition", objectHandle, relativeToObjectHandle)
        value = session.latest(key)
        if value is not None:   # a new list (rebuilt at each read)
            return C.simx_return_ok, value
        rc, value = _buffered(session, key)
    else:
        rc, value = _read(clientID, "getObjectPosition", [objectHandle, relativeToObjectHandle], operationMode)
    return rc, [0.0, 0.0, 0.0] if value is None else list(value)


def simxGetObjectOrientation(clientID: int, objectHandle: int, relativeToObjectHandle: int,
                             operationMode: int) -> tuple[int, list[float]]:
    """(returnCode, [alpha, beta, gamma]) in radians."""
    rc, value = _read(clientID, "getObjectOrientation", [objectHandle, relativeToObjectHandle], operationMode)
    return rc, [0.0, 0.0, 0.0] if value is None else list(value)


def simxSetJointTargetVelocity(clientID: int, jointHandle: int, targetVelocity: float, operationMode: int) -> int:
    """Queue a wheel joint target speed (rad/s); applied at the next step."""
    return _set(clientID, "setJointTargetVelocity", [jointHandle, float(targetVelocity)], operationMode,
                ("setJointTargetVelocity", jointHandle))


# -- communication and simulation -------------------------------------------------------------

def simxPauseCommunication(clientID: int, pause: bool) -> int:
    """Hold the queued commands (True) or send them all together now (False)."""
    conn = _conn(clientID)
    if conn is None:
        return C.simx_return_initialize_error_flag
    conn.session.paused = bool(pause)  # unpaused: the held commands go together with the next round trip
    if not pause and not conn.session.stepped:
        conn.session.flush()  # on the wall clock, not waiting for our steps: now
    return C.simx_return_ok


def simxSynchronous(clientID: int, enable: bool) -> int:
    """Stepping mode on/off. Under rob1a run the run is in lockstep either way; by hand
    (``rob1a-vrep-bridge``) it holds the sim's ticks for :func:`simxSynchronousTrigger`."""
    conn = _conn(clientID)
    if conn is None:
        return C.simx_return_initialize_error_flag
    if bool(enable) != conn.synchronous:
        rc, _ = _blocking(conn, "setStepping", [bool(enable)])
        if rc != C.simx_return_ok:
            return rc
        conn.session.synchronous = bool(enable)
        if not enable and not conn.session.sim_time:
            conn.session.flush()  # what waited for the next step goes now
    return C.simx_return_ok


@atexit.register
def _release_stepping() -> None:
    """A program that ends in synchronous mode (even by an exception) lets the sim go on."""
    for conn in _connections.values():
        if conn.open and conn.synchronous:
            try:
                conn.session.client.call_raw("sim.setStepping", [False], timeout_s=1.0)
            except (RemoteError, ServerUnreachable):
                pass
            conn.session.synchronous = False


def simxSynchronousTrigger(clientID: int) -> int:
    """Step the simulation exactly one tick (queued commands first)."""
    conn = _conn(clientID)
    if conn is None:
        return C.simx_return_initialize_error_flag
    conn.session.step()
    return C.simx_return_ok


def simxStartSimulation(clientID: int, operationMode: int) -> int:
    """The run is already going: ok."""
    conn = _conn(clientID)
    if conn is None:
        return C.simx_return_initialize_error_flag
    rc, _ = _blocking(conn, "startSimulation", [])
    return rc if operationMode & 0xFF0000 == C.simx_opmode_blocking else C.simx_return_ok


def simxStopSimulation(clientID: int, operationMode: int) -> int:
    """Ask the run to end (the wheels stop)."""
    conn = _conn(clientID)
    if conn is None:
        return C.simx_return_initialize_error_flag
    conn.session.flush()
    rc, _ = _blocking(conn, "stopSimulation", [])
    return rc


def simxGetPingTime(clientID: int) -> tuple[int, int]:
    """(returnCode, pingTime ms): one real round trip to the server."""
    conn = _conn(clientID)
    if conn is None:
        return C.simx_return_initialize_error_flag, 0
    start = _perf()
    conn.session.flush()
    conn.session.client.call_raw("rob1a.time", [])
    return C.simx_return_ok, int(round((_perf() - start) * 1000.0))


def simxGetLastCmdTime(clientID: int) -> int:
    """Simulation time (ms) of the last command reply."""
    conn = _conn(clientID)
    if conn is None:
        return 0
    return int(round(float(conn.session.client.call_raw("rob1a.time", [])[0]) * 1000.0))


def simxGetInMessageInfo(clientID: int, infoType: int) -> tuple[int, int]:
    """(returnCode, info): only simx_headeroffset_server_state (bit 0: running) is known."""
    conn = _conn(clientID)
    if conn is None:
        return -1, 0
    return 1, 1 if conn.session.running else 0


def simxAddStatusbarMessage(clientID: int, message: str, operationMode: int) -> int:
    """Add a line to the run log."""
    conn = _conn(clientID)
    if conn is None:
        return C.simx_return_initialize_error_flag
    rc, _ = _blocking(conn, "addStatusbarMessage", [str(message)])
    return rc


def no_such_function(module: str, name: str) -> AttributeError:
    """What ``vrep.<name>`` / ``sim.<name>`` raises for a legacy function rob1a does not have
    (the shipped modules' ``__getattr__``): one line naming it, as CoppeliaSim names an
    unknown function (``No such function: ...``)."""
    if name.startswith("simx"):
        return AttributeError(f"No such function: {module}.{name} (rob1a's legacy remote API does not "
                              f"implement it; docs/vrep.md lists the supported calls)")
    return AttributeError(f"module {module!r} has no attribute {name!r}")
