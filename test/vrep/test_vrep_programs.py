"""Students' programs, unchanged, run by the launcher in a subprocess against the server here."""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path
from typing import Callable, Mapping, Sequence

import pytest

from rob1a_vrep import ObjectModel, RemoteApiHandler, SimulationLink, ZmqServer
from rob1a_vrep.stream_transport import StreamServer
from rob1a_vrep.transport import ServerGroup
from rob1a_vrep.zmtp_transport import ZmtpServer

PROGRAMS = Path(__file__).resolve().parents[1] / "vrep_programs"


class TracedLink(SimulationLink):
    """A SimulationLink that keeps the ground-truth pose of every tick."""

    def __init__(self, *args: object, **kwargs: object) -> None:
        super().__init__(*args, **kwargs)  # type: ignore[arg-type]
        self.trace: list[tuple[float, float, float]] = []

    def step(self) -> None:
        super().step()
        self.trace.append(self.readings().pose)


def run_program(program: Path, *, robot: str = "p3dx", seed: int = 4, time_limit: float = 60.0,
                wall_timeout: float = 240.0, over_stream: bool = False, args: Sequence[str] = (),
                env: Mapping[str, str] | None = None,
                make_handler: Callable[[ObjectModel], RemoteApiHandler] = RemoteApiHandler,
                ) -> tuple[subprocess.CompletedProcess[str], TracedLink, ObjectModel]:
    """Serve a fresh run and launch ``program`` (with ``args``, in ``env``) against it;
    returns (process, link, model). ``over_stream``: served as ``rob1a run`` serves a
    program, a ``rob1a://`` and a ZMQ server on one handler (``make_handler(model)``), the
    official client's requests over ``rob1a://`` (``--zmq-over-stream``); the ZMQ server
    must then answer none."""
    link = TracedLink(robot, "basic", seed, time_limit=time_limit)
    model = ObjectModel(link)
    handler = make_handler(model)
    zmq_server = ZmtpServer(handler) if over_stream else ZmqServer(handler, "tcp://127.0.0.1:0")
    servers = [zmq_server, StreamServer(handler, "rob1a://127.0.0.1:0")] if over_stream else [zmq_server]
    group = ServerGroup(servers)
    endpoints = ["--endpoint", servers[-1].endpoint, "--zmq-endpoint", zmq_server.endpoint, "--zmq-over-stream"] \
        if over_stream else ["--endpoint", zmq_server.endpoint]
    try:
        proc = subprocess.Popen([sys.executable, "-m", "rob1a_vrep.launch", *endpoints, str(program), *args],
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                env=None if env is None else dict(env))
        deadline = time.monotonic() + wall_timeout
        while proc.poll() is None and time.monotonic() < deadline:
            group.poll(20)
        if proc.poll() is None:
            proc.kill()
        out, err = proc.communicate(timeout=30)
    finally:
        group.close()
    if over_stream:
        assert zmq_server.requests == 0
    return subprocess.CompletedProcess(proc.args, proc.returncode, out, err), link, model


def assert_followed_the_walls(link: TracedLink, time_limit: float = 60.0) -> None:
    """Ran the whole time, never touched a wall, went round the basic arena near its walls."""
    assert link.readings().time == pytest.approx(time_limit)
    assert link.simulation.readings.collisions == 0
    xs = [p[0] for p in link.trace]
    ys = [p[1] for p in link.trace]
    assert max(xs) > 2.0 and max(ys) > 2.0 and min(xs) < -2.0  # three walls of the 6 m arena


def test_legacy_program_follows_walls_in_sim_time() -> None:
    proc, link, _ = run_program(PROGRAMS / "legacy_wall_follow.py")
    assert proc.returncode == 0, proc.stderr
    assert_followed_the_walls(link)


def test_official_zmq_client_program_follows_walls() -> None:
    proc, link, _ = run_program(PROGRAMS / "zmq_wall_follow.py")
    assert proc.returncode == 0, proc.stderr
    assert "stopped at 60.0" in proc.stdout
    assert_followed_the_walls(link)


def test_handout_program_runs_in_sim_time_and_is_deterministic() -> None:
    runs = [run_program(PROGRAMS / "handout_timed_loop.py", robot="rob1a", seed=7, time_limit=100.0)
            for _ in range(2)]
    for proc, _, _ in runs:
        assert proc.returncode == 0, proc.stderr
    (first, link1, _), (second, link2, _) = runs
    assert first.stdout == second.stdout
    assert "elapsed 30.0" in first.stdout
    assert link1.readings().pose == link2.readings().pose
    assert link1.readings().time == pytest.approx(30.0, abs=0.11)
    xs = [p[0] for p in link1.trace]
    assert max(xs) > 2.0  # drove to the east wall before turning
    assert link1.simulation.readings.collisions == 0


def test_sim_time_rules_inside_a_program() -> None:
    proc, link, _ = run_program(PROGRAMS / "sim_time_rules.py", robot="rob1a", time_limit=100.0)
    assert proc.returncode == 0, proc.stderr
    assert "error: set_speed: left speed must be from -100 to 100 (%), got 120" in proc.stdout
    assert "error: unknown sonar 'top': the sonars are front, back, left, right" in proc.stdout
    assert "busy loop ended at 0.65" in proc.stdout


def test_a_crashing_program_exits_1_with_its_traceback(tmp_path: Path) -> None:
    program = tmp_path / "crash.py"
    program.write_text("import rob1a_v02\nrb = rob1a_v02.Rob1A()\nrb.set_speed(10, 10)\nraise RuntimeError('boom')\n")
    proc, _, _ = run_program(program, robot="rob1a", time_limit=5.0)
    assert proc.returncode == 1
    assert "Traceback" in proc.stderr and "RuntimeError: boom" in proc.stderr


def test_the_run_ending_ends_the_program_with_0(tmp_path: Path) -> None:
    program = tmp_path / "forever.py"
    program.write_text("import time\nwhile True:\n    time.sleep(0.05)\n")
    proc, link, _ = run_program(program, robot="rob1a", time_limit=2.0)
    assert proc.returncode == 0, proc.stderr
    assert link.readings().time == pytest.approx(2.0)


def test_report_003_style_task_list_program() -> None:
    proc, link, model = run_program(PROGRAMS / "legacy_task_list.py")
    assert proc.returncode == 0, proc.stderr
    done = [line.split()[0] for line in proc.stdout.splitlines()]
    assert done == ["task_turn", "task_move", "task_wall_follow", "task_stop"]
    assert model.stop_requested  # simxStopSimulation ended the run
    assert link.simulation.readings.collisions == 0
    xs = [p[0] for p in link.trace]
    ys = [p[1] for p in link.trace]
    assert max(ys) > 2.0 and min(xs) < -2.0 and min(ys) < -2.0  # north, west and south walls followed


def test_official_client_without_stepping_follows_the_programs_sleeps() -> None:
    proc, link, _ = run_program(PROGRAMS / "zmq_sleep_loop.py", time_limit=10.0)
    assert proc.returncode == 0, proc.stderr
    assert "slept 40 ticks, sim time 2.0" in proc.stdout
    assert link.readings().wheel_speeds == (2.0, 2.0)


def test_the_sim_clock_follows_the_official_clients_calls_that_move_time() -> None:
    """time.time() beside ZMQ calls: unchanged by reads, moved by sim.step, sim.wait and by
    the tick the server steps once its poll budget is spent (the clock asks the server only
    after calls that may have moved it)."""
    from rob1a_vrep.client import SERVER_POLL_BUDGET
    from rob1a_vrep.remote_api import POLL_BUDGET

    assert SERVER_POLL_BUDGET == POLL_BUDGET
    proc, link, _ = run_program(PROGRAMS / "zmq_clock_rules.py", time_limit=10.0)
    assert proc.returncode == 0, proc.stderr
    assert "clock follows the ZMQ calls, sim time 0.25" in proc.stdout
    assert link.readings().time == pytest.approx(0.25)


@pytest.mark.parametrize(("name", "time_limit"), [("zmq_wall_follow.py", 20.0), ("zmq_clock_rules.py", 10.0),
                                                  ("zmq_sleep_loop.py", 10.0)])
def test_the_official_client_over_rob1a_wire_runs_exactly_as_over_zmq(name: str, time_limit: float) -> None:
    """``rob1a run``'s layout (the official client's requests over rob1a://, the ZMQ server
    unused) and the plain ZMQ one: the same program and seed give the same run, tick by tick,
    the same output, and the sim-time rules (reads leave the clock alone, steps and the
    server's poll budget move it) hold over both."""
    runs = [run_program(PROGRAMS / name, time_limit=time_limit, over_stream=over) for over in (False, True)]
    (zmq_proc, zmq_link, _), (stream_proc, stream_link, _) = runs
    assert zmq_proc.returncode == 0 and stream_proc.returncode == 0, (zmq_proc.stderr, stream_proc.stderr)
    assert stream_proc.stdout == zmq_proc.stdout and stream_proc.stdout.strip()
    assert len(stream_link.trace) >= 5 and stream_link.trace == zmq_link.trace


def test_zmq_over_stream_needs_a_rob1a_endpoint(tmp_path: Path) -> None:
    program = tmp_path / "nothing.py"
    program.write_text("print('ran')\n")
    proc = subprocess.run([sys.executable, "-m", "rob1a_vrep.launch", "--endpoint", "tcp://127.0.0.1:23000",
                           "--zmq-over-stream", str(program)], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2 and not proc.stdout
    assert proc.stderr == "rob1a_vrep.launch: error: --zmq-over-stream needs a rob1a:// --endpoint\n"
