"""Temporary files of atomic writes: their names, and which ones may be removed.

A write goes to ``.<name>.<host>.<pid>.<hex>.tmp`` beside its target and is
flushed to disk and renamed into place when complete (:func:`atomic`, which
every writer of results uses), so an interrupted write leaves at worst such a
file, never a half-written target. The name records who writes: the host (letters, digits and ``-``
only) and the process id.

The rule for removing one (:func:`is_stale`), applied once per real workflow
run (the Snakefile's ``onstart``):

- written on this host: removed when no process with its pid is alive. A live
  process with that pid may be the writer, so the file stays (a recycled pid
  only delays the removal);
- written on another host (a cluster node), or named in the format of before
  (no host or pid): removed only when unmodified for
  :data:`FOREIGN_MAX_AGE_S` (one day). A write in progress modifies its file
  continually, and a cluster job that is suspended for a day is rare.

This module imports nothing heavy: the workflow uses it in its main process.
"""

from __future__ import annotations

import os
import re
import resource
import shutil
import socket
import time
import uuid
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator

TEMPORARY_GLOB = ".*.nc.*.tmp"
"""What a temporary file looks like."""

FOREIGN_MAX_AGE_S = 24 * 3600.0
"""Age [s] after which a temporary file of another host is taken as left
behind by a killed writer."""

_NAME = re.compile(r"^\.(?P<target>.+\.nc)\.(?P<host>[A-Za-z0-9-]+)\.(?P<pid>\d+)\.[0-9a-f]+\.tmp$")


def host_name() -> str:
    """This host's name as it appears in temporary names (dots and anything
    unusual become ``-``, so the name splits back at its dots)."""
    return re.sub(r"[^A-Za-z0-9-]", "-", socket.gethostname()) or "unknown"


def temporary_path(path: Path) -> Path:
    """A fresh temporary name beside path, naming this host and process."""
    return path.parent / f".{path.name}.{host_name()}.{os.getpid()}.{uuid.uuid4().hex[:12]}.tmp"


class WriteError(OSError):
    """Writing a result failed (a full file system, a file-size limit, ...); the
    message names the file, and no partial file is left."""


def write_error(path: Path, err: BaseException) -> WriteError:
    """The error of a failed atomic write to ``path``, saying what may have caused it:
    netCDF's own message for a full disk is just "HDF error"."""
    reason = err.strerror if isinstance(err, OSError) and err.strerror else str(err) or type(err).__name__
    hints = []
    try:
        hints.append(f"{shutil.disk_usage(path.parent).free / 1e6:.6g} MB free on its file system")
    except OSError:
        pass
    limit = resource.getrlimit(resource.RLIMIT_FSIZE)[0]
    if limit != resource.RLIM_INFINITY:
        hints.append(f"a file-size limit of {limit} bytes (ulimit -f)")
    found = f" ({'; '.join(hints)})" if hints else ""
    return WriteError(f"{path}: cannot be written: {reason}{found}; nothing was left there, "
                      f"and a run with space writes it")


def replaceable(path: Path) -> bool:
    """Whether :func:`atomic`'s rename onto ``path`` replaces nothing or a file, not a
    folder, a device, a pipe or a socket (as root, a write to /dev/full made it a
    netCDF file)."""
    return not path.exists() or path.is_file()


@contextmanager
def atomic(path: str | Path, errors: tuple[type[BaseException], ...] = (OSError,),
           durable: bool = True) -> Iterator[Path]:
    """A temporary name beside ``path`` for the block to write: when the block
    ends, the file is flushed to disk and renamed onto ``path``; on any exception
    (interrupts included) it is removed, and one of ``errors`` is raised as the
    :class:`WriteError` naming ``path`` (:func:`write_error`). The name is fixed
    before the file exists, so an interrupt at any moment after its creation
    lands here and the file is removed.

    ``durable=False`` renames without the flush, for a file whose reader
    detects a torn or empty one and whose loss in a crash costs only its
    recomputation (a checkpoint, granpipe.batchfile.save_checkpoint): the
    flush is most of a checkpoint's cost."""
    path = Path(path)
    tmp = temporary_path(path)
    try:
        yield tmp
        if durable:
            with open(tmp, "rb") as file:
                os.fsync(file.fileno())
        os.replace(tmp, path)
    except errors as err:
        _discard(tmp)
        raise write_error(path, err) from err
    except BaseException:
        _discard(tmp)
        raise


def _discard(tmp: Path) -> None:
    """Remove a failed write's temporary file, if there is one. A failure to
    remove it must not hide the error being raised (the next workflow run
    removes what is left, :func:`remove_stale_temporaries`)."""
    try:
        tmp.unlink(missing_ok=True)
    except OSError:   # e.g. its folder is a file: nothing was created
        pass


def writer_of(tmp: Path) -> tuple[str, int] | None:
    """(host, pid) of the process that writes tmp; None for a name without them."""
    match = _NAME.match(tmp.name)
    return (match["host"], int(match["pid"])) if match else None


def pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # alive, another user's
        return True
    return True


def is_stale(tmp: Path, now: float | None = None, foreign_max_age_s: float = FOREIGN_MAX_AGE_S) -> bool:
    """Whether tmp's writer is gone, by the rule of the module docstring."""
    writer = writer_of(tmp)
    if writer is not None and writer[0] == host_name():
        return not pid_alive(writer[1])
    try:
        age = (time.time() if now is None else now) - tmp.stat().st_mtime
    except FileNotFoundError:  # renamed or removed meanwhile
        return False
    return age > foreign_max_age_s


def remove_stale_temporaries(root: str | Path) -> list[Path]:
    """Remove the temporary files under root whose writer is gone; returns them."""
    removed = []
    for tmp in sorted(Path(root).glob(f"**/{TEMPORARY_GLOB}")):
        if is_stale(tmp):
            tmp.unlink(missing_ok=True)
            removed.append(tmp)
    return removed
