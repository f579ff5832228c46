"""A CoppeliaSim child script as the run's controller (``rob1a run --lua SCRIPT.lua``).

The run description ``program`` has the sim and the program bridge
(:class:`rob1a_vrep.node.ProgramBridge`, the lockstep participant ``control``). Here, in the
runner's process and thread, the script runs in the Lua host
(:class:`rob1a_vrep.lua_host.ChildScript`) over the :class:`rob1a_vrep.objects.ObjectModel`
of the bridge, as CoppeliaSim runs a child script:

- ``sysCall_init`` once the run's first tick is complete;
- then per turn of the run loop (:meth:`LuaRun.turn`) ``sysCall_actuation``, one step of
  the run (the bridge sends ``cmd_vel``, acknowledges the tick and spins until the next one
  is complete), ``sysCall_sensing``;
- ``sysCall_cleanup`` when the run is over (its time limit, or ``sim.stopSimulation()``).

``print`` and ``sim.addLog`` lines go to the run log (``lua: ...``) and to ``program.log``;
drawn points go out on ``vrep/drawing`` (recorded, plotted). A Lua error (syntax, runtime,
a failing ``sim`` call) ends the run ``crashed`` with Lua's message and line. The end as
:class:`rob1a_bringup.controllers.program.ControllerEnd`: ``finished`` (the script stopped the
simulation), ``time limit`` or ``crashed``.

No rclpy here: the executor and the bridge come from the runner.
"""

from __future__ import annotations

from pathlib import Path
from dataclasses import dataclass
from typing import IO, TYPE_CHECKING, Any, Callable

from rob1a_bringup.controllers.program import PROGRAM_LOG, ProgramError, ProgramRuntime, ScriptController, run_log
from rob1a_bringup.run.controller import ControllerEnd, ControllerPlan

if TYPE_CHECKING:
    pass

__all__ = ["LuaController", "LuaRun", "check_lua"]


def check_lua(text: str) -> Path:
    """The script's path, resolved; a missing file or one that is not ``.lua`` is refused."""
    path = Path(text).expanduser()
    if not path.exists():
        raise ProgramError(f"--lua {text}: no such file")
    if not path.is_file() or path.suffix != ".lua":
        raise ProgramError(f"--lua {text}: not a Lua file (expected a .lua child script, e.g. wall_follow.lua)")
    return path.resolve()


class LuaRun:
    """The child script of one run (see the module doc); the same face to the runner as
    :class:`rob1a_bringup.controllers.program.ProgramRun` (``turn``, ``check``, ``close``, ``summary``).

    ``log(text)`` adds a line to the run log (at the run's current sim time)."""

    def __init__(self, script: Path, out_dir: Path, bridge: Any, spin: Callable[[float], None],
                 keep_waiting: Callable[[], bool], *, log: Callable[[str], None] | None = None) -> None:
        from rob1a_vrep.objects import ObjectModel

        self.program = script
        self.bridge = bridge
        self._spin = spin
        bridge.spin = spin
        bridge.keep_waiting = keep_waiting
        self.model = ObjectModel(bridge)
        bridge.drawing_source = self.model.take_new_drawing_points
        self.messages: list[str] = []
        self.log_path = out_dir / PROGRAM_LOG
        self._run_log = log
        self._file: IO[str] | None = None
        self._script: Any = None
        self._end: ControllerEnd | None = None
        self._ended = False   # sysCall_cleanup done (or the script never loaded)

    def _print(self, text: str) -> None:
        """A line of the script's (print, sim.addLog): program.log and the run log."""
        self.messages.append(text)
        if self._file is not None:
            self._file.write(f"{self.bridge.sim_time:9.2f} s  {text}\n")
            self._file.flush()
        if self._run_log is not None:
            self._run_log(f"lua: {text}")

    def turn(self) -> None:
        """One turn of the run loop: load and init, or one tick of the script; else spin."""
        if self._end is not None:
            return   # the run's next check ends the run: no 10 ms spin a turn until then
        if self.bridge.holding is None:
            self._spin(0.01)
            return
        from rob1a_vrep.lua_host import ChildScript, LuaScriptError

        try:
            if self._script is None:
                self._file = open(self.log_path, "w", encoding="utf-8")  # noqa: SIM115 - closed in close()
                self._file.write(f"child script {self.program} (Lua host: rob1a_vrep.lua_host)\n")
                self._script = ChildScript.from_file(self.model, self.program, log=self._print,
                                                    folder=self.log_path.parent)
                self._script.init()
                return
            if not self._script.tick():
                self._finish()
        except LuaScriptError as exc:
            self._crash(str(exc))

    def _finish(self) -> None:
        from rob1a_vrep.lua_host import LuaScriptError

        try:
            self._script.cleanup()
        except LuaScriptError as exc:
            self._crash(str(exc))
            return
        self._ended = True
        if self.bridge.time_limit_reached:
            self._end = ControllerEnd("time limit", f"the run reached its time limit (t = {self._time():g} s, "
                                   "--max-time); sysCall_cleanup done")
        else:
            self._end = ControllerEnd("finished", f"the child script stopped the simulation at t = {self._time():.2f} s")

    def _crash(self, message: str) -> None:
        self._ended = True
        if self._file is not None:
            self._file.write(f"{self.bridge.sim_time:9.2f} s  error: {message}\n")
        self._end = ControllerEnd("crashed", f"Lua error: {message}", [f"lua: error: {message}"])

    def check(self) -> ControllerEnd | None:
        """The end of the run, once it came."""
        return self._end

    def _time(self) -> float:
        return float(self.bridge.sim_time)

    def close(self) -> None:
        """sysCall_cleanup if the run ended otherwise (Ctrl-C, the sim's end), close the log."""
        if self._script is not None and not self._ended:
            self._ended = True
            try:
                self._script.cleanup()
            except Exception as exc:  # noqa: BLE001 - the run is over either way; say why in the log
                self._print(f"sysCall_cleanup failed: {exc}")
        if self._file is not None:
            self._file.close()
            self._file = None
        elif not self.log_path.exists():
            self.log_path.write_text("(the child script was not started: the run ended before its first tick)\n")

    def summary(self) -> dict[str, Any]:
        """What summary.json says about the script."""
        return {"path": str(self.program), "language": "lua", "log": PROGRAM_LOG, "steps": self.bridge.steps,
                "messages": self.messages[-20:],
                "drawing_points": sum(len(p) for p in self.model.drawing_points().values())}


@dataclass(frozen=True)
class LuaController(ScriptController):
    """``--lua SCRIPT.lua``: a CoppeliaSim child script, run in this process where a program
    would run (the run description ``program``)."""

    kind = "lua"

    @classmethod
    def from_text(cls, text: str | Path) -> LuaController:
        """The script named on a command line (checked: an existing ``.lua`` file)."""
        return cls(check_lua(str(text)))

    def runtime(self, plan: ControllerPlan, *, realtime: bool, rtf: float) -> ProgramRuntime:
        def make(bridge: Any, context: Any, spin: Callable[[float], None], keep_waiting: Callable[[], bool]) -> LuaRun:
            return LuaRun(self.path, context.out_dir, bridge, spin, keep_waiting, log=run_log(context, bridge))
        return ProgramRuntime(make)
