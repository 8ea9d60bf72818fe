"""Another commit of this repository, checked out for a benchmark to run against.

A commit is extracted once (``git archive``) into results/checkouts/<hash>/
and kept there: its kernels' numba cache (granpipe.kernels.compiled, keyed by the
sources' digest and numba's by the source folder) is then found again by the
next benchmark, as this checkout's is, instead of a fresh temporary folder
compiling everything anew each time.

Timing two versions fairly (:func:`take_turns`; on 2 cores shared with 4
other busy processes, the same code on both sides read 0.95-1.08 by the
fastest of 4 runs, and 1.02-1.30 in the issue that asked for this): both
workers pin themselves to one core once warmed up (no migration mid-run,
and both share that core's caches and clock), the order within a round
alternates, and the ratio of a case is the median over rounds of each
round's ratio (both runs of a round are seconds apart, under the same load),
not the ratio of two minima taken minutes apart. A larger heap in the worker
that compiled (millions of numba objects for the garbage collector to walk)
is not the cause: a 3-million-object heap left a run's CPU time unchanged.
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Iterator

ROOT = Path(__file__).resolve().parent.parent
CHECKOUTS = ROOT / "results" / "checkouts"


def commit_of(rev: str) -> str:
    return subprocess.run(["git", "rev-parse", rev], cwd=ROOT, capture_output=True, text=True,
                          check=True).stdout.strip()


def checkout(rev: str) -> Path:
    """The files of commit ``rev`` in results/checkouts/<hash>/ (extracted on first use,
    kept); run its code with its ``src`` first on PYTHONPATH."""
    commit = commit_of(rev)
    tree = CHECKOUTS / commit
    if not tree.is_dir():
        CHECKOUTS.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=f".{commit}.", dir=CHECKOUTS))
        try:
            archive = subprocess.run(["git", "archive", commit], cwd=ROOT, capture_output=True, check=True).stdout
            subprocess.run(["tar", "-x", "-C", str(tmp)], input=archive, check=True)
            os.replace(tmp, tree)       # atomic: another benchmark may extract the same commit
        except OSError:
            if not tree.is_dir():
                raise
        finally:
            shutil.rmtree(tmp, ignore_errors=True)
    return tree


@contextlib.contextmanager
def worktree(rev: str) -> Iterator[Path]:
    """The root of a checkout of ``rev`` (:func:`checkout`)."""
    yield checkout(rev)


def imported_from(src: str) -> None:
    """Fail unless granpipe was imported from ``src`` (a PYTHONPATH gone wrong
    would compare a checkout with itself)."""
    import granpipe

    where = Path(granpipe.__file__).resolve()
    if Path(src).resolve() not in where.parents:
        raise SystemExit(f"granpipe imported from {where}, not from {src}")


PIN_ENV = "GRANPIPE_BENCH_CPU"
"""The core a worker pins itself to once warmed up (:func:`serve`)."""


def start_worker(script: Path, src: Path, args: list[str], cpu: int | None = None) -> subprocess.Popen:
    """``script --worker --expect-src src args`` with ``src`` first on PYTHONPATH, talking
    by lines: it prints ``ready`` once warmed up (and pinned to core ``cpu`` if given),
    then one JSON line per case name it reads."""
    cmd = [sys.executable, str(script), "--worker", "--expect-src", str(src)] + args
    env = dict(os.environ, PYTHONPATH=str(src))
    if cpu is not None:
        env[PIN_ENV] = str(cpu)
    return subprocess.Popen(cmd, env=env, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)


def shared_core() -> int | None:
    """The core both workers are pinned to (the last this process may use), or None."""
    if not hasattr(os, "sched_getaffinity"):
        return None
    return max(os.sched_getaffinity(0))


def take_turns(rev: str | None, script: Path, names: list[str], rounds: int,
               args: list[str] = ()) -> dict[tuple[str, str], list[dict]]:
    """Each case ``rounds`` times in a warm worker of this checkout ("this") and, unless
    rev is None, of ``rev`` ("other"), the two taking turns case by case (so both run
    under the same load from other processes); {(who, case): [result of each round]}."""
    with (worktree(rev) if rev is not None else contextlib.nullcontext()) as tree:
        cpu = shared_core()
        procs = {"this": start_worker(script, ROOT / "src", list(args), cpu)}
        if tree is not None:
            procs["other"] = start_worker(script, tree / "src", list(args), cpu)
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


def round_ratios(results: dict[tuple[str, str], list[dict]], name: str, key: str = "cpu_s") -> list[float]:
    """this / other in each round (each round's two runs are adjacent in time)."""
    return [t[key] / o[key] for t, o in zip(results["this", name], results["other", name])]


def median_ratio(results: dict[tuple[str, str], list[dict]], name: str, key: str = "cpu_s") -> float:
    """Median over rounds of this / other."""
    return statistics.median(round_ratios(results, name, key))


def serve(run_case) -> None:
    """A worker's loop: ``ready``, then ``run_case(name)`` as one JSON line per name read."""
    if os.environ.get(PIN_ENV):
        # after the warm-up: the two workers compile side by side on both cores
        os.sched_setaffinity(0, {int(os.environ[PIN_ENV])})
    print("ready", flush=True)
    for line in sys.stdin:
        print(json.dumps(run_case(line.strip())), flush=True)
