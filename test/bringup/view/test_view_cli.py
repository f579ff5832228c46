"""``rob1a view`` refuses bad input in one line, exit code 2, no traceback."""

from __future__ import annotations

import socket

import pytest
from ros_helpers import CliResult, run_cli



def run_view(*args: str) -> CliResult:
    return run_cli("view", *args, timeout=60)


def test_a_missing_bag_is_one_line_and_exit_2(tmp_path):
    r = run_view(str(tmp_path / "nothing"))
    assert r.code == 2
    assert r.stderr.strip().splitlines() == [f"rob1a view: error: {tmp_path / 'nothing'}: no such bag "
                                             "(folder or .mcap file)"]


def test_a_folder_that_is_no_bag_is_one_line_and_exit_2(tmp_path):
    r = run_view(str(tmp_path))
    assert r.code == 2 and "Traceback" not in r.stderr
    assert r.stderr.count("\n") == 1 and "not a bag" in r.stderr


@pytest.mark.ros
def test_a_port_in_use_is_one_line_and_exit_2():
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen(1)
        port = taken.getsockname()[1]
        r = run_view("--port", str(port))
    assert r.code == 2
    assert r.stderr.strip().splitlines() == [f"rob1a view: error: cannot serve on 127.0.0.1:{port}: "
                                             "Address already in use"]


def test_a_port_out_of_range_is_one_line_and_exit_2(tmp_path):
    r = run_view("--port", "70000")
    assert r.code == 2 and r.stderr.strip() == "rob1a view: error: --port must be in 0..65535, got 70000"


@pytest.mark.ros
def test_rob1a_run_view_on_a_port_in_use_is_one_line_and_exit_2(tmp_path):
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen(1)
        port = taken.getsockname()[1]
        r = run_cli("run", "--scene", "basic", "--scenario", "square", "--view", "--view-port", str(port), "--quiet",
                    "-o", tmp_path / "run")
    assert r.code == 2
    assert r.stderr.strip().splitlines() == [f"rob1a run: error: cannot serve on 127.0.0.1:{port}: "
                                             "Address already in use"]
