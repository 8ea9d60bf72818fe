"""Another commit of this repository, checked out for a benchmark to run against."""

from __future__ import annotations

import contextlib
import subprocess
import tempfile
from pathlib import Path
from typing import Iterator

ROOT = Path(__file__).resolve().parent.parent


def commit_of(rev: str) -> str:
    return subprocess.run(["git", "rev-parse", rev], cwd=ROOT, capture_output=True, text=True,
                          check=True).stdout.strip()


@contextlib.contextmanager
def worktree(rev: str) -> Iterator[Path]:
    """A temporary ``git worktree`` of ``rev``; yields its root, removed afterwards.
    Run its code with its ``src`` first on PYTHONPATH."""
    with tempfile.TemporaryDirectory(prefix="granpipe-checkout-") as tmp:
        tree = Path(tmp) / "tree"
        subprocess.run(["git", "worktree", "add", "--detach", "--quiet", str(tree), commit_of(rev)],
                       cwd=ROOT, check=True)
        try:
            yield tree
        finally:
            subprocess.run(["git", "worktree", "remove", "--force", str(tree)], cwd=ROOT, check=True)


def imported_from(src: str) -> None:
    """Fail unless granpipe was imported from ``src`` (a PYTHONPATH gone wrong
    would compare a checkout with itself)."""
    import granpipe

    where = Path(granpipe.__file__).resolve()
    if Path(src).resolve() not in where.parents:
        raise SystemExit(f"granpipe imported from {where}, not from {src}")
