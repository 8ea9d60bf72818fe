"""Another commit of this repository, checked out for a benchmark to run against."""

from __future__ import annotations

import contextlib
import json
import os
import subprocess
import sys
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


def start_worker(script: Path, src: Path, args: list[str]) -> subprocess.Popen:
    """``script --worker --expect-src src args`` with ``src`` first on PYTHONPATH, talking
    by lines: it prints ``ready`` once warmed up, then one JSON line per case name it reads."""
    cmd = [sys.executable, str(script), "--worker", "--expect-src", str(src)] + args
    return subprocess.Popen(cmd, env=dict(os.environ, PYTHONPATH=str(src)), stdin=subprocess.PIPE,
                            stdout=subprocess.PIPE, text=True)


def take_turns(rev: str | None, script: Path, names: list[str], rounds: int,
               args: list[str] = ()) -> dict[tuple[str, str], list[dict]]:
    """Each case ``rounds`` times in a warm worker of this checkout ("this") and, unless
    rev is None, of ``rev`` ("other"), the two taking turns case by case (so both run
    under the same load from other processes); {(who, case): [result of each round]}."""
    with (worktree(rev) if rev is not None else contextlib.nullcontext()) as tree:
        procs = {"this": start_worker(script, ROOT / "src", list(args))}
        if tree is not None:
            procs["other"] = start_worker(script, tree / "src", list(args))
        try:
            for proc in procs.values():
                if proc.stdout.readline().strip() != "ready":
                    raise SystemExit("a worker failed to start")
            results = {(who, name): [] for who in procs for name in names}
            order = [who for who in ("other", "this") if who in procs]
            for r in range(rounds):
                for name in names:
                    for who in (order if r % 2 == 0 else order[::-1]):
                        procs[who].stdin.write(name + "\n")
                        procs[who].stdin.flush()
                        results[who, name].append(json.loads(procs[who].stdout.readline()))
        finally:
            for proc in procs.values():
                proc.stdin.close()
                proc.wait()
    return results


def serve(run_case) -> None:
    """A worker's loop: ``ready``, then ``run_case(name)`` as one JSON line per name read."""
    print("ready", flush=True)
    for line in sys.stdin:
        print(json.dumps(run_case(line.strip())), flush=True)
