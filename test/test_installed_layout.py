"""The installed (non-editable) layout: the package built as a wheel and installed into a
folder works from any working directory, its shipped config found as package data."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def installed(tmp_path_factory) -> Path:
    target = tmp_path_factory.mktemp("site")
    subprocess.run([sys.executable, "-m", "pip", "install", "-q", "--no-deps",
                    "--target", str(target), str(REPO)], check=True, timeout=600,
                   capture_output=True, text=True)
    return target


def run_installed(installed: Path, cwd: Path, *args: str, timeout: float = 300) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONPATH=str(installed))
    env.pop("ROB1A_CONFIG", None)
    return subprocess.run([sys.executable, *args], cwd=cwd, env=env, capture_output=True, text=True,
                          timeout=timeout, stdin=subprocess.DEVNULL)


def test_the_installed_copy_carries_its_config(installed, tmp_path):
    result = run_installed(installed, tmp_path, "-c", "import rob1a_config, rob1a_interfaces.config as c; "
                           "print(rob1a_config.__file__); print(c.known_names('scenes'))")
    assert result.returncode == 0, result.stderr
    where, names = result.stdout.splitlines()
    assert where.startswith(str(installed))
    assert {"basic", "qualify2", "lite1", "advanced3"} <= set(eval(names))


def test_the_main_job_runs_from_another_folder(installed, tmp_path):
    result = run_installed(installed, tmp_path, "-m", "rob1a_bringup.cli", "run", "--scene", "qualify2",
                           "--scenario", "qualify2", "--seed", "1", "--quiet", "-o", "out")
    assert result.returncode == 0, result.stderr[-2000:]
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["result"] == "succeeded" and summary["score"] == 2.0
    assert (tmp_path / "out" / "plot.png").stat().st_size > 10_000


def test_a_users_own_config_folder_wins(installed, tmp_path):
    (tmp_path / "config" / "scenes").mkdir(parents=True)
    (tmp_path / "config" / "scenes" / "mine.yaml").write_text(
        "name: mine\nwalls: [{points: [[-1, -1], [3, -1], [3, 1], [-1, 1]], closed: true}]\n"
        "start: {x: 0, y: 0, heading: 90}\n")
    result = run_installed(installed, tmp_path, "-c", "from rob1a_sim import load_scene; "
                           "print(load_scene('mine').file)")
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == str(tmp_path / "config" / "scenes" / "mine.yaml")


def test_the_installed_copy_ships_the_public_package_and_its_pytest_plugin(installed, tmp_path):
    result = run_installed(installed, tmp_path, "-c", "import rob1a, rob1a.testing, rob1a.pytest_plugin; "
                           "print(rob1a.__file__); print(rob1a.run.__module__)")
    assert result.returncode == 0, result.stderr
    where, module = result.stdout.splitlines()
    assert where.startswith(str(installed)) and module == "rob1a_bringup.api"
    entry_points = next(installed.glob("rob1a-*.dist-info")) / "entry_points.txt"
    assert "[pytest11]\nrob1a = rob1a.pytest_plugin" in entry_points.read_text()


def test_the_installed_copy_ships_the_foxglove_layouts(installed, tmp_path):
    result = run_installed(installed, tmp_path, "-m", "rob1a_bringup.cli", "foxglove", "--layout", "fox.json",
                           "--robot", "p3dx")
    assert result.returncode == 0, result.stderr[-2000:]
    layout = json.loads((tmp_path / "fox.json").read_text())
    assert "/sonar/s15.range" in json.dumps(layout["configById"])
