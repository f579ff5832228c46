"""The ZMQ remote API, as a pure request handler: CBOR bytes in, CBOR bytes out.

It answers exactly what CoppeliaSim's ``ZMQ remote API server`` add-on answers, as the
official client (``coppeliasim-zmqremoteapi-client``) expects: a request is a map
``{func, args, uuid, ver?, lang?, timeout?, argsL?}``, a reply ``{ret: [...]}`` or
``{err: "..."}``; ``zmqRemoteApi.require(name)`` loads a namespace and
``zmqRemoteApi.info(name)`` describes it (``{key: {func: {}} | {const: value}}``); an
unknown function is answered ``No such function: <name>``; an error inside a function as
``<message> (in function '<name>')``. A request without ``uuid`` (an older client) gets the
server's version-mismatch reply.

Besides ``sim`` it serves ``rob1a`` (``require('rob1a')``), the few calls rob1a's own
clients need: sleep until a sim time, step, a full readings snapshot, percent wheel speeds.

Time: ``sim.step`` is exactly one tick, in stepping mode or not. A client that is not in
stepping mode and never waits (no ``sim.step``, no ``rob1a.sleepUntil``) still advances the
simulation: after :data:`POLL_BUDGET` consecutive calls without a step in between, the
handler steps one tick (deterministic; a normal control tick makes ~20 calls).
"""

from __future__ import annotations

import math
import time
from typing import Any, Callable, Mapping, Sequence

import cbor2

from rob1a_interfaces.errors import Rob1aError
from rob1a_vrep.watch_wire import LOCAL_CALLS_KEY, WatchSet
from rob1a_vrep.objects import (
    HANDLE_PARENT, HANDLE_WORLD, OBJECT_DUMMY, OBJECT_JOINT, OBJECT_PROXIMITY_SENSOR, OBJECT_SHAPE,
    ObjectModel, UnknownObject,
)

__all__ = ["POLL_BUDGET", "PROTOCOL_VERSION", "RemoteApiHandler", "SIM_CONSTANTS", "percent_to_rad_s"]

PROTOCOL_VERSION = 2
POLL_BUDGET = 200
"""Consecutive calls without a step after which a non-stepping client's sim steps one tick."""

SIM_CONSTANTS: Mapping[str, int] = {
    "handle_world": HANDLE_WORLD, "handle_all": -2, "handle_self": -4, "handle_parent": HANDLE_PARENT,
    "handle_scene": -12, "handle_app": -13,
    "object_shape_type": OBJECT_SHAPE, "object_joint_type": OBJECT_JOINT, "object_graph_type": 2,
    "object_camera_type": 3, "object_dummy_type": OBJECT_DUMMY,
    "object_proximitysensor_type": OBJECT_PROXIMITY_SENSOR,
    "simulation_stopped": 0x00, "simulation_paused": 0x08, "simulation_advancing": 0x10,
    "simulation_advancing_firstafterstop": 0x10, "simulation_advancing_running": 0x11,
    "simulation_advancing_lastbeforepause": 0x13, "simulation_advancing_firstafterpause": 0x14,
    "simulation_advancing_abouttostop": 0x15, "simulation_advancing_lastbeforestop": 0x16,
    "drawing_points": 0, "drawing_lines": 1, "drawing_triangles": 2, "drawing_trianglepoints": 3,
    "drawing_quadpoints": 4, "drawing_discpoints": 5, "drawing_cubepoints": 6, "drawing_spherepoints": 7,
    "drawing_cyclic": 0x001000,
    "verbosity_none": 100, "verbosity_errors": 200, "verbosity_warnings": 300, "verbosity_loadinfos": 400,
    "verbosity_scripterrors": 420, "verbosity_scriptwarnings": 430, "verbosity_scriptinfos": 450,
    "verbosity_infos": 500, "verbosity_debug": 600,
}

_MODULES = ("sim", "rob1a")

_CALL_ERRORS = (Rob1aError, TypeError, ValueError, KeyError, IndexError)
"""What a call's bad arguments raise: answered as the call's error, never fatal."""

MAX_WATCH_SETS = 64
"""Watch sets kept (``rob1a.fetch``); the oldest goes first. A client re-sends its reads
when the server no longer knows its set."""


def percent_to_rad_s(model: ObjectModel, percent: float, what: str) -> float:
    """The lab's % of full wheel speed (-100..100) as a joint speed in rad/s."""
    if not isinstance(percent, (int, float)) or isinstance(percent, bool) or not math.isfinite(percent):
        raise Rob1aError(f"{what} speed must be a number between -100 and 100, got {percent!r}")
    if not -100.0 <= percent <= 100.0:
        raise Rob1aError(f"{what} speed must be between -100 and 100 %, got {percent!r}")
    return float(percent) / 100.0 * model.link.robot.wheels.max_speed


def _object_functions(m: ObjectModel) -> dict[str, Callable[..., Any]]:
    """``sim.*`` that find objects and walk the scene tree."""

    def get_object(path: str, options: Any = None) -> int:
        obj = m.find(path)
        if obj is None:
            if isinstance(options, dict) and options.get("noError"):
                return -1
            raise UnknownObject(f"object does not exist: {path!r}")
        return obj.handle

    def get_object_handle(name: str) -> int:
        silent = isinstance(name, str) and name.endswith("@silentError")
        obj = m.find(name[: -len("@silentError")] if silent else name)
        if obj is None:
            if silent:
                return -1
            raise UnknownObject(f"object does not exist: {name!r}")
        return obj.handle

    def get_object_alias(handle: int, options: int = -1) -> str:
        obj = m.get(handle)
        return obj.alias if options in (-1, 0, 1) else obj.path

    def get_objects_in_tree(handle: int = HANDLE_WORLD, kind: int = -1, options: int = 0) -> list[int]:
        out: list[int] = []
        todo = [handle] if handle != HANDLE_WORLD else [o.handle for o in m.children(HANDLE_WORLD)]
        while todo:
            h = todo.pop(0)
            if kind in (-1, m.get(h).type):
                out.append(h)
            todo = [c.handle for c in m.children(h)] + todo
        return out

    return {
        "getObject": get_object,
        "getObjectHandle": get_object_handle,
        "getObjectAlias": get_object_alias,
        "getObjectType": lambda h: m.get(h).type,
        "getObjectParent": m.parent,
        "getObjectChild": m.child,
        "getObjectsInTree": get_objects_in_tree,
    }


def _state_functions(m: ObjectModel) -> dict[str, Callable[..., Any]]:
    """``sim.*`` that read the sensors, joints and poses or set a joint's speed."""
    return {
        "readProximitySensor": m.read_proximity_sensor,
        "setJointTargetVelocity": lambda h, v, *rest: m.set_joint_target_velocity(h, v),
        "getJointTargetVelocity": m.joint_target_velocity,
        "getJointPosition": m.joint_position,
        "getJointVelocity": m.joint_velocity,
        "getObjectPosition": lambda h, rel=HANDLE_WORLD: m.position(h, rel),
        "getObjectOrientation": lambda h, rel=HANDLE_WORLD: m.orientation(h, rel),
    }


class RemoteApiHandler:
    """Turns remote API requests into calls on one :class:`ObjectModel`.

    ``log`` receives the messages a program adds (``sim.addLog``, status bar); the run
    log in a real run. ``poll_budget`` (None: off) is the free-running rule above.
    """

    def __init__(self, model: ObjectModel, *, log: Callable[[str], None] | None = None,
                 poll_budget: int | None = POLL_BUDGET) -> None:
        self.model = model
        self.log = log or model.messages.append
        self.poll_budget = poll_budget
        self._stepping: dict[str, int] = {}
        self._last_seen: dict[str, float] = {}   # uuid -> wall time of its last request (while any steps)
        self._calls_since_step = 0
        self._current_uuid = ""
        self._required: set[str] = set()
        self._watches: dict[int, WatchSet] = {}
        self._next_watch = 0
        self.sim_functions: dict[str, Callable[..., Any]] = self._sim_functions()
        self.rob1a_functions: dict[str, Callable[..., Any]] = self._rob1a_functions()

    # -- bytes -> bytes -----------------------------------------------------------------

    def handle(self, raw: bytes) -> bytes:
        """One CBOR request in, one CBOR reply out; never raises."""
        try:
            request = cbor2.loads(raw)
        except Exception as exc:  # noqa: BLE001 - a bad message is answered, not fatal
            return cbor2.dumps({"err": f"Error trying to decode received data: {exc}"})
        try:
            return cbor2.dumps(self.handle_request(request))
        except Exception as exc:  # noqa: BLE001 - e.g. a value CBOR cannot encode
            return cbor2.dumps({"err": f"Error while trying to encode data to send: {exc}"})

    def handle_request(self, request: Any) -> dict[str, Any]:
        """One decoded request -> the reply map."""
        if not isinstance(request, dict) or "uuid" not in request:
            return {"success": False,
                    "error": "The client ZeroMQ remote API version does not match CoppeliaSim's version"}
        func = request.get("func")
        self._current_uuid = str(request["uuid"])
        if self._stepping:
            self._last_seen[self._current_uuid] = time.monotonic()
        if func == "_*end*_":
            self._stepping.pop(self._current_uuid, None)
            return {}
        if func == "_*executed*_":
            return {"ret": []}
        if not isinstance(func, str) or not func:
            return {"err": f"No such function: {func}"}
        args = request.get("args") or []
        if not isinstance(args, list):
            args = [args]
        target = self._lookup(func)
        if target is None:
            return {"err": f"No such function: {func}"}
        local = request.get(LOCAL_CALLS_KEY)
        if type(local) is int and local > 0:
            self._count_local_calls(local)
        if not func.startswith("rob1a.") and func not in ("sim.step", "sim.wait"):
            self._count_call()
        try:
            result = target(*args)
        except (Rob1aError, TypeError, ValueError, KeyError, IndexError) as exc:
            message = exc.args[0] if isinstance(exc, KeyError) and exc.args else exc
            return {"err": f"{message} (in function '{func}')"}
        if result is None:
            return {"ret": []}
        if isinstance(result, tuple):
            return {"ret": list(result)}
        return {"ret": [result]}

    @property
    def watch_sets(self) -> int:
        """How many ``rob1a.fetch`` watch sets this handler holds."""
        return len(self._watches)

    def _watch_set(self, watch: Any, resolve: Callable[[Any], Callable[..., Any] | None]) -> tuple[int, WatchSet]:
        """A ``rob1a.fetch`` watch set: an id given before, or a list of [func, args] reads to
        keep (answered with its new id). The reads a program streams are the same every tick:
        sent and looked up once, not with every step."""
        if isinstance(watch, int) and not isinstance(watch, bool):
            known = self._watches.get(watch)
            if known is None:
                raise Rob1aError(f"unknown watch set {watch}")
            return watch, known
        if not isinstance(watch, list):
            raise Rob1aError(f"a watch set is an id or a list of [func, args], got {watch!r}")
        reads, readers = [], []
        for call in watch:
            if not (isinstance(call, list) and len(call) == 2 and isinstance(call[1], list)):
                raise Rob1aError(f"a watched read is [func, args], got {call!r}")
            fn = resolve(call[0])
            if fn is None:
                raise Rob1aError(f"No such function: {call[0]}")
            reads.append((call[0], fn, call[1]))
            readers.append(self._reader(fn, call[1]))
        self._next_watch += 1
        watch_id = self._next_watch
        self._watches[watch_id] = WatchSet(reads, _CALL_ERRORS, readers, self.model.snapshot)
        if len(self._watches) > MAX_WATCH_SETS:   # a client that changes its reads all the time
            del self._watches[next(iter(self._watches))]
        return watch_id, self._watches[watch_id]

    def _reader(self, fn: Callable[..., Any], args: list[Any]) -> Callable[[Any], Sequence[float]] | None:
        """A watched read's numbers straight from the tick's readings, when the model has
        such a reader for it (a proximity sensor, the robot's position), else None."""
        if fn is self.sim_functions.get("readProximitySensor") and len(args) == 1:
            return self.model.proximity_reader(args[0])
        if fn is self.sim_functions.get("getObjectPosition") and len(args) == 2:
            return self.model.position_reader(args[0], args[1])
        return None

    def _lookup(self, func: str) -> Callable[..., Any] | None:
        if func == "zmqRemoteApi.info":
            return self._info
        if func == "zmqRemoteApi.require":
            return self._require
        module, _, name = func.partition(".")
        if module == "sim":
            return self.sim_functions.get(name)
        if module == "rob1a":
            return self.rob1a_functions.get(name)
        return None

    # -- free running -------------------------------------------------------------------

    @property
    def stepping(self) -> bool:
        """True when some client is in stepping mode."""
        return any(level > 0 for level in self._stepping.values())

    def end_idle_stepping(self, idle_s: float) -> bool:
        """Clients in stepping mode that sent nothing for ``idle_s`` wall seconds leave it (as
        CoppeliaSim drops a client after its ``timeout``); True when one did."""
        now = time.monotonic()
        idle = [uuid for uuid, level in self._stepping.items()
                if level > 0 and now - self._last_seen.get(uuid, now) > idle_s]
        for uuid in idle:
            self._stepping.pop(uuid, None)
        return bool(idle)

    def _count_call(self) -> None:
        if self.poll_budget is None or self._stepping.get(self._current_uuid, 0) > 0:
            return
        self._calls_since_step += 1
        if self._calls_since_step >= self.poll_budget:
            self._step()

    def _count_local_calls(self, count: int) -> None:
        """Reads the client's process answered itself (rob1a_vrep.req_wire): counted as
        :meth:`_count_call` counts a call. That process sends on the call at which the budget
        is complete, so these never complete it."""
        if self.poll_budget is None or self._stepping.get(self._current_uuid, 0) > 0:
            return
        self._calls_since_step = min(self._calls_since_step + count, self.poll_budget - 1)

    def _step(self) -> bool:
        self._calls_since_step = 0
        return self.model.step()

    # -- zmqRemoteApi -------------------------------------------------------------------

    def _require(self, name: str) -> None:
        base = str(name).split("-")[0]
        if base not in _MODULES:
            raise Rob1aError(f"module '{name}' not found")
        self._required.add(base)

    def _info(self, name: str) -> dict[str, Any] | None:
        if name == "sim":
            info: dict[str, Any] = {k: {"func": {}} for k in self.sim_functions}
            info.update({k: {"const": v} for k, v in SIM_CONSTANTS.items()})
            return info
        if name == "rob1a":
            return {k: {"func": {}} for k in self.rob1a_functions}
        return None

    # -- sim.* ----------------------------------------------------------------------------

    def _sim_functions(self) -> dict[str, Callable[..., Any]]:
        """``sim.*`` by name, in the order ``zmqRemoteApi.info('sim')`` lists them."""
        return {**_object_functions(self.model), **_state_functions(self.model), **self._time_functions(),
                **self._output_functions()}

    def _time_functions(self) -> dict[str, Callable[..., Any]]:
        """Simulation time, stepping mode (per client uuid), start and stop."""
        m = self.model

        def set_stepping(enable: bool) -> int:
            level = self._stepping.get(self._current_uuid, 0)
            self._stepping[self._current_uuid] = level + 1 if enable else max(0, level - 1)
            self._last_seen[self._current_uuid] = time.monotonic()
            return level

        def step(wait: bool = True) -> None:
            self._step()

        def wait(dt: float, sim_time: bool = True) -> float:
            start = m.time
            m.step_until(start + float(dt))
            self._calls_since_step = 0
            return m.time - start - float(dt)

        return {
            "getSimulationTime": lambda: m.time,
            "getSimulationTimeStep": lambda: m.tick_period,
            "getSimulationState": m.simulation_state,
            "getStepping": lambda: self._stepping.get(self._current_uuid, 0) > 0,
            "setStepping": set_stepping,
            "step": step,
            "wait": wait,
            "startSimulation": lambda *a: m.start(),
            "stopSimulation": lambda *a: m.stop(),
        }

    def _output_functions(self) -> dict[str, Callable[..., Any]]:
        """What a program shows: drawing objects (the run's ``vrep/drawing``) and log lines."""
        m = self.model

        def add_drawing_object(kind: int, size: float = 1.0, tolerance: float = 0.0, parent: int = -1,
                               max_items: int = 0, *rest: Any) -> int:
            return m.add_drawing_object(int(kind), float(size), int(max_items))

        def add_log(verbosity: int, message: Any) -> None:
            self.log(str(message))

        return {
            "addDrawingObject": add_drawing_object,
            "addDrawingObjectItem": m.add_drawing_object_item,
            "removeDrawingObject": m.remove_drawing_object,
            "addLog": add_log,
            "addStatusbarMessage": lambda message: self.log(str(message)),
        }

    # -- rob1a.* ---------------------------------------------------------------------------

    def _rob1a_functions(self) -> dict[str, Callable[..., Any]]:
        m = self.model

        def sleep_until(t: float) -> float:
            reached = m.step_until(float(t))
            self._calls_since_step = 0
            return reached

        def advance(ticks: int = 1) -> tuple[float, bool]:
            for _ in range(int(ticks)):
                if not self._step():
                    break
            return m.time, m.running

        def sleep_for(seconds: float) -> tuple[float, bool]:
            seconds = float(seconds)
            if not math.isfinite(seconds) or seconds < 0:
                raise Rob1aError(f"sleep length must not be negative, got {seconds!r}")
            m.step_until(m.time + seconds)
            self._calls_since_step = 0
            return m.time, m.running

        def set_speed_percent(left: float, right: float) -> None:
            m.set_wheel_targets(percent_to_rad_s(m, left, "left"), percent_to_rad_s(m, right, "right"))

        def robot() -> dict[str, Any]:
            spec = m.link.robot
            return {"name": spec.name, "sonars": list(spec.sonar_names), "ticks_per_rev": spec.wheels.ticks_per_rev,
                    "max_speed": spec.wheels.max_speed, "radius": spec.wheels.radius, "track": spec.wheels.track,
                    "tick_period": m.tick_period, "has_compass": spec.has_compass,
                    "sonar_min_range": spec.sonar_min_range,
                    "sonar_handles": m.sonar_handles()}

        def readings() -> dict[str, Any]:
            r = m.link.readings()
            return {"time": r.time, "sonars": dict(r.sonars), "heading_deg": r.heading_deg,
                    "ticks": list(r.ticks), "pose": list(r.pose), "wheel_speeds": list(r.wheel_speeds),
                    "running": m.running}

        def resolve(name: Any) -> Callable[..., Any] | None:
            if not isinstance(name, str):
                return None
            return self.rob1a_functions.get(name[6:]) if name.startswith("rob1a.") else self.sim_functions.get(name)

        def fetch(calls: list[list[Any]], watch: Any = None) -> tuple[Any, ...]:
            """``calls`` in order, then the watched reads (``watch``: a watch set's id, or a new
            list of [func, args] reads to watch). Without ``watch``: (time, results); with it:
            (time, results, the watched values as rob1a_vrep.watch_wire packs them (numbers,
            others), indices of the watched reads that failed, watch id)."""
            watched = self._watch_set(watch, resolve) if watch is not None else None
            out = []
            for name, args in calls:
                fn = resolve(name)
                if fn is None:
                    raise Rob1aError(f"No such function: {name}")
                try:
                    out.append([0, fn(*args)])
                except _CALL_ERRORS as exc:
                    out.append([1, str(exc)])
            if watched is None:
                return m.time, out
            watch_id, watch_set = watched
            packed, others, failed = watch_set.answer()
            return m.time, out, packed, others, failed, watch_id

        return {
            "sleepUntil": sleep_until,
            "advance": advance,
            "sleepFor": sleep_for,
            "setSpeedPercent": set_speed_percent,
            "setWheelSpeeds": m.set_wheel_targets,
            "robot": robot,
            "readings": readings,
            "fetch": fetch,
            "objects": lambda: [[o.handle, o.name, o.path, o.alias, o.type, o.parent] for o in m.objects],
            "time": lambda: m.time,
            "running": lambda: m.running,
        }
