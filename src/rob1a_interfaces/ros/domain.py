"""A ROS domain id per run, claimed so that runs side by side on one machine never share one.

A claim is an exclusive ``fcntl.flock`` on ``/tmp/rob1a-domains-<uid>/<id>.lock``, held as
long as the lock file stays open in the claiming process (or in a child it was handed to,
see :meth:`DomainClaim.pass_to`); the kernel drops it when the last holder exits or dies,
so a killed run never leaves a domain taken.

The exported ``ROS_DOMAIN_ID`` is preferred when it is free; when another rob1a run holds
it, another free id is taken and said in one line. A child started by a claimer inherits
``ROS_DOMAIN_ID`` plus :data:`CLAIMED_ENV` naming the same id, and uses it without claiming
again (its parent holds the lock).

The ids come from what Fast DDS's localhost ports allow outside the ephemeral port range:
1-101 and 215-232 (port 7400 + 250 x id). ``ROB1A_DOMAINS`` (e.g. ``215-230`` or
``5,7,40-60``) narrows them, e.g. to share a machine with other ROS users.

No rclpy here: it must run before rclpy is imported.
"""

from __future__ import annotations

import fcntl
import os
import random
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, MutableMapping

from rob1a_interfaces.errors import Rob1aError

__all__ = ["CLAIMED_ENV", "DEFAULT_DOMAINS", "DOMAINS_ENV", "DomainClaim", "DomainError", "claim_domain",
           "domain_pool", "lock_dir", "process_domain"]

CLAIMED_ENV = "ROB1A_CLAIMED_DOMAIN"
"""Set for children of a claimer: the domain id their parent holds for them."""
DOMAINS_ENV = "ROB1A_DOMAINS"
"""Optional: the domain ids rob1a may claim, e.g. ``215-230`` or ``5,7,40-60``."""
DEFAULT_DOMAINS = (*range(1, 102), *range(215, 233))
"""Domain ids whose Fast DDS localhost ports lie outside the ephemeral port range."""
MAX_DOMAIN = 232


class DomainError(Rob1aError):
    """No free ROS domain id, or a malformed ROB1A_DOMAINS / ROS_DOMAIN_ID."""


@dataclass
class DomainClaim:
    """A claimed domain id; ``note`` is the one line to say when it is not the one asked for."""

    domain_id: int
    note: str = ""
    _handle: IO[bytes] | None = field(default=None, repr=False)

    @property
    def fd(self) -> int | None:
        """The lock's file descriptor (for ``subprocess.Popen(pass_fds=...)``), None if the
        lock is held by a parent."""
        return None if self._handle is None else self._handle.fileno()

    def pass_to(self, env: MutableMapping[str, str]) -> MutableMapping[str, str]:
        """``env`` for a child that runs in this domain: it will not claim another."""
        env["ROS_DOMAIN_ID"] = str(self.domain_id)
        env[CLAIMED_ENV] = str(self.domain_id)
        return env

    def release(self) -> None:
        """Give the domain back (children handed the lock keep it until they exit)."""
        if self._handle is not None:
            self._handle.close()
            self._handle = None


def lock_dir() -> Path:
    """Where the lock files are: one folder per user, in /tmp whatever TMPDIR says (every
    shell of the user must find the same locks)."""
    return Path("/tmp") / f"rob1a-domains-{os.getuid()}"


def domain_pool(text: str | None = None) -> tuple[int, ...]:
    """The ids rob1a may claim: ``ROB1A_DOMAINS`` if set, else :data:`DEFAULT_DOMAINS`."""
    text = os.environ.get(DOMAINS_ENV, "") if text is None else text
    if not text.strip():
        return DEFAULT_DOMAINS
    ids: list[int] = []
    try:
        for part in text.split(","):
            lo, _, hi = part.strip().partition("-")
            ids.extend(range(int(lo), int(hi or lo) + 1))
    except ValueError:
        raise DomainError(f"{DOMAINS_ENV} must look like 215-230 or 5,7,40-60, got {text!r}") from None
    if not ids or any(not 0 <= i <= MAX_DOMAIN for i in ids):
        raise DomainError(f"{DOMAINS_ENV}: domain ids must be in [0, {MAX_DOMAIN}], got {text!r}")
    return tuple(dict.fromkeys(ids))


def _try_lock(domain_id: int) -> IO[bytes] | None:
    folder = lock_dir()
    folder.mkdir(mode=0o700, parents=True, exist_ok=True)
    handle = open(folder / f"{domain_id}.lock", "ab")  # noqa: SIM115 - held for the run's life
    try:
        fcntl.flock(handle.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        handle.close()
        return None
    return handle


def _exported_domain() -> int | None:
    text = os.environ.get("ROS_DOMAIN_ID", "").strip()
    if not text:
        return None
    if not text.isdigit() or int(text) > MAX_DOMAIN:
        raise DomainError(f"ROS_DOMAIN_ID must be a whole number in [0, {MAX_DOMAIN}], got {text!r}")
    return int(text)


def _held_for_us(domain_id: int | None) -> bool:
    """True when a parent claimed ``domain_id`` for this process and still holds it."""
    marker = os.environ.get(CLAIMED_ENV, "")
    if domain_id is None or marker != str(domain_id):
        return False
    handle = _try_lock(domain_id)
    if handle is None:
        return True   # held: by the parent (or by a lock this process inherited from it)
    handle.close()    # nobody holds it any more: the parent is gone, claim afresh
    return False


def claim_domain(*, use_exported: bool = True) -> DomainClaim:
    """Claim a free domain id (the exported ``ROS_DOMAIN_ID`` first, if ``use_exported``)."""
    wanted = _exported_domain() if use_exported else None
    if use_exported and _held_for_us(wanted):
        assert wanted is not None
        return DomainClaim(wanted)
    if wanted is not None:
        handle = _try_lock(wanted)
        if handle is not None:
            return DomainClaim(wanted, "", handle)
    pool = list(domain_pool())
    random.SystemRandom().shuffle(pool)   # two runs starting together rarely try the same id
    for domain_id in pool:
        if domain_id == wanted:
            continue
        handle = _try_lock(domain_id)
        if handle is not None:
            note = (f"ROS domain {wanted} is in use by another rob1a run: this run uses domain {domain_id}"
                    if wanted is not None else "")
            return DomainClaim(domain_id, note, handle)
    raise DomainError(f"no free ROS domain id: all of {len(pool)} are claimed by other rob1a runs "
                      f"(see {lock_dir()}; {DOMAINS_ENV} widens the choice)")


_PROCESS_CLAIMS: list[DomainClaim] = []


def process_domain(*, use_exported: bool = True) -> DomainClaim:
    """The domain of this process's run, claimed once and held until the process exits."""
    if not _PROCESS_CLAIMS:
        _PROCESS_CLAIMS.append(claim_domain(use_exported=use_exported))
    return _PROCESS_CLAIMS[0]


def use_localhost_discovery() -> None:
    """Keep this process's ROS discovery on this machine (``ROS_AUTOMATIC_DISCOVERY_RANGE``
    LOCALHOST), before its first rclpy context starts: a run is never heard from another
    machine. rclpy has no other way to set it, so the entry points that start runs (``rob1a
    run``, ``rob1a.run``, the pytest plugin) call this once; a run's child processes get it
    in the environment the run hands them."""
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
