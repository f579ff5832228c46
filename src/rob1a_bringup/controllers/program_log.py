"""``program.log`` with a cap: a program that prints megabytes keeps its first and last
:data:`KEEP_BYTES` bytes, and a line in between says how much was cut.

:class:`CappedLog` reads the program's stdout+stderr pipe in a thread of its own, so the
program never blocks on a full pipe and nothing it prints fills the disk: the head goes
to the file as it comes, the tail is held in memory and written by :meth:`CappedLog.close`
(which the run calls once the program ended, before it reads the traceback).
No rclpy here.
"""

from __future__ import annotations

import os
import threading
from pathlib import Path
from typing import BinaryIO

__all__ = ["KEEP_BYTES", "CappedLog"]

KEEP_BYTES = 64 * 1024
"""Bytes kept at the start and at the end of a program's output."""
_CHUNK = 64 * 1024


class CappedLog:
    """Copies the read end ``fd`` of a pipe to ``path``, capped (see the module doc)."""

    def __init__(self, fd: int, path: Path, *, keep: int = KEEP_BYTES) -> None:
        self.path = path
        self.keep = keep
        self.total = 0
        self._fd = fd
        self._file: BinaryIO = open(path, "wb")  # noqa: SIM115 - closed in close()
        self._tail = bytearray()
        self._lock = threading.Lock()
        self._thread = threading.Thread(target=self._copy, name="program-log", daemon=True)
        self._thread.start()

    def _copy(self) -> None:
        while True:
            try:
                data = os.read(self._fd, _CHUNK)
            except OSError:
                break
            if not data:
                break
            with self._lock:
                self._take(data)
        os.close(self._fd)

    def _take(self, data: bytes) -> None:
        room = max(0, self.keep - self.total)
        if room and not self._file.closed:
            self._file.write(data[:room])
            self._file.flush()
        self.total += len(data)
        rest = data[room:]
        if rest:
            self._tail += rest
            del self._tail[:-self.keep]

    @property
    def cut(self) -> int:
        """Bytes that were neither in the head nor in the tail."""
        return max(0, self.total - 2 * self.keep)

    def close(self, wait_s: float = 2.0) -> None:
        """Read to the end of the output (at most ``wait_s`` more: a grandchild may hold the
        pipe), then write the cut line and the tail."""
        self._thread.join(wait_s)
        with self._lock:
            if self._file.closed:
                return
            if self.cut:
                self._file.write(f"\n[rob1a: {self.cut} bytes of the program's output cut here; {self.total} in "
                                 f"all, the first and last {self.keep // 1024} KiB kept]\n".encode())
            self._file.write(bytes(self._tail))
            self._file.close()
