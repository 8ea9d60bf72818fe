"""A progress bar on stderr for long runs (simulations, animation renders)."""

from __future__ import annotations

import sys
import time


class Progress:
    """A stderr progress bar that appears only once a job has taken a few
    seconds, and by default only when stderr is a terminal (a log file gets
    no carriage-return clutter). ``unit`` names what is counted."""

    def __init__(self, total: int, enabled: bool | None, unit: str = "periods"):
        self.total = total
        self.unit = unit
        self.enabled = sys.stderr.isatty() if enabled is None else enabled
        self.start = time.perf_counter()
        self.shown = False

    def update(self, done: int) -> None:
        elapsed = time.perf_counter() - self.start
        if not self.enabled or elapsed < 3.0:
            return
        self.shown = True
        width = 30
        filled = int(width * done / self.total)
        eta = elapsed / max(done, 1) * (self.total - done)
        sys.stderr.write(f"\r[{'#' * filled}{'.' * (width - filled)}] {done}/{self.total} {self.unit}, "
                         f"{elapsed:.0f} s, ~{eta:.0f} s left")
        sys.stderr.flush()

    def close(self) -> None:
        if self.shown:
            sys.stderr.write("\n")
