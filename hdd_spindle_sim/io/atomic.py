"""Atomic file output: a reader (or an interrupted run) never sees a half-written file.

Also the one check of an output directory before work starts (:func:`unwritable_dir_reason`), so
that a command refuses a bad ``--out``/``--png`` in one line before it computes anything.
"""

from __future__ import annotations

import os
import tempfile
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator

from hdd_spindle_sim.errors import OutputError


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _nearest_existing(path: Path) -> Path:
    existing = path.absolute()
    while not os.path.lexists(existing) and existing != existing.parent:
        existing = existing.parent
    return existing


def unwritable_dir_reason(path: str | os.PathLike[str]) -> str | None:
    """Why the directory ``path`` (existing, or to be created) cannot be written; None if it can.

    Checked by creating (and removing) a probe file in the nearest existing directory on the way to
    ``path``, so what refuses a write also refuses the probe: a regular file in the way (ENOTDIR), a
    read-only file system (root included), a pseudo file system such as ``/proc``, permissions.
    Nothing is left behind.
    """
    existing = _nearest_existing(Path(path))
    if not existing.is_dir():
        return f"{str(existing)!r} is not a directory"
    try:
        fd, probe = tempfile.mkstemp(prefix=".hdd_spindle_sim-probe-", dir=existing)
    except OSError as err:
        return f"{err.strerror} ({str(existing)!r})"
    os.close(fd)
    os.unlink(probe)
    return None


def check_output_dir(path: str | os.PathLike[str], what: str) -> None:
    """Raise OutputError ``what='path': not writable: <reason>`` if :func:`unwritable_dir_reason` finds one."""
    reason = unwritable_dir_reason(path)
    if reason is not None:
        raise OutputError(f"{what}={str(path)!r}: not writable: {reason}")


def check_output_file(path: str | os.PathLike[str], what: str) -> None:
    """Raise OutputError if the file ``path`` cannot be written: its directory is unwritable, or
    ``path`` is a directory."""
    if os.path.isdir(path):
        raise OutputError(f"{what}={str(path)!r}: is a directory; must name a file")
    reason = unwritable_dir_reason(os.path.dirname(os.path.abspath(path)))
    if reason is not None:
        raise OutputError(f"{what}={str(path)!r}: not writable: {reason}")


@contextmanager
def atomic_path(path: str | os.PathLike[str], *, create: bool = True) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; when the block succeeds it replaces ``path``.

    The temporary file is created empty (``create=False``: only its name is reserved, for writers
    that refuse an existing file). On success it gets the permissions of any new file (mkstemp's
    are 0600) and is renamed over ``path``; on an exception it is removed, so are the parent
    directories this call created, and ``path`` is untouched. An OSError (missing or read-only
    directory, full disk) comes out as a one-line :class:`~hdd_spindle_sim.errors.OutputError`.
    """
    target = Path(path)
    missing = []
    parent = target.parent.absolute()
    while not os.path.lexists(parent) and parent != parent.parent:
        missing.append(parent)
        parent = parent.parent
    tmp = None
    try:
        if not parent.is_dir():
            raise OutputError(f"output file {str(target)!r}: cannot be created: {str(parent)!r} is not a directory")
        try:
            target.parent.mkdir(parents=True, exist_ok=True)
            fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=target.suffix, dir=target.parent)
            os.close(fd)
            if not create:
                os.unlink(tmp)
        except OSError as err:
            raise OutputError(f"output file {str(target)!r}: cannot be created: {err.strerror}") from None
        try:
            yield Path(tmp)
            os.chmod(tmp, 0o666 & ~_umask())
            os.replace(tmp, target)
        except OSError as err:
            raise OutputError(f"output file {str(target)!r}: cannot be written: {err.strerror}") from None
        missing = []
    finally:
        if tmp is not None and os.path.exists(tmp):
            os.unlink(tmp)
        for made in missing:   # innermost first; only the directories this call created, if still empty
            try:
                os.rmdir(made)
            except OSError:
                break
