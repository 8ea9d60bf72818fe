"""Kernel cost per point: CPU time, steps, events and ns per step for a fixed set of points.

Points: N = 2, 5, 10 at f = 25 and 50 Hz, phi = 0.5, each at two Gammas
(``GAMMAS``: one where the paper's start ended in no resonant state, n = 0,
and one where it locked, at contact_steps 32 on the commit that added this
script), at contact_steps 32 and 128; event integrator from the paper's
start, 1000 periods, the first 500 transient, energy and impacts recorded,
no episodes: the pipeline's runs. The ``n`` column is the state the run
ended in (granpipe.analysis.summarize_run's final_state_n_resonant, -1 still
in its transient): the chain is multistable and chaotic, so another version
or setting may end in another state, and the cost follows the state.

With ``--against REV`` the same points also run in a checkout of REV
(benchmarks/checkout.py): one warm worker per version, both pinned to one
core, the two taking turns point by point ``--rounds`` times (the order
alternating), and both appear side by side: the fastest CPU time of each,
and the median over rounds of each round's CPU-time ratio (this / REV). The
last line is the geometric mean of those ratios over the points,
``geomean ratio: X``. Run on the same code (this checkout against its own
commit) the ratios read 1.00 +- 0.03 (see benchmarks/checkout.py for what
made them read 1.02-1.30 before). A ``--point`` may name any N, f and Gamma
in the form N5-f50-G20-cs32.

    python benchmarks/bench_points.py [--against REV] [--rounds 5] [--periods 1000]
        [--contact-steps 32 128] [--point N10-f25-G25-cs32 ...]
"""

from __future__ import annotations

import argparse
import math
import re
import time
from pathlib import Path

from checkout import imported_from, median_ratio, round_ratios, serve, take_turns

GAMMAS = {(2, 25.0): (25.0, 8.0), (2, 50.0): (25.0, 8.0), (5, 25.0): (3.0, 25.0), (5, 50.0): (8.0, 25.0),
          (10, 25.0): (8.0, 25.0), (10, 50.0): (25.0, 50.0)}
"""(N, f [Hz]) -> (Gamma not resonant, Gamma resonant), as found from the paper's start."""


def points(contact_steps: list[int]) -> dict[str, tuple[int, float, float, int]]:
    """name -> (N, f [Hz], Gamma, contact_steps)."""
    out = {}
    for steps in contact_steps:
        for f in (25.0, 50.0):
            for n in (2, 5, 10):
                for gamma in GAMMAS[n, f]:
                    out[f"N{n}-f{f:g}-G{gamma:g}-cs{steps}"] = (n, f, gamma, steps)
    return out


def parse_point(name: str) -> tuple[int, float, float, int]:
    """(N, f [Hz], Gamma, contact_steps) from a name such as N5-f50-G20-cs32."""
    match = re.fullmatch(r"N(\d+)-f([0-9.]+)-G([0-9.]+)-cs(\d+)", name)
    if match is None:
        raise SystemExit(f"--point {name!r}: expected the form N5-f50-G20-cs32")
    return int(match[1]), float(match[2]), float(match[3]), int(match[4])


def scene_of(point: tuple[int, float, float, int], periods: int):
    from granpipe.scene import Scene

    n, f, gamma, steps = point
    return Scene.from_dict({
        "drive": {"Gamma": gamma, "frequency_Hz": f}, "grains": {"N": n}, "tube": {"phi": 0.5},
        "integration": {"integrator": "event", "contact_steps": steps, "periods": periods,
                        "transient_periods": periods // 2},
        "observables": {"energy": True, "impacts": True, "episodes": False}})


def worker(names: list[str], periods: int) -> None:
    """Compile, then run and time one point per name read from stdin."""
    from granpipe.analysis import summarize_run
    from granpipe.kernels import layout as L
    from granpipe.simulate import run_kernel, to_dataset

    scenes = {name: scene_of(parse_point(name), periods) for name in names}
    for scene in {s.integration.contact_steps: s for s in scenes.values()}.values():
        run_kernel(scene.replace(integration={"periods": 2, "transient_periods": 0}), progress=False)

    def run_case(name: str) -> dict:
        start = time.process_time()
        run, wall_s = run_kernel(scenes[name], progress=False)
        cpu_s = time.process_time() - start
        summary = summarize_run(to_dataset(scenes[name], run, wall_s), window=(periods // 2, periods),
                                energy_window=(periods * 9 // 10, periods))
        return {"cpu_s": cpu_s, "steps": int(run.state.counters[L.SC_STEP]),
                "events": int(run.state.counters[L.SC_EVENTS]),
                "n": int(summary["final_state_n_resonant"])}

    serve(run_case)


def _fastest(rounds: list[dict]) -> dict:
    return min(rounds, key=lambda r: r["cpu_s"])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--against", help="also run the points at this commit, side by side")
    parser.add_argument("--rounds", type=int, default=5, help="runs of each point (alternating with --against)")
    parser.add_argument("--periods", type=int, default=1000)
    parser.add_argument("--contact-steps", type=int, nargs="+", default=[32, 128])
    parser.add_argument("--point", action="append", help="only this point (repeatable), e.g. N10-f25-G25-cs32")
    parser.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    parser.add_argument("--expect-src", help=argparse.SUPPRESS)
    args = parser.parse_args()
    names = args.point or list(points(args.contact_steps))
    for name in names:
        parse_point(name)
    if args.worker:
        imported_from(args.expect_src)
        worker(names, args.periods)
        return
    worker_args = ["--periods", str(args.periods)] + [a for name in names for a in ("--point", name)]
    results = take_turns(args.against, Path(__file__).resolve(), names, args.rounds, worker_args)
    print(f"event integrator, {args.periods} periods a point ({args.periods // 2} transient), "
          f"fastest CPU time of {args.rounds}" + (", ratio: median over rounds" if args.against else ""))
    header = f"{'point':<18} {'CPU s':>7} {'steps':>9} {'events':>8} {'ns/step':>7} {'n':>3}"
    if args.against:
        print(f"{'':<18} {args.against:>37}  |  {'this checkout':>37}  | this / {args.against}")
        print(header + "  |" + header[18:] + "  | CPU time [rounds' range]")
    else:
        print(header)
    ratios = []
    for name in names:
        line = f"{name:<18}"
        for who in (("other", "this") if args.against else ("this",)):
            r = _fastest(results[who, name])
            line += (f" {r['cpu_s']:7.3f} {r['steps']:9d} {r['events']:8d} {r['cpu_s'] / max(r['steps'], 1) * 1e9:7.0f}"
                     f" {r['n']:3d}" + ("  |" if args.against else ""))
        if args.against:
            ratios.append(median_ratio(results, name))
            spread = round_ratios(results, name)
            line += f" {ratios[-1]:.3f} [{min(spread):.3f}-{max(spread):.3f}]"
        print(line)
    if args.against:
        print(f"geomean ratio: {math.exp(sum(math.log(r) for r in ratios) / len(ratios)):.3f}")


if __name__ == "__main__":
    main()
