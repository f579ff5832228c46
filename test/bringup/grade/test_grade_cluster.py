"""rob1a grade on Dask: a running cluster (``dask scheduler`` + ``dask worker`` processes
started here) gives the local batch's tables cell for cell; a worker killed mid-run costs a
retry, never a missing or doubled row; a cluster that cannot run the batch is one line and
exit 2 before any run; warm workers leak nothing from one run to the next."""

from __future__ import annotations

import csv
import json
import os
import queue
import shutil
import signal
import socket
import subprocess
import sys
import textwrap
import threading
import time
from pathlib import Path

import pytest

from ros_helpers import run_cli
from rob1a_bringup.cli import main as rob1a

pytestmark = [pytest.mark.ros, pytest.mark.xdist_group("dask-cluster")]

ROOT = Path(__file__).resolve().parents[3]
BIN = Path(sys.executable).parent
DEADLINE_S = 180.0

# A student's program that drives on for a few sim seconds, then ends (finished).
DRIVES = '''
import time
import rob1a_v02 as rob1a

rb = rob1a.Rob1A()
rb.set_speed(60, 60)
time.sleep({seconds})
rb.stop()
'''
CRASHES = '''
import rob1a_v02 as rob1a

rb = rob1a.Rob1A()
raise SystemExit("my program is not finished yet")
'''
# Computes (so the sim does not step) until the test says go: the run is surely running then.
WAITS = '''
import os
import time
import rob1a_v02 as rob1a

rb = rob1a.Rob1A()
while not os.path.exists({flag!r}):
    pass
rb.set_speed(60, 60)
time.sleep(2.0)
rb.stop()
'''


def _submissions(root: Path, programs: dict[str, str]) -> Path:
    for student, text in programs.items():
        (root / student).mkdir(parents=True)
        (root / student / "lite.py").write_text(textwrap.dedent(text).lstrip())
    return root


class DaskCluster:
    """A ``dask scheduler`` and ``dask worker`` processes (one thread, no nanny: a killed
    worker stays dead), all started here and stopped by their own pids."""

    def __init__(self, folder: Path, workers: int, env: dict[str, str] | None = None) -> None:
        self.file = folder / "scheduler.json"
        self.procs: list[subprocess.Popen] = []
        self.workers: list[subprocess.Popen] = []
        self.start([str(BIN / "dask"), "scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
                     "--scheduler-file", str(self.file)], folder / "scheduler.log")
        _wait_for(lambda: self.file.is_file() and "address" in self.file.read_text(), "the scheduler file")
        self.address = json.loads(self.file.read_text())["address"]
        for i in range(workers):
            self.add_worker(folder / f"worker{i}.log", env)

    def start(self, argv: list[str], log: Path, env: dict[str, str] | None = None) -> subprocess.Popen:
        proc = subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=open(log, "wb"), stdin=subprocess.DEVNULL,
                                env=env, cwd=log.parent)
        self.procs.append(proc)
        return proc

    def add_worker(self, log: Path, env: dict[str, str] | None = None) -> subprocess.Popen:
        proc = self.start([str(BIN / "dask"), "worker", self.address, "--nthreads", "1", "--no-nanny",
                            "--no-dashboard", "--name", log.stem], log, env)
        self.workers.append(proc)
        return proc

    def wait_for_workers(self, n: int) -> None:
        from distributed import Client

        with Client(self.address, timeout=30, set_as_default=False) as client:
            client.wait_for_workers(n, timeout=DEADLINE_S)

    def close(self) -> None:
        for proc in reversed(self.procs):
            if proc.poll() is None:
                proc.send_signal(signal.SIGTERM)
        for proc in self.procs:
            try:
                proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()


def _wait_for(condition, what: str, deadline: float = DEADLINE_S) -> None:
    end = time.monotonic() + deadline
    while not condition():
        if time.monotonic() > end:
            raise AssertionError(f"no {what} within {deadline:g} s")
        time.sleep(0.05)


@pytest.fixture
def cluster(tmp_path):
    (tmp_path / "cluster").mkdir()
    made = DaskCluster(tmp_path / "cluster", workers=2)
    try:
        made.wait_for_workers(2)
        yield made
    finally:
        made.close()


def _tables(out: Path) -> dict[str, str]:
    return {name: (out / name).read_text() for name in ("marks.csv", "marks.md", "students.csv", "students.md")}


def test_a_running_cluster_gives_the_local_batchs_tables_cell_for_cell(tmp_path, cluster):
    subs = _submissions(tmp_path / "subs", {"ann": DRIVES.format(seconds=3.0), "ben": CRASHES,
                                            "cat": DRIVES.format(seconds=6.0)})
    args = ["grade", "--challenge", "lite", "--programs", str(subs), "--generate", "11,12", "--max-time", "10"]
    local = run_cli(*args, "--jobs", "2", "-o", tmp_path / "local", timeout=DEADLINE_S)
    assert local.code == 0, local.stderr
    remote = run_cli(*args, "--scheduler", cluster.address, "-o", tmp_path / "remote", timeout=DEADLINE_S)
    assert remote.code == 0, remote.stderr
    assert _tables(tmp_path / "remote") == _tables(tmp_path / "local")
    runs = list(csv.DictReader(open(tmp_path / "remote" / "marks.csv")))
    assert [(r["student"], r["track"], r["result"]) for r in runs] == [
        ("ann", "lite_seed11", "finished"), ("ann", "lite_seed12", "finished"),
        ("ben", "lite_seed11", "crashed"), ("ben", "lite_seed12", "crashed"),
        ("cat", "lite_seed11", "finished"), ("cat", "lite_seed12", "finished")]
    assert "my program is not finished yet" in runs[2]["reason"]
    # what differs between the two batches is in where.csv, not in the tables
    local_where = list(csv.DictReader(open(tmp_path / "local" / "where.csv")))
    remote_where = list(csv.DictReader(open(tmp_path / "remote" / "where.csv")))
    assert [w["run_folder"] for w in local_where] != [w["run_folder"] for w in remote_where]
    assert all(float(w["wall_time_s"]) > 0 for w in local_where + remote_where)


def test_a_worker_killed_mid_run_costs_a_retry_and_every_row_is_there_once(tmp_path, cluster):
    from distributed import Client

    from rob1a_bringup.grade.worker import STARTED_TOPIC

    flag = tmp_path / "go"
    subs = _submissions(tmp_path / "subs", {"ann": WAITS.format(flag=str(flag)), "ben": WAITS.format(flag=str(flag))})
    started: queue.Queue[dict] = queue.Queue()
    ours = {proc.pid for proc in cluster.workers}
    with Client(cluster.address, timeout=30, set_as_default=False) as watcher:
        watcher.subscribe_topic(STARTED_TOPIC, lambda event: started.put(event[1]))
        proc = subprocess.Popen([str(BIN / "rob1a"), "grade", "--challenge", "lite", "--programs", str(subs),
                                 "--generate", "21,22", "--max-time", "10", "--scheduler", cluster.address,
                                 "-o", str(tmp_path / "g")], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                text=True)
        try:
            first = started.get(timeout=DEADLINE_S)   # a run is running (its program waits for the flag)
            assert first["pid"] in ours
            os.kill(first["pid"], signal.SIGKILL)
            flag.touch()
            out, err = proc.communicate(timeout=DEADLINE_S)
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.communicate()
        events = []
        while not started.empty():
            events.append(started.get())
    assert proc.returncode == 0, err
    runs = list(csv.DictReader(open(tmp_path / "g" / "marks.csv")))
    assert sorted((r["student"], r["track"]) for r in runs) == [
        ("ann", "lite_seed21"), ("ann", "lite_seed22"), ("ben", "lite_seed21"), ("ben", "lite_seed22")]
    assert all(r["result"] == "finished" for r in runs), runs
    # the killed run was made again, on the worker that lived
    again = [e for e in events if e["index"] == first["index"]]
    assert again and all(e["pid"] != first["pid"] for e in again)
    assert "4 runs in" in out


def test_a_scheduler_that_cannot_be_reached_is_one_line_and_exit_2(tmp_path):
    with socket.socket() as free:
        free.bind(("127.0.0.1", 0))
        port = free.getsockname()[1]
    proc = run_cli("grade", "--challenge", "lite", "--generate", "1", "--scheduler", f"tcp://127.0.0.1:{port}",
                   "-o", tmp_path / "g", timeout=DEADLINE_S)
    assert proc.code == 2
    lines = [line for line in proc.stderr.splitlines() if line.startswith("rob1a grade:")]
    assert len(lines) == 1 and lines[0].startswith(f"rob1a grade: error: --scheduler tcp://127.0.0.1:{port}: "
                                                   "cannot reach a Dask scheduler there")
    assert "Traceback" not in proc.stderr
    assert not (tmp_path / "g" / "runs").exists()


def _refused_by_one_worker(tmp_path: Path, start_worker) -> str:
    """``rob1a grade`` against a scheduler whose one worker ``start_worker(cluster)`` starts:
    exit 2 with one line and no run made; that line."""
    (tmp_path / "cluster").mkdir()
    made = DaskCluster(tmp_path / "cluster", workers=0)
    try:
        start_worker(made)
        made.wait_for_workers(1)
        proc = run_cli("grade", "--challenge", "lite", "--generate", "1", "--scheduler", made.address,
                       "-o", tmp_path / "g", timeout=DEADLINE_S)
    finally:
        made.close()
    assert proc.code == 2
    lines = [line for line in proc.stderr.splitlines() if line.startswith("rob1a grade:")]
    assert len(lines) == 1, proc.stderr
    assert not (tmp_path / "g" / "runs").exists()
    return lines[0]


def test_a_worker_with_another_rob1a_is_one_line_and_exit_2_before_any_run(tmp_path):
    # A real other rob1a: a copy of this checkout's sources with one change, first on the
    # worker's PYTHONPATH (as a worker machine with another checkout installed would have).
    other = tmp_path / "other" / "src"
    shutil.copytree(ROOT / "src", other, ignore=shutil.ignore_patterns("__pycache__", "*.egg-info"))
    with open(other / "rob1a_sim" / "__init__.py", "a") as handle:
        handle.write("\n# another version of the simulator\n")
    line = _refused_by_one_worker(tmp_path, lambda made: made.add_worker(
        tmp_path / "cluster" / "other.log", env=dict(os.environ, PYTHONPATH=str(other))))
    assert "runs rob1a 0.1.0 " in line and f"from {other}" in line
    assert "install the same rob1a on every worker" in line


def test_a_worker_without_rob1a_is_one_line_and_exit_2_before_any_run(tmp_path):
    # A real worker without rob1a: this venv's Python without its site initialisation (-S),
    # so the .pth file that puts rob1a on the path is not read; Dask and its own dependencies
    # come from the site-packages folder on PYTHONPATH (a machine with Dask but no rob1a).
    import distributed

    site_packages = Path(distributed.__file__).parents[1]
    line = _refused_by_one_worker(tmp_path, lambda made: made.start(
        [sys.executable, "-S", "-m", "distributed.cli.dask_worker", made.address, "--nthreads", "1", "--no-nanny",
         "--no-dashboard"], tmp_path / "cluster" / "bare.log", env=dict(os.environ, PYTHONPATH=str(site_packages))))
    assert "cannot run rob1a (ModuleNotFoundError" in line and "No module named 'rob1a_bringup'" in line
    assert line.endswith("install rob1a there (this grader runs " + _identity() + ")")
    assert not (tmp_path / "g" / "runs").exists()


def _identity() -> str:
    from rob1a_bringup.grade.identity import rob1a_identity

    return rob1a_identity()


def test_a_submission_over_the_size_cap_is_refused_before_any_run(tmp_path, capsys):
    from rob1a_bringup.grade.travel import SUBMISSION_CAP

    subs = _submissions(tmp_path / "subs", {"ann": DRIVES.format(seconds=1.0), "ben": DRIVES.format(seconds=1.0)})
    (subs / "ben" / "data.bin").write_bytes(b"\0" * (SUBMISSION_CAP + 1))
    code = rob1a(["grade", "--challenge", "lite", "--programs", str(subs), "--generate", "1", "-o",
                  str(tmp_path / "g")])
    err = capsys.readouterr().err.strip()
    assert code == 2 and len(err.splitlines()) == 1 and "Traceback" not in err
    assert err == (f"rob1a grade: error: submission {subs / 'ben'}: it holds 8.4 MB of files, more than the 8.4 MB "
                   "a submission may hold (each run sends it to a worker): remove what the program does not need")
    assert not (tmp_path / "g").exists()


def test_a_warm_worker_makes_run_after_run_without_leaking(tmp_path):
    """Three runs in one thread that is not the main one (a Dask worker's): the process's
    threads, open files (DDS sockets) and rclpy's default logger level are the same after
    the third as after the second."""
    import rclpy.logging

    from rob1a_bringup.grade.identity import rob1a_identity
    from rob1a_bringup.grade.travel import RunJob
    from rob1a_bringup.grade.worker import run_job

    level = rclpy.logging.get_logger_level("")
    seen: list[tuple[int, int, dict]] = []

    def runs() -> None:
        for seed in (31, 32, 33):
            job = RunJob(index=seed, student="", track=f"lite_seed{seed}", seed=seed, challenge="lite",
                         generated=True, scene_name=f"lite_seed{seed}.yaml", scene_text="", kind="scenario",
                         scenario="lite", entry="", files=b"", run="lab", max_time=3.0, timeout=120.0, plots=False,
                         keep_runs=False, markers=False, batch=f"leak-{os.getpid()}", identity=rob1a_identity())
            result = run_job(job)
            assert result.summary is not None, result.problem
            seen.append((threading.active_count(), len(os.listdir("/proc/self/fd")), result.summary))

    thread = threading.Thread(target=runs)
    thread.start()
    thread.join()
    assert len(seen) == 3
    (_, _, s1), (threads2, fds2, s2), (threads3, fds3, s3) = seen
    assert threads3 <= threads2 and fds3 <= fds2
    assert rclpy.logging.get_logger_level("") == level
    assert [s["sim_time_s"] for s in (s1, s2, s3)] == [pytest.approx(3.0, abs=0.2)] * 3
