"""A student's program as the run's controller (``rob1a run --program PROGRAM``).

The run description ``program`` has the sim and the program bridge
(:class:`rob1a_vrep.node.ProgramBridge`, the lockstep participant ``control``). Here, in
the runner's process and thread:

- the remote API server over the :class:`rob1a_vrep.objects.ObjectModel` of the bridge,
  on two free localhost ports, so parallel runs never share one: ZMQ's wire
  (:class:`rob1a_vrep.zmtp_transport.ZmtpServer`, ZMTP on a plain socket: no libzmq thread
  between the client's bytes and this thread) for the official client, and rob1a's own
  plain-socket framing (:class:`rob1a_vrep.stream_transport.StreamServer`, ``rob1a://``)
  for the legacy modules, ``rob1a_v02`` and the sim-time patch, a faster round trip;
- the program, ``python -m rob1a_vrep.launch --endpoint ENDPOINT --zmq-endpoint ENDPOINT
  --zmq-over-stream PROGRAM``, a child that dies with the runner (the official client's
  requests reach the same handler over ``rob1a://`` there, :mod:`rob1a_vrep.req_wire`:
  two thread wake-ups fewer a call than over ZMQ), in the run folder, its stdout and
  stderr in ``program.log``
  (capped: :mod:`rob1a_bringup.controllers.program_log`), started once the run's first tick is
  complete (the sim waits for it from there). It reaches the run through the endpoint
  only: its environment names no ROS domain and turns ROS discovery off, so it cannot
  reach the run's nodes (the sim's parameters) over ROS by chance;
- :meth:`ProgramRun.turn`, one turn of the run loop: while the bridge holds a complete
  tick the sim waits for the program, so block in the server's poll; otherwise spin the
  executor (a step the program asks for spins it through the bridge);
- :meth:`ProgramRun.check`, the end: the program exited (0 -> ``finished``, else
  ``crashed`` with the last lines of its traceback), or the run reached its time limit
  (``time limit``: the program may end by itself within a second, else it is stopped,
  SIGTERM then SIGKILL 2 s later, to its whole process group), or the program held sim
  time still (:mod:`rob1a_vrep.stall`: it computed without sleeping, stepping or reading
  for the bridge's ``stall_notice`` wall seconds, said at once in the run log and on
  stderr; for its ``stall_limit``, ``stalled``, the program stopped the same way).

No rclpy here: the executor and the bridge come from the runner.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable, Mapping, Sequence

from rob1a_bringup.controllers.program_log import CappedLog
from rob1a_bringup.run.controller import ControllerEnd, ControllerPlan, ControllerStart, Overrides, RunContext, Summary, Turn
from rob1a_bringup.run.processes import stop_process
from rob1a_interfaces import speed_layers
from rob1a_interfaces.children import PARENT_FD_ENV, start_child
from rob1a_interfaces.errors import Rob1aError

if TYPE_CHECKING:
    from rclpy.node import Node
    
    from rob1a_interfaces.robot import RobotSpec
    from rob1a_interfaces.ros.spinning import SpinSlices
    from rob1a_sim import Scene

__all__ = ["PROGRAM_ENV_DROPPED", "PROGRAM_LOG", "ControllerEnd", "ProgramRun", "check_program",
           "program_environment",
           "traceback_tail"]

PROGRAM_LOG = "program.log"
END_GRACE_S = 1.0
"""Wall seconds a program has, once the run is over, to end by itself (its next sleep or
step tells it: a V-REP loop ``while simxGetConnectionId(c) != -1`` ends there) before it is
stopped."""
POLL_MS = 10
"""Longest wait in the server's poll, so the run loop's checks still come often."""
SPIN_BATCH = 32
"""Turns of a program's loop (a request served, or a slice) between the run's checks: every
few ms of a fast run rather than after each turn, which would cost as much as a good part of
the turns themselves; a result ends the batch at once."""


class ProgramError(Rob1aError):
    """A program that cannot be run (missing, not a Python file)."""


def check_program(text: str) -> Path:
    """The program's path, resolved; a missing file or one that is not ``.py`` is refused."""
    path = Path(text).expanduser()
    if not path.exists():
        raise ProgramError(f"--program {text}: no such file")
    if not path.is_file() or path.suffix != ".py":
        raise ProgramError(f"--program {text}: not a Python file (expected a .py file, e.g. advance.py)")
    return path.resolve()


def traceback_tail(log: Path, lines: int = 3) -> list[str]:
    """The last non-empty lines of ``log`` (a traceback's last frame and its exception)."""
    try:
        text = log.read_text(errors="replace")
    except OSError:
        return []
    kept = [line.rstrip() for line in text.splitlines() if line.strip()]
    return kept[-lines:]


PROGRAM_ENV_DROPPED = ("ROS_DOMAIN_ID", "ROS_STATIC_PEERS", "ROB1A_CLAIMED_DOMAIN", PARENT_FD_ENV)
"""Variables of the runner's environment a program does not get: it talks to the run through
its endpoint only."""


def program_environment(base: dict[str, str] | None = None) -> dict[str, str]:
    """The program's environment: the runner's without the run's ROS domain, with ROS
    discovery off and unbuffered output; the speed layers the runner has off are off in the
    program too (a bench switches them in the runner's process: speed_layers.DISABLED)."""
    env = {k: v for k, v in (os.environ if base is None else base).items() if k not in PROGRAM_ENV_DROPPED}
    env.update(PYTHONUNBUFFERED="1", ROS_AUTOMATIC_DISCOVERY_RANGE="OFF")
    if speed_layers.DISABLED:
        env["ROB1A_WITHOUT"] = ",".join(sorted(speed_layers.DISABLED))
    return env


class ProgramRun:
    """The program, its server and its process, for one run (see the module doc).

    ``bridge`` is the run's :class:`rob1a_vrep.node.ProgramBridge`, ``spin(timeout_s)``
    runs the executor once, ``keep_waiting()`` is false once the run must stop (Ctrl-C);
    ``log(text)`` adds a line to the run log (what the run says while it goes on)."""

    def __init__(self, program: Path, out_dir: Path, bridge: Any, spin: Callable[[float], None],
                 keep_waiting: Callable[[], bool], *, args: tuple[str, ...] = (),
                 log: Callable[[str], None] | None = None) -> None:
        from rob1a_vrep.objects import ObjectModel
        from rob1a_vrep.remote_api import RemoteApiHandler
        from rob1a_vrep.stall import StallWatch
        from rob1a_vrep.stream_transport import StreamServer
        from rob1a_vrep.transport import ServerGroup
        from rob1a_vrep.zmtp_transport import ZmtpServer

        self.program = program
        self.bridge = bridge
        self._spin = spin
        bridge.spin = spin
        bridge.keep_waiting = keep_waiting
        self.messages: list[str] = []
        self.model = ObjectModel(bridge)
        bridge.drawing_source = self.model.take_new_drawing_points   # drawn points: vrep/drawing
        self.handler = RemoteApiHandler(self.model, log=self.messages.append)
        self.server = ZmtpServer(self.handler, "tcp://127.0.0.1:0", log=self.messages.append)
        self.stream_server = StreamServer(self.handler, "rob1a://127.0.0.1:0", log=self.messages.append)
        self.servers = ServerGroup([self.server, self.stream_server])
        self.log_path = out_dir / PROGRAM_LOG
        self.exit_code: int | None = None
        self.started = time.monotonic()
        self._stop_at: float | None = None   # wall time at which a program past the time limit is stopped
        self._out_dir = out_dir
        self._args = args
        self._log: CappedLog | None = None
        self._run_log = log
        self._stall = StallWatch(bridge.stall_notice, bridge.stall_limit)
        self.proc: subprocess.Popen | None = None   # started with the first complete tick
        self._gone = False   # the program's process has exited

    def _start(self) -> subprocess.Popen:
        """Start the program, now that the run's first tick is there: its first request is
        answered at once (a legacy ``simxStart`` with a short timeout connects)."""
        read_fd, write_fd = os.pipe()
        try:
            over = ["--zmq-over-stream"] if speed_layers.enabled("zmq_over_stream") else []
            proc = start_child([sys.executable, "-m", "rob1a_vrep.launch", "--endpoint", self.stream_server.endpoint,
                                "--zmq-endpoint", self.server.endpoint, *over, str(self.program), *self._args],
                               env=program_environment(), cwd=str(self._out_dir), stdout=write_fd,
                               stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL, start_new_session=True)
        except BaseException:
            os.close(read_fd)
            raise
        finally:
            os.close(write_fd)
        self._log = CappedLog(read_fd, self.log_path)
        return proc

    @property
    def endpoint(self) -> str:
        """The run's ZMQ remote API endpoint (the official client's)."""
        return self.server.endpoint

    def turn(self) -> None:
        """One turn of the run loop: serve the program while the sim waits for it, else spin."""
        if self.bridge.holding is None:
            self._spin(0.01)
            return
        if self.proc is None:
            self.proc = self._start()
        if self._gone:
            # Nothing to wait for: the run's next check ends the run (check() reads the exit
            # code). A spin here waited up to 10 ms a turn for nothing, up to SPIN_BATCH turns
            # before that check: a program's run ended 150-280 ms after its last tick.
            return
        elif not self.servers.poll(POLL_MS):
            # Asked only when no request came (a timeout, a connection closed): a wait for the
            # child at every request was a system call in each of the program's round trips.
            self._gone = self.proc.poll() is not None

    def check(self) -> ControllerEnd | None:
        """The end of the run, once it came: the program exited or the time limit was reached."""
        if self.proc is None:
            return None
        code = self.proc.poll()
        if code is None and not self.bridge.time_limit_reached:
            return self._check_stall()
        if code is None:
            now = time.monotonic()
            if self._stop_at is None:
                self._stop_at = now + END_GRACE_S
            if now < self._stop_at:
                return None   # served meanwhile: its next sleep or step says the run is over
            self._stop()
            return ControllerEnd("time limit", f"the program was still running at the time limit, {self._time():g} s "
                              "sim (--max-time), and did not end by itself: stopped")
        if code is None:
            return None
        self.exit_code = code
        self._close_log()   # all it printed, before its traceback is read
        if self.bridge.time_limit_reached:
            # Its next sleep or step told it the run was over (exit code 0): stopped there.
            then = "" if code == 0 else f"; it ended with exit code {code}"
            return ControllerEnd("time limit", f"the program was stopped at the time limit, {self._time():g} s sim "
                              f"(--max-time){then}")
        if code == 0:
            return ControllerEnd("finished", f"the program ended at t = {self._time():.2f} s")
        tail = traceback_tail(self.log_path, 40)
        last = tail[-1].strip() if tail else "(no output)"
        frames = [line.strip() for line in tail if line.strip().startswith('File "')]
        # The student's own line, not the innermost frame of rob1a's modules.
        folder = f'File "{self.program.parent}{os.sep}'
        own = [f for f in frames if f.startswith(folder)]
        # named inside the program's folder (File "lite.py", line 10): the same for every copy of it
        short = [f.replace(folder, 'File "', 1) for f in own]
        where = f" ({(short or frames)[-1]})" if frames else ""
        return ControllerEnd("crashed", f"the program ended with exit code {code}: {last}{where}",
                          [f"program: {line.strip()}" for line in tail[-6:]])

    def _check_stall(self) -> ControllerEnd | None:
        """The program still runs before the time limit: has it held sim time still too long?"""
        bridge = self.bridge
        event = self._stall.observe(time.monotonic(), steps=bridge.steps, requests=self.servers.requests,
                                    sim_time=self._time(), waiting=bridge.holding is not None)
        if event is None:
            return None
        if event.kind != "limit":
            # Said at once, on stderr too: a run that stands still shows nothing else.
            bridge.get_logger().warning(event.text)
            if self._run_log is not None:
                self._run_log(event.text)
            return None
        self._stop()
        return ControllerEnd("stalled", event.text)

    def _stop(self) -> None:
        """Stop the program now (its whole process group) and close its log."""
        assert self.proc is not None
        stop_process(self.proc, group=True)
        self.exit_code = self.proc.returncode
        self._close_log()

    def _time(self) -> float:
        return float(self.bridge.sim_time)

    def close(self) -> None:
        """Stop the program if it still runs, close the server and the log."""
        if self.proc is not None:
            stop_process(self.proc, group=True)
            if self.exit_code is None:
                self.exit_code = self.proc.returncode
        elif not self.log_path.exists():
            self.log_path.write_text("(the program was not started: the run ended before its first tick)\n")
        self.servers.close()
        self._close_log()

    def _close_log(self) -> None:
        if self._log is not None:
            self._log.close()
            self._log = None

    def summary(self) -> dict[str, Any]:
        """What summary.json says about the program."""
        return {"path": str(self.program), "exit_code": self.exit_code, "log": PROGRAM_LOG,
                "steps": self.bridge.steps, "requests": self.servers.requests, "endpoint": self.endpoint,
                "stream_endpoint": self.stream_server.endpoint,
                "requests_by_transport": {"zmq": self.server.requests, "rob1a": self.stream_server.requests},
                "messages": self.messages[-20:]}


@dataclass(frozen=True)
class ScriptController:
    """What a program and a Lua script share as a run's controller: a file, run under the
    run description ``program`` (the sim and the program bridge) in one process, named in
    the summary by its file name; every ``-p`` goes to the run's nodes."""

    path: Path

    kind = "script"
    in_processes = False
    layout = None

    def split_params(self, overrides: Overrides) -> tuple[dict[str, dict[str, object]], dict[str, object]]:
        return {name: dict(values) for name, values in overrides.items()}, {}

    def plan(self, scene: Scene) -> ControllerPlan:
        return ControllerPlan(name=self.path.name, source=str(self.path), run_description="program",
                              folder_stem=self.path.name)

    def check_robot(self, plan: ControllerPlan, robot: RobotSpec) -> None:
        return None


@dataclass(frozen=True)
class ProgramController(ScriptController):
    """``--program PROGRAM.py``: a student's program (docs/programs.md) in its own process,
    served the V-REP APIs by the run's program bridge."""

    kind = "program"

    @classmethod
    def from_text(cls, text: str | Path) -> ProgramController:
        """The program named on a command line (checked: an existing ``.py`` file)."""
        return cls(check_program(str(text)))

    def runtime(self, plan: ControllerPlan, *, realtime: bool, rtf: float) -> ProgramRuntime:
        def make(bridge: Any, context: RunContext, spin: Callable[[float], None],
                 keep_waiting: Callable[[], bool]) -> ProgramRun:
            return ProgramRun(self.path, context.out_dir, bridge, spin, keep_waiting,
                              log=run_log(context, bridge))
        return ProgramRuntime(make)


def run_log(context: RunContext, bridge: Any) -> Callable[[str], None]:
    """A line for the run log, at the bridge's sim time (a program's notices, a Lua script's prints)."""
    from rob1a_bringup.run.monitor import LogLine

    return lambda text: context.monitor.log.append(LogLine(bridge.sim_time, text))


class ProgramRuntime:
    """A program (or a Lua child script) while its run goes: served between the executor's
    slices against the run's program bridge (the node with ``publish_result``), its end
    published as the run's result. ``make(bridge, context, spin, keep_waiting)`` builds the
    program's run object (:class:`ProgramRun`, :class:`~rob1a_bringup.controllers.lua.LuaRun`)."""

    def __init__(self, make: Callable[..., Any]) -> None:
        self.names: list[str] = []
        self.closed = True   # the program reaches the run through the bridge only, never over ROS
        self._make = make
        self._context: RunContext | None = None
        self.program: Any = None

    def start(self, context: RunContext) -> ControllerStart:
        self._context = context
        return ControllerStart(context.description)

    def attach(self, nodes: Sequence[Node], slices: SpinSlices) -> Turn:
        from rob1a_bringup.run.checks import RunCheckError
        from rob1a_vrep.node import ProgramBridge

        context = self._context
        assert context is not None
        bridges = [n for n in nodes if isinstance(n, ProgramBridge)]
        if not bridges:
            raise RunCheckError(f"run description {context.description.name!r} has no program bridge node "
                                "(rob1a_vrep.node:ProgramBridge): use --run program")
        bridge = bridges[0]
        bridge.wake = slices.wake   # a tick held for the program ends the slice at once

        def keep_waiting() -> bool:
            return not context.stop.requested and time.monotonic() - context.started < context.max_wall

        self.program = self._make(bridge, context, slices.spin, keep_waiting)
        return Turn(self.program.turn, SPIN_BATCH)

    def check(self) -> ControllerEnd | None:
        return None if self.program is None else self.program.check()

    def finish(self, end: ControllerEnd) -> None:
        """The program's end: lines to the run log, its result to the sim (which freezes the marks)."""
        from rob1a_bringup.run.monitor import LogLine

        assert self._context is not None and self.program is not None
        monitor = self._context.monitor
        for line in end.log_lines:
            monitor.log.append(LogLine(monitor.sim_time, line))
        self.program.bridge.publish_result(end.result, end.reason)

    def close(self) -> None:
        if self.program is not None:
            self.program.close()

    def summarize(self, summary: Summary, control_result: Mapping[str, object] | None) -> None:
        if self.program is not None:
            summary["program"] = self.program.summary()
