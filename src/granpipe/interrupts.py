"""SIGINT and SIGTERM as an exception that unwinds cleanly and cannot be lost.

The handler raises :class:`Interrupted` wherever the main thread happens to
be, so that every ``finally`` on the way (the temporary file of
:func:`granpipe.tempfiles.atomic`) cleans up before the exit. Python drops an
exception raised inside a weakref callback or a ``__del__`` ("Exception
ignored in ..."): matplotlib's transform callbacks swallowed a Ctrl-C that
way and the render went on (tests/test_animation.py). So the handler also
records the signal, and the long loops call :func:`check` once per frame or
kernel call to raise it again. Where an exception must not land at all (inside
netCDF's locks), :func:`deferred` holds the signal until its block ends.
Once the exception has unwound to the command's top, :func:`leave_now` exits.
"""

from __future__ import annotations

import atexit
import os
import signal
import sys
import threading
from contextlib import contextmanager
from typing import Iterator, NoReturn

SIGNALS = (signal.SIGINT, signal.SIGTERM)
EXIT_STATUSES = frozenset(128 + sig for sig in SIGNALS)
"""A process's exit status after one of SIGNALS (:attr:`Interrupted.exit_status`)."""

_pending: int | None = None


class Interrupted(BaseException):
    """SIGINT or SIGTERM; a BaseException, like KeyboardInterrupt, so that no
    ``except Exception`` on the way mistakes it for an error."""

    def __init__(self, signum: int):
        super().__init__(signum)
        self.signum = signum

    @property
    def exit_status(self) -> int:
        return 128 + self.signum


def _record_and_raise(signum, frame) -> None:
    global _pending
    _pending = signum
    raise Interrupted(signum)


def pending() -> Interrupted | None:
    """The signal received under :func:`handled`, if any, as its exception."""
    return None if _pending is None else Interrupted(_pending)


def check() -> None:
    """Raise the received signal again, in case it was swallowed where it landed."""
    if _pending is not None:
        raise Interrupted(_pending)


@contextmanager
def _handling(handler) -> Iterator[None]:
    """``handler`` for SIGINT and SIGTERM inside the block, the caller's back after it.
    Handlers can only be set from the main thread; elsewhere the caller's stay."""
    previous = {}
    if threading.current_thread() is threading.main_thread():
        previous = {sig: signal.signal(sig, handler) for sig in SIGNALS}
    try:
        yield
    finally:
        for sig, before in previous.items():
            # (None: a handler not set from Python, which Python cannot set back)
            signal.signal(sig, signal.SIG_DFL if before is None else before)


@contextmanager
def deferred() -> Iterator[None]:
    """SIGINT and SIGTERM wait until the block ends, then act as they would have.

    For the netCDF writes and reads (granpipe.datasets): an exception raised
    inside xarray or netCDF4, where a lock is held or half taken, left the lock
    held, and the close in the caller's ``finally`` then waited for it for ever
    (a SIGTERM as the temporary file appeared, CI on 9808d95:
    tests/test_nothing_lost.py::test_killed_while_writing_leaves_nothing). A
    signal received here is recorded, the caller's handlers come back at the
    block's end, and the signal is raised again there: the caller's
    :func:`granpipe.tempfiles.atomic` then removes the temporary file. Outside
    the main thread, where no handler can be set, the block runs as it is."""
    received: list[int] = []
    try:
        with _handling(lambda signum, frame: received.append(signum)):
            yield
    finally:
        if received:
            signal.raise_signal(received[0])


@contextmanager
def handled() -> Iterator[None]:
    """SIGINT and SIGTERM raise :class:`Interrupted` inside the block (in the main
    thread; elsewhere the caller's handlers stay)."""
    global _pending
    _pending = None
    try:
        with _handling(_record_and_raise):
            yield
    finally:
        _pending = None


def leave_now(status: int) -> NoReturn:
    """Exit with ``status`` at once, once an interrupt has unwound: the atexit
    functions run and the standard streams are flushed, but Python's
    finalization does not. Its garbage collection of numba's and xarray's
    objects took 0.3-0.5 s of CPU, more than the kernel call that the signal
    waited for (tests/test_nothing_lost.py). Only for a process's last step:
    every ``finally`` has run, and nothing is being written."""
    atexit._run_exitfuncs()
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):   # a closed pipe or stream: nothing left to say
            pass
    os._exit(status)
