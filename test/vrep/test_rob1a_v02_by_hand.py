"""A handout program started by hand (``python advance.py``) next to a realtime ``rob1a-sim``:
it reads the sonars, moves the robot, on the wall clock, and ends cleanly."""

from __future__ import annotations

import json
import socket
import subprocess
import sys
from pathlib import Path

import pytest

from ros_helpers import running_sim

pytestmark = pytest.mark.ros

RTF = 4.0

# Only the handout's section 3 and time; prints what it saw as one JSON line.
ADVANCE = '''
import json
import time
import rob1a_v02 as rob1a

rb = rob1a.Rob1A()
seen = {"sleep": type(time.sleep).__name__, "endpoint": rb._session.client.endpoint}
seen["sonars"] = rb.get_multiple_sonars(["front", "back", "left", "right"])
seen["heading"] = rb.get_heading()
l0, r0 = rb.get_odometers()
loopIterationTime = 0.05
t0 = time.time()
loops = 0
while time.time() - t0 < 1.0:
    t1 = time.time()
    distFront = rb.get_sonar("front")
    rb.set_speed(50, 50)
    loops += 1
    deltaTime = loopIterationTime - (time.time() - t1)
    if deltaTime > 0:
        time.sleep(deltaTime)
rb.stop()
seen["wall_s"] = time.time() - t0
seen["loops"] = loops
l1, r1 = rb.get_odometers()
seen["moved"] = [l1 - l0, r1 - r0]
time.sleep(0.5)
l2, r2 = rb.get_odometers()
time.sleep(0.5)
l3, r3 = rb.get_odometers()
seen["after_stop"] = [l3 - l2, r3 - r2]
seen["sonars_after"] = rb.get_multiple_sonars(["front", "back", "left", "right"])
print(json.dumps(seen))
rb.set_speed(-40, 40)   # the last command: still sent at exit
'''


def _port_free(port: int) -> bool:
    with socket.socket() as s:
        return s.connect_ex(("127.0.0.1", port)) != 0


@pytest.fixture
def sim(tmp_path):
    """``rob1a-sim`` in realtime mode x4 on lite1, started as a learner would (own process)."""
    with running_sim(tmp_path / "sim.log", "mode:=realtime", f"real_time_factor:={RTF}", "seed:=3", "scene:=lite1",
                     ready="mode realtime") as sim:
        yield sim


def test_a_handout_program_started_by_hand_reads_sonars_and_moves_the_robot(sim, tmp_path):
    if not _port_free(23000):
        pytest.skip("a remote API server already listens on 127.0.0.1:23000: rob1a_v02 would use it")
    program = tmp_path / "advance.py"
    program.write_text(ADVANCE)
    proc = subprocess.run([sys.executable, str(program)], capture_output=True, text=True, timeout=90,
                          cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr   # never an abort at exit
    assert proc.stderr == ""
    seen = json.loads(proc.stdout.strip().splitlines()[-1])
    assert seen["sleep"] == "builtin_function_or_method"          # the real clock
    assert not seen["endpoint"].endswith(":23000")                # its own bridge to rob1a-sim
    # lite1's start is a dead end behind, walls left and right within the sonars' 1.5 m
    assert all(0.1 < d < 1.5 for d in seen["sonars"][1:]), seen["sonars"]
    assert 0 <= seen["heading"] < 360
    # Wall seconds, not sim seconds. Loose where a slow or loaded machine lengthens a loop
    # turn (its reads and sends), tight where the sim clock would show: its sleeps would
    # pass at the sim's pace and give far more turns.
    assert 1.0 <= seen["wall_s"] < 2.0
    assert 5 <= seen["loops"] <= 21                                # a 50 ms loop on the wall clock
    # 1 s wall = 4 s sim at 50 %: both wheels forward by hundreds of ticks, then standing still
    assert seen["moved"][0] > 200 and seen["moved"][1] > 200 and abs(seen["moved"][0] - seen["moved"][1]) < 40
    assert seen["after_stop"] == [0, 0]
    back = seen["sonars_after"][1]                                  # it went away from the wall behind
    assert back == 0 or back > seen["sonars"][1] + 0.3


def test_without_a_sim_the_program_says_what_to_start(tmp_path):
    program = tmp_path / "advance.py"
    program.write_text("import rob1a_v02 as rob1a\nrb = rob1a.Rob1A()\n")
    if not _port_free(23000):
        pytest.skip("a remote API server already listens on 127.0.0.1:23000")
    code = ("import rob1a_v02\nrob1a_v02._FIRST_TICK_S = 2.0\nimport runpy\n"
            f"runpy.run_path({str(program)!r}, run_name='__main__')\n")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60, cwd=tmp_path)
    assert proc.returncode == 1
    last = proc.stderr.strip().splitlines()[-1]
    assert last.startswith("rob1a_vrep.handout.Rob1AError: no rob1a-sim heard on ROS domain ")
    assert "start rob1a-sim first" in last
    assert Path(program).is_file()
