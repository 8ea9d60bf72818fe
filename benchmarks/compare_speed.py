"""Is this checkout's kernel as fast as another commit's? Both timed side by side.

One worker process per version (the other commit checked out into a
temporary worktree, benchmarks/checkout.py) loads its kernels and warms up
every case; then the two take turns, case by case, ``--rounds`` times, and
the fastest CPU time of each counts. Taking turns at short intervals puts
both under the same load from other processes on a shared machine, which
separate runs minutes apart do not (the same event run took 0.28 to 0.74 s
there by wall clock, 0.27 to 0.55 s by CPU time).

Cases: the scenes of bench_integrators.py (event at contact_steps 32 and
128, the Verlet reference, fewer periods) and bench_recording.py (Verlet
with each recording), and a long chain at 25 Hz.

    python benchmarks/compare_speed.py [--against main] [--rounds 12] [--case NAME ...]

Prints per case both times and their ratio (this checkout over the other).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from checkout import imported_from, serve, take_turns

PAPER = {"drive": {"Gamma": 20.0}, "tube": {"phi": 0.5}, "grains": {"N": 5}}
CASES = {
    "event": {**PAPER, "integration": {"integrator": "event", "periods": 300}},
    "event contact_steps 128": {**PAPER, "integration": {"integrator": "event", "periods": 300,
                                                         "contact_steps": 128}},
    "event N10 f25": {"drive": {"Gamma": 25.0, "frequency_Hz": 25.0}, "grains": {"N": 10},
                      "integration": {"integrator": "event", "periods": 60}},
    "verlet reference": {**PAPER, "integration": {"integrator": "verlet", "periods": 3}},
    "verlet energy only": {**PAPER, "integration": {"integrator": "verlet", "periods": 3},
                           "observables": {"impacts": False, "episodes": False}},
    "verlet impacts only": {**PAPER, "integration": {"integrator": "verlet", "periods": 3},
                            "observables": {"energy": False, "episodes": False}},
    "verlet full recording": {**PAPER, "integration": {"integrator": "verlet", "periods": 3},
                              "observables": {"trajectory_windows": [[0, 3]], "trajectory_interval_s": 1e-5}},
}


def worker(names: list[str]) -> None:
    """Warm up every case, then time one run per case name read from stdin."""
    from granpipe.scene import Scene
    from granpipe.simulate import run_kernel

    scenes = {name: Scene.from_dict(CASES[name]) for name in names}
    for scene in scenes.values():
        run_kernel(scene, progress=False)

    def run_case(name: str) -> dict:
        start = time.process_time()
        run_kernel(scenes[name], progress=False)
        return {"cpu_s": time.process_time() - start}

    serve(run_case)


def compare(rev: str, names: list[str], rounds: int) -> dict[str, tuple[float, float]]:
    """{case: (fastest CPU time at rev, fastest here) [s]}."""
    results = take_turns(rev, Path(__file__).resolve(), names, rounds, [a for n in names for a in ("--case", n)])
    return {name: tuple(min(r["cpu_s"] for r in results[who, name]) for who in ("other", "this"))
            for name in names}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--against", default="main", help="commit to compare with (default: main)")
    parser.add_argument("--rounds", type=int, default=12, help="turns of each version per case")
    parser.add_argument("--case", action="append", choices=list(CASES), help="only this case (repeatable)")
    parser.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    parser.add_argument("--expect-src", help=argparse.SUPPRESS)
    args = parser.parse_args()
    names = args.case or list(CASES)
    if args.worker:
        imported_from(args.expect_src)
        worker(names)
        return
    width = max(len(name) for name in names)
    print(f"{'case':<{width}}  {args.against:>12}  {'this':>10}  this / {args.against}")
    for name, (other, this) in compare(args.against, names, args.rounds).items():
        print(f"{name:<{width}}  {other * 1e3:9.1f} ms  {this * 1e3:7.1f} ms  {this / other:.3f}")


if __name__ == "__main__":
    main()
