"""Child processes that die with their parent, whatever kills it.

Two guards, because either alone has a gap:
- ``PR_SET_PDEATHSIG`` (Linux ``prctl``, through ctypes): the kernel sends the child
  SIGKILL when the thread that started it ends. Set in the child between fork and exec
  (:func:`child_preexec`), after which the parent's pid is checked again, since the parent
  may have died before the call.
- A pipe the parent keeps open for writing: the child's :func:`watch_parent` thread reads
  it and sees end-of-file once the parent is gone, however it went. It covers a prctl that
  failed and a parent that started the child from a thread which ended.

Also here: starting children with SIGINT and SIGTERM blocked around ``fork`` (a Ctrl-C then
cannot leave a child started but unrecorded) and unblocked again in the child.

No rclpy here.
"""

from __future__ import annotations

import ctypes
import os
import signal
import subprocess
import threading
import time
from typing import Any, Callable, Mapping, Sequence

__all__ = ["PARENT_FD_ENV", "ParentPipe", "child_preexec", "start_child", "watch_parent"]

PARENT_FD_ENV = "ROB1A_PARENT_FD"
"""In a child: the file descriptor of the read end of its parent's pipe."""
_PR_SET_PDEATHSIG = 1
_STOP_SIGNALS = {signal.SIGINT, signal.SIGTERM}


class ParentPipe:
    """The parent's side: a pipe whose write end lives as long as this process."""

    def __init__(self) -> None:
        self.read_fd, self._write_fd = os.pipe()   # both close-on-exec; the read end is passed on

    def pass_to(self, env: dict[str, str]) -> dict[str, str]:
        """``env`` naming the read end for the child (also give ``pass_fds=(read_fd,)``)."""
        env[PARENT_FD_ENV] = str(self.read_fd)
        return env

    def close(self) -> None:
        """Close both ends: children still running see end-of-file and stop."""
        for fd in (self.read_fd, self._write_fd):
            try:
                os.close(fd)
            except OSError:
                pass


def child_preexec(parent_pid: int, then: Callable[[], None] | None = None) -> Callable[[], None]:
    """A ``preexec_fn``: unblock the stop signals, ask for SIGKILL on the parent's death,
    and die at once if the parent is already gone; then ``then()``."""

    def preexec() -> None:
        signal.pthread_sigmask(signal.SIG_UNBLOCK, _STOP_SIGNALS)
        try:
            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(_PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
        except (OSError, AttributeError):
            pass  # not Linux: the pipe watch still stops the child
        if os.getppid() != parent_pid:
            os.kill(os.getpid(), signal.SIGKILL)
        if then is not None:
            then()

    return preexec


def start_child(cmd: Sequence[str], *, pipe: ParentPipe | None = None, pass_fds: Sequence[int] = (),
                env: Mapping[str, str] | None = None, then: Callable[[], None] | None = None,
                **popen: Any) -> subprocess.Popen:
    """``subprocess.Popen`` of a child that dies with this process (see the module doc)."""
    env = dict(os.environ if env is None else env)
    fds = [*pass_fds]
    if pipe is not None:
        pipe.pass_to(env)
        fds.append(pipe.read_fd)
    old = signal.pthread_sigmask(signal.SIG_BLOCK, _STOP_SIGNALS)
    try:
        return subprocess.Popen(cmd, env=env, pass_fds=tuple(fds),  # noqa: S603 - our own commands
                                preexec_fn=child_preexec(os.getpid(), then), **popen)
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)


def watch_parent(grace: float = 3.0) -> None:
    """In a child started with a :class:`ParentPipe`: once the parent is gone, SIGTERM this
    process (a node shuts down cleanly), and if it still lives ``grace`` s later, end it."""
    text = os.environ.pop(PARENT_FD_ENV, "")
    if not text.isdigit():
        return
    fd = int(text)

    def watch() -> None:
        try:
            while os.read(fd, 1):
                pass
        except OSError:
            pass
        os.kill(os.getpid(), signal.SIGTERM)
        time.sleep(grace)
        os._exit(1)

    threading.Thread(target=watch, name="rob1a-parent-watch", daemon=True).start()
