"""Stale Fast DDS shared-memory files in ``/dev/shm``: found and removed as Fast DDS's own
``fastdds shm clean`` decides it.

Fast DDS's shared-memory transport makes, per participant, a segment
``fastrtps_<16 hex>`` and per listening port ``fastrtps_port<N>``, each with a lock file
beside it (``<name>_el`` or ``<name>_sl``) that its owner keeps ``flock``-ed while it lives;
a port also has a semaphore ``sem.fastrtps_port<N>_mutex``. A lock file nobody holds
belongs to a dead process: it, its segment and (for a port) its semaphore are removed.
A killed run leaves these behind (about 0.5 MB each); live ones are never touched.
"""

from __future__ import annotations

import fcntl
import re
from dataclasses import dataclass
from pathlib import Path

__all__ = ["SHM_DIR", "ShmCleanReport", "clean_stale_shm", "lock_is_held"]

SHM_DIR = Path("/dev/shm")
_SEGMENT_LOCK = re.compile(r"^fastrtps_[0-9a-z]{16}_(el|sl)$")
_PORT_LOCK = re.compile(r"^fastrtps_port\d{1,5}_(el|sl)$")


@dataclass(frozen=True)
class ShmCleanReport:
    """What :func:`clean_stale_shm` removed."""

    segments: int
    ports: int
    bytes_freed: int
    in_use: int


def lock_is_held(lock: Path) -> bool:
    """True when a live process holds the lock file (an exclusive flock would fail)."""
    try:
        with open(lock, "ab") as handle:
            fcntl.flock(handle.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        return False   # closing the file drops the lock we just took
    except OSError:
        return True


def _remove(path: Path) -> int:
    try:
        size = path.stat().st_size
        path.unlink()
        return size
    except OSError:
        return 0


def clean_stale_shm(shm_dir: Path = SHM_DIR) -> ShmCleanReport:
    """Remove the Fast DDS segments and ports of dead processes from ``shm_dir``."""
    try:
        names = sorted(p.name for p in shm_dir.iterdir())
    except OSError:
        return ShmCleanReport(0, 0, 0, 0)
    segments = ports = freed = in_use = 0
    for name in names:
        is_segment, is_port = bool(_SEGMENT_LOCK.match(name)), bool(_PORT_LOCK.match(name))
        if not (is_segment or is_port):
            continue
        lock = shm_dir / name
        if not lock.exists():
            continue
        if lock_is_held(lock):
            in_use += 1
            continue
        base = name[:-3]
        freed += _remove(shm_dir / base) + _remove(lock)
        if is_port:
            freed += _remove(shm_dir / f"sem.{base}_mutex")
            ports += 1
        else:
            segments += 1
    return ShmCleanReport(segments, ports, freed, in_use)
