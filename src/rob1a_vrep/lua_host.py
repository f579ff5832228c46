"""CoppeliaSim child scripts in embedded Lua 5.4 (lupa), over the object model.

:class:`ChildScript` loads a child script, calls ``sysCall_init`` once (:meth:`init`),
then per tick ``sysCall_actuation`` -> one simulation step -> ``sysCall_sensing``
(:meth:`tick`, the order of CoppeliaSim's main script), and ``sysCall_cleanup`` at the end
(:meth:`cleanup`). The script sees a ``sim`` table with the calls of the object model
(the names of both V-REP 3 and CoppeliaSim 4: ``sim.getObjectHandle``, ``sim.getObject``,
``sim.readProximitySensor``, ``sim.setJointTargetVelocity``, ``sim.getObjectPosition``,
``sim.getObjectOrientation``, ``sim.addDrawingObject(Item)``, ...). Vectors are Lua
tables (1-based). ``print`` goes to the ``log`` callback (the run log); with a ``folder``,
``io.open`` of a relative path opens it there (the run folder). A failing call (an
unknown object name) raises a Lua error at the script's line, naming the function, as in
CoppeliaSim; so does a call rob1a does not implement (:data:`LUA_FUNCTIONS` lists those it does).
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any, Callable

import lupa.lua54 as lupa

from rob1a_interfaces.errors import Rob1aError
from rob1a_vrep.objects import HANDLE_WORLD, ObjectModel, UnknownObject
from rob1a_vrep.remote_api import SIM_CONSTANTS

__all__ = ["ChildScript", "LUA_FUNCTIONS", "LuaScriptError"]

# Each sim.* function is a Python function returning (true, values...) or (false, message),
# wrapped in Lua so a failure is a Lua error at the script's line (level 2), as CoppeliaSim's own
# functions raise them.
_WRAP = """
local functions, constants = ...
local error, pack, unpack = error, table.pack, table.unpack   -- a script may reuse these global names
local function wrap(name, f)
    return function(...)
        local r = pack(f(...))
        if not r[1] then error(r[2] .. " (in function 'sim." .. name .. "')", 2) end
        return unpack(r, 2, r.n)
    end
end
local sim = {}
for name, f in pairs(functions) do sim[name] = wrap(name, f) end
for name, v in pairs(constants) do sim[name] = v end
return sim
"""
# print -> the log callback (tab-separated, as Lua's); io.open of a relative path -> the run folder.
_HOST = """
local log, folder = ...
local pack, concat, tostring = table.pack, table.concat, tostring
print = function(...)
    local t = pack(...)
    for i = 1, t.n do t[i] = tostring(t[i]) end
    log(concat(t, "\\t", 1, t.n))
end
if folder then
    local open = io.open
    io.open = function(path, ...)
        if type(path) == "string" and path:sub(1, 1) ~= "/" then path = folder .. "/" .. path end
        return open(path, ...)
    end
end
"""
_FAILURES = (Rob1aError, TypeError, ValueError, KeyError, IndexError)
"""What a sim.* call raises for bad arguments: answered as a Lua error, never a Python traceback."""
_UNKNOWN_CALL = re.compile(r"attempt to call a nil value \(field '(\w+)'\)")


LUA_FUNCTIONS = (
    "getObjectHandle", "getObject", "getObjectAssociatedWithScript", "getObjectParent", "getObjectChild",
    "getObjectType", "getObjectName", "getObjectAlias", "readProximitySensor", "setJointTargetVelocity",
    "getJointTargetVelocity", "getJointPosition", "getObjectPosition", "getObjectOrientation",
    "getSimulationTime", "getSimulationTimeStep", "getSimulationState", "stopSimulation", "addDrawingObject",
    "addDrawingObjectItem", "removeDrawingObject", "addStatusbarMessage", "addLog",
)
"""The ``sim.*`` functions a child script can call (docs/vrep.md lists them, tested)."""


class LuaScriptError(Rob1aError):
    """The child script failed: its Lua error message (file and line)."""


class ChildScript:
    """One child script attached to the robot (``sim.handle_self`` is the robot body)."""

    def __init__(self, model: ObjectModel, source: str, *, name: str = "childScript",
                 log: Callable[[str], None] | None = None, folder: str | Path | None = None) -> None:
        self.model = model
        self.name = name
        self.log = log or model.messages.append
        self._lua: Any = lupa.LuaRuntime(unpack_returned_tuples=True, register_eval=False)  # type: ignore[call-arg]
        self._table = self._lua.table_from
        g: Any = self._lua.globals()
        g.sim = self._sim_table()
        self._lua.execute(_HOST, lambda text: self.log(str(text)), str(folder) if folder is not None else None,
                          name="=rob1a")
        self._run(lambda: self._lua.execute(source, name=f"@{name}"), "loading")
        self.initialized = False

    @classmethod
    def from_file(cls, model: ObjectModel, path: str | Path, **kwargs: Any) -> "ChildScript":
        """Load a script file."""
        file = Path(path)
        if not file.is_file():
            raise LuaScriptError(f"Lua script {str(file)!r} not found")
        return cls(model, file.read_text(encoding="utf-8"), name=file.name, **kwargs)

    # -- the sim table ------------------------------------------------------------------

    def _vector(self, values: Any) -> Any:
        return self._table(list(values))

    def _list(self, table: Any) -> list[float] | None:
        if table is None:
            return None
        if lupa.lua_type(table) != "table":
            raise Rob1aError(f"expected a table of numbers, got {table!r}")
        return [float(table[i]) for i in range(1, len(table) + 1)]

    def _sim_table(self) -> Any:
        m = self.model

        def get_handle(name: Any) -> int:
            name = str(name)
            obj = m.find(name)
            if obj is None:
                raise UnknownObject(f"object does not exist: {name!r}")
            return obj.handle

        def rel(handle: Any) -> int:
            return HANDLE_WORLD if handle is None else int(handle)

        def read_proximity(handle: Any) -> tuple[Any, ...]:
            result, distance, point, obj, normal = m.read_proximity_sensor(int(handle))
            return result, distance, self._vector(point), obj, self._vector(normal)

        def add_drawing_object(kind: Any, size: Any = 1.0, tolerance: Any = 0.0, parent: Any = -1,
                               max_items: Any = 0, *rest: Any) -> int:
            return m.add_drawing_object(int(kind), float(size), int(max_items or 0))

        functions: dict[str, Any] = {
            "getObjectHandle": get_handle,
            "getObject": get_handle,
            "getObjectAssociatedWithScript": lambda handle=-4: m.body.handle,
            "getObjectParent": lambda h: m.parent(int(h)),
            "getObjectChild": lambda h, i: m.child(int(h), int(i)),
            "getObjectType": lambda h: m.get(int(h)).type,
            "getObjectName": lambda h: m.get(int(h)).name,
            "getObjectAlias": lambda h, options=-1: m.get(int(h)).alias,
            "readProximitySensor": read_proximity,
            "setJointTargetVelocity": lambda h, v, *rest: m.set_joint_target_velocity(int(h), float(v)),
            "getJointTargetVelocity": lambda h: m.joint_target_velocity(int(h)),
            "getJointPosition": lambda h: m.joint_position(int(h)),
            "getObjectPosition": lambda h, r=None: self._vector(m.position(int(h), rel(r))),
            "getObjectOrientation": lambda h, r=None: self._vector(m.orientation(int(h), rel(r))),
            "getSimulationTime": lambda: m.time,
            "getSimulationTimeStep": lambda: m.tick_period,
            "getSimulationState": m.simulation_state,
            "stopSimulation": lambda *a: m.stop(),
            "addDrawingObject": add_drawing_object,
            "addDrawingObjectItem": lambda h, data=None: m.add_drawing_object_item(int(h), self._list(data)),
            "removeDrawingObject": lambda h: m.remove_drawing_object(int(h)),
            "addStatusbarMessage": lambda text: self.log(str(text)),
            "addLog": lambda level, text: self.log(str(text)),
        }
        assert set(functions) == set(LUA_FUNCTIONS), "keep LUA_FUNCTIONS in step with the sim table"

        def guarded(fn: Callable[..., Any]) -> Callable[..., Any]:
            def call(*args: Any) -> Any:
                try:
                    result = fn(*args)
                except _FAILURES as exc:
                    return False, str(exc.args[0] if isinstance(exc, KeyError) and exc.args else exc)
                if isinstance(result, tuple):
                    return (True, *result)
                return True, result
            return call

        return self._lua.execute(_WRAP, self._lua.table_from({k: guarded(f) for k, f in functions.items()}),
                                 self._lua.table_from(dict(SIM_CONSTANTS)), name="=rob1a")

    # -- the script's life ----------------------------------------------------------------

    def _run(self, fn: Callable[[], Any], phase: str) -> Any:
        try:
            return fn()
        except (lupa.LuaError, Rob1aError) as exc:  # Lua's own errors and the sim calls' (unknown names)
            message = str(exc).strip().splitlines()[0] if str(exc).strip() else "error"
            message = message.removeprefix("error loading code: ")
            unknown = _UNKNOWN_CALL.search(message)
            if unknown and unknown.group(1) not in LUA_FUNCTIONS:
                message += f" (no function {unknown.group(1)!r} in rob1a's sim table: docs/vrep.md lists the supported calls)"
            raise LuaScriptError(f"{self.name}: {phase}: {message}") from None

    def _call(self, function: str) -> Any:
        g: Any = self._lua.globals()
        fn = g[function]
        if fn is None:
            return None
        return self._run(fn, function)

    def init(self) -> None:
        """sysCall_init, once."""
        self._call("sysCall_init")
        self.initialized = True

    def tick(self) -> bool:
        """sysCall_actuation, one simulation step, sysCall_sensing; False once the run is over."""
        if not self.initialized:
            self.init()
        if not self.model.running:
            return False
        self._call("sysCall_actuation")
        if not self.model.step():
            return False
        self._call("sysCall_sensing")
        return True

    def cleanup(self) -> None:
        """sysCall_cleanup, at the end."""
        self._call("sysCall_cleanup")

    def run(self) -> None:
        """init, ticks until the run is over, cleanup (for tests and batch runs)."""
        self.init()
        try:
            while self.tick():
                pass
        finally:
            self.cleanup()
