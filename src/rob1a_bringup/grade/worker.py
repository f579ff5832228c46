"""One run of a batch, on a warm worker: :func:`run_job` makes the run a :class:`RunJob` describes.

A worker process (a Dask worker, one thread) imports rob1a once (:func:`worker_ready`, run
on every worker before the batch starts) and then makes many runs, each through the same
pipeline as ``rob1a run`` (:mod:`rob1a_bringup.run.pipeline`), in this process: a fresh
rclpy context on its own claimed ROS domain per run, with rclpy's signal handlers off (the
run is on a worker thread, never the main one). A student's program (and a ``--node-cmd``)
still runs in its own process group, started and stopped by its controller as in ``rob1a
run``; a student's rclpy node runs here, and its modules are forgotten after the run.

Each run works in a private folder on the worker, ``<tmp>/rob1a-grade-<uid>/<batch>/
[<student>/]<track>-seed<N>/``: ``track/`` (the scene, made again from its seed or written
from its text), ``submission/`` (a private copy, unpacked from the job's bytes) and
``run/`` (the run folder: bag, run.log, summary.json, trajectory.csv; plot.png with
``plots``: a plot costs about 0.35 s of CPU, a sixth to a third of a lite run's own). The
small files travel back; the bag and plot come back with ``keep_runs``, else they stay
there (the ``where`` of the result).

A run that does not end within the job's ``timeout`` is stopped by the run itself and marked
``hung``; should the worker thread itself never come back (a node stuck in its own code), a
watchdog ends the worker process after :data:`WATCHDOG_GRACE_S` more seconds, and Dask runs
the job again elsewhere (its allowed failures, then the row says the worker died).
"""

from __future__ import annotations

import gc
import os
import shutil
import socket
import sys
import tempfile
import threading
import time
from pathlib import Path

import yaml

from rob1a_bringup.grade.identity import rob1a_identity, rob1a_where
from rob1a_bringup.grade.jobs import track_data
from rob1a_bringup.grade.travel import JobResult, RunJob, pack_folder, unpack_folder
from rob1a_interfaces.errors import Rob1aError

__all__ = ["STARTED_TOPIC", "WATCHDOG_GRACE_S", "WorkerMismatch", "run_job", "worker_folder", "worker_ready"]

STARTED_TOPIC = "rob1a-grade-started"
"""The Dask event topic a worker logs each run's start on (the grader's progress reads it)."""
WATCHDOG_GRACE_S = 60.0
"""Wall seconds past a job's timeout before a worker whose run never came back ends itself."""
_BACK = ("bag", "plot.png")   # what stays on the worker unless keep_runs


class WorkerMismatch(Rob1aError):
    """A worker that runs another rob1a than the grader's (a worker that joined late)."""


def worker_ready() -> dict[str, str]:
    """Import what the runs need (once per worker process) and say which rob1a this is,
    where from, on which host and process."""
    import rclpy  # noqa: F401 - imported once here, not in the first run
    import rob1a_bringup.run.pipeline  # noqa: F401
    import rob1a_recording  # noqa: F401

    return {"identity": rob1a_identity(), "where": rob1a_where(), "host": socket.gethostname(),
            "pid": str(os.getpid()), "python": sys.executable}


def worker_folder(batch: str) -> Path:
    """The folder on this worker holding ``batch``'s runs."""
    return Path(tempfile.gettempdir()) / f"rob1a-grade-{os.getuid()}" / batch


def run_job(job: RunJob) -> JobResult:
    """Make ``job``'s run here and return what it gave (a run that could not start is a
    result with its ``problem``, not an exception)."""
    if job.identity != rob1a_identity():
        raise WorkerMismatch(f"worker {socket.gethostname()} runs {rob1a_identity()} from {rob1a_where()}, the "
                             f"grader {job.identity}: install the same rob1a on every worker")
    worker = _announce(job)
    home = worker_folder(job.batch) / job.student / job.folder_name
    if home.exists():
        shutil.rmtree(home)   # an earlier try of this job (a retry after a worker died)
    started = time.monotonic()
    watchdog = _watchdog(job.timeout + WATCHDOG_GRACE_S) if worker else None
    modules_before = set(sys.modules)
    path_before = list(sys.path)
    try:
        summary, problem = _make_run(job, home)
        # The tables are the same wherever a run was made: no worker folder in a reason
        # ("submission/my_node.py", not /tmp/rob1a-grade-0/<batch>/ann/.../my_node.py).
        problem = problem.replace(f"{home}/", "")
        if summary is not None and isinstance(summary.get("reason"), str):
            summary["reason"] = summary["reason"].replace(f"{home}/", "")
    finally:
        if watchdog is not None:
            watchdog.cancel()
        _forget_submission(home, modules_before, path_before)
        gc.collect()   # the run's rclpy objects (its DDS participant) go now, not at some later run
    wall = time.monotonic() - started
    run = home / "run"
    names = tuple(sorted(p.name for p in run.iterdir() if p.name not in _BACK)) if run.is_dir() else ()
    files = pack_folder(run, names=names) if names else b""
    kept = pack_folder(run, names=_BACK) if job.keep_runs and run.is_dir() else b""
    return JobResult(job.index, summary, files, host=socket.gethostname(), worker=worker, where=str(run),
                     wall_time=wall, problem=problem, kept=kept)


def _make_run(job: RunJob, home: Path) -> tuple[dict | None, str]:
    """The run itself, through the pipeline; (its summary, "") or (None, why it did not start)."""
    from rob1a_bringup.run import pipeline
    from rob1a_bringup.run.interrupts import StopRequests
    from rob1a_bringup.run.request import RunRequest
    from rob1a_interfaces.ros.domain import claim_domain, use_localhost_discovery

    scene = home / "track" / job.scene_name
    scene.parent.mkdir(parents=True)
    scene.write_text(yaml.safe_dump(track_data(job.challenge, job.seed), sort_keys=False, default_flow_style=None)
                     if job.generated else job.scene_text)
    use_localhost_discovery()
    claim = claim_domain(use_exported=False)   # this run's own domain, held here for its life
    try:
        request = RunRequest(scene=str(scene), controller=_controller(job, home / "submission"), seed=job.seed,
                             max_time=job.max_time, run_description=job.run, out=home / "run",
                             markers=job.markers)
        prepared = pipeline.prepare_run(request)
        # Not entered: signals are the worker's (a worker thread cannot take them over).
        outcome, summary = pipeline.execute_prepared(prepared, StopRequests(), domain_id=claim.domain_id,
                                                     max_wall=job.timeout)
        if outcome.result == "timeout" and job.timeout < request.max_wall:
            summary["result"], summary["reason"] = "hung", f"no result within {job.timeout:g} s wall: stopped"
        pipeline.write_run_folder(prepared.out, outcome, summary, plot=job.plots)
    except Rob1aError as exc:
        return None, f"the run could not start: {exc}"
    finally:
        claim.release()
    return summary, ""


def _controller(job: RunJob, private: Path):
    """The job's controller; a submission is unpacked into ``private`` first."""
    from rob1a_bringup.controllers.choice import choose_controller
    from rob1a_bringup.controllers.node_spec import find_node_entry

    if job.kind == "scenario":
        return choose_controller(scenario=job.scenario)
    unpack_folder(job.files, private)
    if job.kind == "program":
        return choose_controller(program=str(private / job.entry))
    option, value = find_node_entry(private, job.entry or None).cli_args()
    return choose_controller(node=value) if option == "--node" else choose_controller(node_cmd=value)


def _forget_submission(home: Path, modules_before: set[str], path_before: list[str]) -> None:
    """A student's node was imported here: drop its modules and its folder on sys.path, so
    the next run (another student's ``my_node.py``) imports its own."""
    root = str(home)
    for name in set(sys.modules) - modules_before:
        file = getattr(sys.modules[name], "__file__", None) or ""
        if file.startswith(root):
            del sys.modules[name]
    sys.path[:] = [p for p in sys.path if not p.startswith(root) or p in path_before]


def _announce(job: RunJob) -> str:
    """Tell the grader this job started here (a Dask event); the worker's address, "" when
    not on a Dask worker."""
    try:
        from distributed import get_worker

        worker = get_worker()
    except (ImportError, ValueError):
        return ""
    worker.log_event(STARTED_TOPIC, {"index": job.index, "host": socket.gethostname(), "worker": worker.address,
                                     "pid": os.getpid()})
    return worker.address


def _watchdog(seconds: float) -> threading.Timer:
    def give_up() -> None:
        sys.stderr.write(f"rob1a grade worker: a run did not come back within {seconds:g} s: ending this worker\n")
        sys.stderr.flush()
        os._exit(70)
    timer = threading.Timer(seconds, give_up)
    timer.daemon = True
    timer.start()
    return timer
