"""A ROS domain id of its own for each rig run on this machine.

Two graphs in one domain mix: each node hears the other run's samples, states and latched commands
(seen: two interleaved LDV streams in one run's recorder and analyzer, and that run's sweep waiting
forever at its first impact). The launcher's nodes discover on this host only (``ROS_AUTOMATIC_DISCOVERY_RANGE=
LOCALHOST``), so a domain id no other run on this host holds is enough. A run holds an exclusive
``flock`` on ``<tmp>/hdd_spindle_sim-ros-domain-<id>.lock``; the node processes inherit the locked
descriptor, so the id stays taken while any of them lives (also when the launcher itself was
killed), and the kernel frees it when the last one exits. The lock files are mode 0666 whatever the
umask, so the users of a shared host lease from one pool; a lock file this user cannot open counts
as taken and the automatic pick tries the next id.

Ids come from 1..101, the range that is safe on Linux for every RMW (ROS 2 docs, "The ROS_DOMAIN_ID"),
without the id of the environment the launcher runs in (other ROS software of the user).
"""

from __future__ import annotations

import fcntl
import os
import random
import tempfile
from pathlib import Path

from ..errors import RigError

DOMAIN_IDS = range(1, 102)
DOMAIN_FILE = "ros_domain_id"   # <out>/logs/<this>: the run's id, written when it is leased (for ROS tools)


def _lock_path(domain_id: int) -> Path:
    return Path(tempfile.gettempdir()) / f"hdd_spindle_sim-ros-domain-{domain_id}.lock"


def _open_lock_file(path: Path) -> int | None:
    """A descriptor of the lock file at ``path``, creating it mode 0666 whatever the umask; None if
    this user cannot open it (EACCES/EPERM: another user's file whose mode does not let us in).

    flock needs no write access, so a file another user made is opened read-only if read-write is
    refused. An existing file is never opened with O_CREAT: Linux's ``fs.protected_regular`` refuses
    that for another user's file in a sticky directory such as /tmp, even with mode 0666.
    """
    while True:
        for flags in (os.O_RDWR, os.O_RDONLY):
            try:
                return os.open(path, flags)
            except FileNotFoundError:
                break
            except PermissionError:
                continue
        else:
            return None   # exists, but neither read-write nor read-only for this user
        try:
            fd = os.open(path, os.O_RDWR | os.O_CREAT | os.O_EXCL, 0o666)
        except FileExistsError:
            continue   # another run created it between our two opens: open the existing file
        except PermissionError:
            return None
        os.fchmod(fd, 0o666)   # the umask (0022: 0644) would keep the other users of the host out
        return fd


def _try_lock(domain_id: int) -> int | None:
    """The descriptor of the locked lock file of ``domain_id``, or None if another run holds it (or
    another user's lock file cannot be opened by this user: then that id counts as taken)."""
    path = _lock_path(domain_id)
    try:
        fd = _open_lock_file(path)
    except OSError as err:
        raise RigError(f"ROS domain lock {str(path)!r}: cannot open: {err.strerror}") from None
    if fd is None:
        return None
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        os.close(fd)
        return None
    return fd


class DomainLease:
    """A domain id held for one run: ``domain_id`` and ``fd`` (pass it to the node processes)."""

    def __init__(self, domain_id: int, fd: int) -> None:
        self.domain_id, self.fd = domain_id, fd

    def release(self) -> None:
        if self.fd >= 0:
            os.close(self.fd)
            self.fd = -1

    def __enter__(self) -> "DomainLease":
        return self

    def __exit__(self, *exc) -> None:
        self.release()


def lease_domain(domain_id: int | None = None, *, environment_id: str | None = None) -> DomainLease:
    """Take ``domain_id`` (RigError if another run holds it) or, with None, a free id at random.

    ``environment_id``: the caller's ``ROS_DOMAIN_ID`` (default: this process's), never chosen.
    """
    if domain_id is not None:
        if not (0 <= domain_id <= 232):
            raise RigError(f"ros_domain_id={domain_id}: must be an integer in 0..232")
        fd = _try_lock(domain_id)
        if fd is None:
            raise RigError(f"ros_domain_id={domain_id}: taken by another rig run on this host "
                           f"(lock {_lock_path(domain_id)}); leave it unset to get a free one")
        return DomainLease(domain_id, fd)
    env = os.environ.get("ROS_DOMAIN_ID", "") if environment_id is None else environment_id
    candidates = [d for d in DOMAIN_IDS if str(d) != env.strip()]
    random.SystemRandom().shuffle(candidates)
    for candidate in candidates:
        fd = _try_lock(candidate)
        if fd is not None:
            return DomainLease(candidate, fd)
    raise RigError(f"no free ROS domain id in {DOMAIN_IDS.start}..{DOMAIN_IDS.stop - 1}: "
                   f"{len(candidates)} rig runs on this host hold them all")
