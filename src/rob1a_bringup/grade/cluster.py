"""The Dask cluster a batch runs on: a running one (``--scheduler``) or a local one.

:func:`grading_cluster` opens either and hands back a :class:`GradingCluster`; the batch
(:mod:`rob1a_bringup.grade.batch`) builds, submits and collects its jobs the same way on
both. Before any job starts, every worker is asked to import rob1a and say which one it
runs (:func:`rob1a_bringup.grade.worker.worker_ready`, which also warms it): a scheduler
that cannot be reached, no worker, a worker without rob1a or with another rob1a than the
grader's is a GradeError (one line).

The local cluster is ``--jobs`` worker processes of one thread each (a run is one thread
of Python; two runs in one process would share its GIL), without a dashboard (it would
need bokeh and a port; a teacher who wants one starts ``dask scheduler`` and gives
``--scheduler``). A worker that dies (a crash, a kill, the out-of-memory killer) costs
Dask a retry of its jobs on another worker (``distributed.scheduler.allowed-failures``).
"""

from __future__ import annotations

import contextlib
import logging
import signal
import threading
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

from rob1a_bringup.grade.errors import GradeError
from rob1a_bringup.grade.identity import rob1a_identity, rob1a_where

__all__ = ["CONNECT_TIMEOUT_S", "WORKER_CONFIG", "WORKER_WAIT_S", "GradingCluster", "check_workers", "grading_cluster"]

CONNECT_TIMEOUT_S = 10.0
"""Wall seconds to reach ``--scheduler`` before giving up."""
WORKER_WAIT_S = 30.0
"""Wall seconds for a first worker to join a scheduler (a local cluster starts its own)."""

WORKER_CONFIG = {
    "distributed.worker.profile.enabled": False,           # a stack sample of every thread each 10 ms
    "distributed.admin.tick.interval": "1s",               # the event loop's own health tick (20 ms)
    "distributed.admin.system-monitor.interval": "2s",     # psutil figures for the dashboard (500 ms)
    "distributed.worker.memory.monitor-interval": "1s",    # the nanny's look at the worker's memory (100 ms)
}
"""Dask settings of the local cluster's workers: fewer wake-ups of a worker's event loop,
each of which takes the GIL from the run (for ``dask worker``: the ``DASK_...`` variables
of docs/running.md)."""


@dataclass(frozen=True)
class GradingCluster:
    """An open cluster: its Dask ``client``, the dashboard's address ("" without one), the
    workers (address -> what :func:`worker_ready` said) and whether it is the local one."""

    client: Any
    dashboard: str
    workers: dict[str, dict[str, str]]
    local: bool


@contextlib.contextmanager
def grading_cluster(scheduler: str, workers: int) -> Iterator[GradingCluster]:
    """The cluster of ``scheduler`` (``tcp://HOST:PORT``, or a scheduler file's path), else
    a local one of ``workers`` processes; checked (:func:`check_workers`), closed on leaving
    (the local one with its workers)."""
    from distributed import Client

    with contextlib.ExitStack() as stack:
        if scheduler:
            client = stack.enter_context(_connect(scheduler))
            try:
                client.wait_for_workers(1, timeout=WORKER_WAIT_S)
            except TimeoutError:
                raise GradeError(f"--scheduler {scheduler}: no worker joined it within {WORKER_WAIT_S:g} s (start "
                                 f"`dask worker {scheduler}` on each machine with rob1a)") from None
        else:
            client = stack.enter_context(Client(stack.enter_context(_local_cluster(workers))))
        found = check_workers(client, scheduler or "the local cluster")
        yield GradingCluster(client, _dashboard(client) if scheduler else "", found, local=not scheduler)


@contextlib.contextmanager
def _connect(scheduler: str) -> Iterator[Any]:
    from distributed import Client

    kwargs: dict[str, Any] = ({"address": scheduler} if "://" in scheduler or ":" in scheduler
                              else {"scheduler_file": scheduler})
    try:
        client = Client(**kwargs, timeout=CONNECT_TIMEOUT_S, set_as_default=False)
    except (OSError, TimeoutError, ValueError) as exc:
        raise GradeError(f"--scheduler {scheduler}: cannot reach a Dask scheduler there within "
                         f"{CONNECT_TIMEOUT_S:g} s ({_first_line(exc)})") from None
    try:
        yield client
    finally:
        client.close()


@contextlib.contextmanager
def _local_cluster(workers: int) -> Iterator[Any]:
    import dask.config
    from distributed import LocalCluster

    # The scheduler always serves HTTP (8787 unless told): any free port on localhost, so two
    # batches side by side neither clash nor warn; no link is printed (no bokeh, no dashboard).
    options: dict[str, Any] = {"dashboard_address": "127.0.0.1:0"}
    # The workers get this process's Dask config (WORKER_CONFIG): what only the dashboard
    # shows is not measured while the runs need the CPU.
    with dask.config.set(WORKER_CONFIG), _sigint_ignored():
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, silence_logs=logging.ERROR,
                               **options)
    try:
        yield cluster
    finally:
        cluster.close()


@contextlib.contextmanager
def _sigint_ignored() -> Iterator[None]:
    """SIGINT ignored while the local workers are started, so they inherit that: a Ctrl-C
    at the terminal reaches the whole process group, and only the grader should hear it (it
    cancels the batch and closes the cluster, workers included)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


def check_workers(client: Any, where: str) -> dict[str, dict[str, str]]:
    """What each worker of ``client``'s cluster said it runs; a GradeError naming the first
    worker that cannot run rob1a or runs another one than this process."""
    from rob1a_bringup.grade.worker import worker_ready

    ours = rob1a_identity()
    found = client.run(worker_ready, on_error="return")
    if not found:
        raise GradeError(f"{where}: no worker to run the batch")
    for address, said in sorted(found.items()):
        if isinstance(said, BaseException):
            # A worker that cannot even load the check comes back as Dask's plain Exception
            # wrapping the original's repr (ModuleNotFoundError("No module named ...")).
            why = _first_line(said) if type(said) is Exception else f"{type(said).__name__}: {_first_line(said)}"
            raise GradeError(f"worker {address} of {where} cannot run rob1a ({why}): install rob1a there (this "
                             f"grader runs {ours})")
        if said["identity"] != ours:
            raise GradeError(f"worker {address} on {said['host']} runs {said['identity']} from {said['where']}, this "
                             f"grader {ours} from {rob1a_where()}: install the same rob1a on every worker")
    return found


def _dashboard(client: Any) -> str:
    try:
        return str(client.dashboard_link or "")
    except Exception:  # a scheduler without a dashboard (no bokeh there)
        return ""


def _first_line(exc: BaseException) -> str:
    text = str(exc).strip() or type(exc).__name__
    return text.splitlines()[0]
