"""Students' programs, unchanged, run by the launcher in a subprocess against the server here."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from rob1a_vrep import ObjectModel, RemoteApiHandler, SimulationLink, ZmqServer

PROGRAMS = Path(__file__).parent / "vrep_programs"


class TracedLink(SimulationLink):
    """A SimulationLink that keeps the ground-truth pose of every tick."""

    def __init__(self, *args: object, **kwargs: object) -> None:
        super().__init__(*args, **kwargs)  # type: ignore[arg-type]
        self.trace: list[tuple[float, float, float]] = []

    def step(self) -> None:
        super().step()
        self.trace.append(self.readings().pose)


def run_program(program: Path, *, robot: str = "p3dx", seed: int = 4, time_limit: float = 60.0,
                wall_timeout: float = 240.0) -> tuple[subprocess.CompletedProcess[str], TracedLink, ObjectModel]:
    """Serve a fresh run and launch ``program`` against it; returns (process, link, model)."""
    link = TracedLink(robot, "basic", seed, time_limit=time_limit)
    model = ObjectModel(link)
    server = ZmqServer(RemoteApiHandler(model), "tcp://127.0.0.1:0")
    try:
        proc = subprocess.Popen(
            [sys.executable, "-m", "rob1a_vrep.launch", "--endpoint", server.endpoint, str(program)],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        server.serve(until=lambda: proc.poll() is not None, timeout_s=wall_timeout, poll_ms=20)
        if proc.poll() is None:
            proc.kill()
        out, err = proc.communicate(timeout=30)
    finally:
        server.close()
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
