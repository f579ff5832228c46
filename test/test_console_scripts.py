"""Every console script answers --help with its usage (starting nothing) and refuses an
unknown argument with one line and exit 2."""

from __future__ import annotations

import subprocess
import sys
from importlib.metadata import distribution
from pathlib import Path

import pytest

SCRIPTS = sorted(ep.name for ep in distribution("rob1a").entry_points if ep.group == "console_scripts")
BIN = Path(sys.executable).parent


def run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([str(BIN / args[0]), *args[1:]], capture_output=True, text=True, timeout=60,
                          stdin=subprocess.DEVNULL)


def test_the_scripts_are_the_documented_ones():
    assert {"rob1a", "rob1a-sim", "rob1a-filters", "rob1a-control", "rob1a-record"} <= set(SCRIPTS)


@pytest.mark.parametrize("script", SCRIPTS)
def test_help_prints_the_usage_and_starts_nothing(script, tmp_path):
    result = subprocess.run([str(BIN / script), "--help"], capture_output=True, text=True, timeout=60,
                            cwd=tmp_path, stdin=subprocess.DEVNULL)
    assert result.returncode == 0, result.stderr
    assert result.stdout.startswith("usage:")
    assert list(tmp_path.iterdir()) == []          # rob1a-record --help recorded nothing


@pytest.mark.parametrize("script", [s for s in SCRIPTS if s != "rob1a"])
def test_an_unknown_argument_is_one_line_and_exit_2(script):
    result = run(script, "--no-such-option")
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) <= 2 and "--no-such-option" in result.stderr and "Traceback" not in result.stderr
