"""The README's install (``pip install -e .``, no extra) is enough for a program written for
CoppeliaSim's official ZMQ client: the client is a runtime dependency of rob1a."""

from __future__ import annotations

import importlib.metadata as metadata
import os
import socket
import subprocess
import sys
import textwrap
from pathlib import Path

from packaging.requirements import Requirement
from packaging.utils import canonicalize_name

SRC = Path(__file__).resolve().parents[2] / "src"

ZMQ_PROGRAM = '''
from coppeliasim_zmqremoteapi_client import RemoteAPIClient

sim = RemoteAPIClient().require("sim")          # the default address: the launcher redirects it
robot = sim.getObject("/PioneerP3DX")
left, right = sim.getObject("/PioneerP3DX/leftMotor"), sim.getObject("/PioneerP3DX/rightMotor")
start = sim.getObjectPosition(robot, sim.handle_world)
sim.setStepping(True)
for _ in range(20):
    sim.setJointTargetVelocity(left, 4.0)
    sim.setJointTargetVelocity(right, 4.0)
    sim.step()
end = sim.getObjectPosition(robot, sim.handle_world)
print("moved", ((end[0] - start[0]) ** 2 + (end[1] - start[1]) ** 2) ** 0.5, "at", sim.getSimulationTime())
'''


def runtime_closure(name: str = "rob1a") -> dict[str, metadata.Distribution]:
    """The installed distributions ``name`` needs without any extra, transitively."""
    found: dict[str, metadata.Distribution] = {}
    todo = [name]
    while todo:
        key = canonicalize_name(todo.pop())
        if key in found:
            continue
        dist = metadata.distribution(key)
        found[key] = dist
        for text in dist.requires or []:
            req = Requirement(text)
            if req.marker is None or req.marker.evaluate({"extra": ""}):
                todo.append(req.name)
    return found


def test_the_official_client_is_a_runtime_requirement():
    runtime = [Requirement(text) for text in metadata.requires("rob1a") or []]
    unconditional = {canonicalize_name(r.name): str(r.specifier) for r in runtime if r.marker is None}
    assert unconditional.get("coppeliasim-zmqremoteapi-client") == "==2.0.4"


def _only_runtime_packages(folder: Path) -> Path:
    """A folder holding links to the top-level modules of rob1a's runtime closure, nothing else."""
    folder.mkdir()
    for key, dist in runtime_closure().items():
        if key == "rob1a":
            continue   # the editable install: its source folder goes on the path instead
        tops = {Path(str(f)).parts[0] for f in dist.files or []}
        for top in tops:
            source = Path(str(dist.locate_file(top)))
            if top.endswith((".dist-info", ".data")) or top == ".." or not source.exists():
                continue
            if not (folder / top).exists():
                (folder / top).symlink_to(source)
    return folder


def test_a_zmq_program_runs_with_only_the_runtime_dependencies(tmp_path):
    site = _only_runtime_packages(tmp_path / "site")
    assert (site / "coppeliasim_zmqremoteapi_client").exists()
    (tmp_path / "lab.py").write_text(textwrap.dedent(ZMQ_PROGRAM).lstrip())
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    # -S: no site-packages, no .pth files; only the runtime closure and rob1a's own source.
    env = {k: v for k, v in os.environ.items() if not k.startswith(("PYTHON", "ROB1A_VREP"))}
    env["PYTHONPATH"] = os.pathsep.join([str(site), str(SRC)])
    python = [sys.executable, "-S"]
    server = subprocess.Popen([*python, "-m", "rob1a_vrep.serve", "--scene", "p3dx_arena", "--port", str(port),
                               "--legacy-ports"], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                              env=env, cwd=tmp_path, stdin=subprocess.DEVNULL)
    try:
        assert server.stdout is not None
        first = server.stdout.readline()   # blocks until the server listens (or ends)
        assert first.startswith("serving"), first + server.stdout.read()
        result = subprocess.run([*python, "-m", "rob1a_vrep.launch", "--endpoint", f"tcp://127.0.0.1:{port}",
                                 "lab.py"], capture_output=True, text=True, env=env, cwd=tmp_path, timeout=120,
                                stdin=subprocess.DEVNULL)
    finally:
        server.terminate()
        server.wait(30)
    assert result.returncode == 0, result.stderr
    words = result.stdout.split()
    assert words[0] == "moved" and float(words[1]) > 0.3 and float(words[3]) == 1.0   # 20 ticks of 50 ms


def test_the_closure_leaves_out_what_only_an_extra_needs():
    # the check above can fail: pytest (the test extra) is not in the runtime closure
    assert "pytest" not in runtime_closure() and "coppeliasim-zmqremoteapi-client" in runtime_closure()
