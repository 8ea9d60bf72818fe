"""What a long-run study over a grid of N and f costs, from a few measured runs.

bench_long_runs.py prices a study of one scan (one N, one f) by interpolating
in Gamma; a grid such as Fig. 7's (N = 1-10 at 25 and 50 Hz) costs what its
chains cost, and a period of N = 10 at 25 Hz costs some 100 times one of
N = 1. This measures runs at the points of the study that the chosen N, f
and Gammas select (each run as bench_long_runs measures it: the study's own
scene, replica r's seeded start, simulation and summary in CPU time, the run
in memory and in its batch file, and the CPU time of reading it as levels and of
the point's statistics, as aggregate_occupation does) and prices every point of the study at the
rate interpolated linearly in Gamma within each measured N, then in N
(within each f; the end rates beyond the measured ones), and again at each
frequency's slowest measured rate, times its replicas and periods.

    python benchmarks/bench_grid_cost.py --configfile config/fig7_long.yaml --study fig7_occupation \
        --n 2 4 6 8 10 [--f 25 50] [--gamma 5 15 25] [--gammas-per-f 4] [--periods 1000] [--replicas 1]

Without --gamma each frequency is measured at --gammas-per-f Gammas spread
over its own grid. Frequencies left out are not priced.
"""

from __future__ import annotations

import argparse
import copy
import math
import statistics

import numpy as np

from bench_long_runs import measure, merged_config, point_statistics_s, sample_gammas


def rate_at(point, rates: dict) -> float:
    """A rate a period at ``point`` (CPU s, bytes): interpolated in Gamma within each measured N
    of its f, then in N."""
    by_n = {}
    for (f, n, gamma), value in rates.items():
        if f == point.f:
            by_n.setdefault(n, {})[gamma] = value
    sizes = sorted(by_n)
    at_n = [float(np.interp(point.Gamma, sorted(by_n[n]), [by_n[n][g] for g in sorted(by_n[n])])) for n in sizes]
    return float(np.interp(point.N, sizes, at_n))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--configfile", action="append", default=[], help="overlay(s), in order")
    parser.add_argument("--study", required=True)
    parser.add_argument("--n", type=int, nargs="+", required=True, help="chain lengths to measure")
    parser.add_argument("--f", type=float, nargs="+", help="frequencies to measure (default: all of the study's)")
    parser.add_argument("--gamma", type=float, nargs="+", help="Gammas to measure at every f")
    parser.add_argument("--gammas-per-f", type=int, default=4, help="without --gamma: Gammas spread over each f's grid")
    parser.add_argument("--periods", type=int, default=1000, help="periods of each measured run")
    parser.add_argument("--replicas", type=int, default=1, help="runs at each measured point (replicas 0..)")
    args = parser.parse_args()

    from granpipe.workflow import Plan

    config = merged_config(args.configfile)
    plan = Plan.from_config(copy.deepcopy(config))
    points = plan.study_points[args.study]
    freqs = args.f or sorted({p.f for p in points})
    study = config["studies"][args.study]
    replicas, periods = study.get("replicas", 1), study.get("periods", config["scene"]["integration"]["periods"])
    print(f"study {args.study}: {len(points)} points x {replicas} runs of {periods} periods; "
          f"measured: {args.replicas} runs of {args.periods} periods at each chosen point")
    print("    f   N  Gamma  replica  CPU [ms/period]  impacts/period  memory [kB/period]  file [kB/period]")
    measure(plan.scenes[points[0]], 1000, 0, config)   # loads the compiled kernels: not timed
    rates, disk, largest, detect_s, statistics_s = {}, {}, {"memory_B": 0.0, "disk_B": 0.0}, [], []
    for f in freqs:
        scan = [p for p in points if p.f == f]
        gammas = args.gamma or sample_gammas(sorted({p.Gamma for p in scan}), args.gammas_per_f)
        for n in args.n:
            for gamma in gammas:
                candidates = [p for p in scan if p.N == n]
                if not candidates:
                    parser.error(f"--n {n}: the study has no point of that N at f = {f:g}")
                point = min(candidates, key=lambda p: abs(p.Gamma - gamma))
                measured = [measure(plan.scenes[point], args.periods, r, config) for r in range(args.replicas)]
                rows = [row for row, _ in measured]
                detect_s += [row["detect_s"] for row in rows]
                statistics_s.append(point_statistics_s([states for _, states in measured], point, config))
                for r, row in enumerate(rows):
                    print(f"{f:5g} {n:3d}  {point.Gamma:5g}  {r:7d}  {1e3 * row['cpu_s']:15.3f}  "
                          f"{row['impacts']:14.2f}  {row['memory_B'] / 1e3:18.3f}  {row['disk_B'] / 1e3:16.3f}",
                          flush=True)
                    for k in largest:
                        largest[k] = max(largest[k], row[k])
                rates[(f, n, point.Gamma)] = statistics.mean(row["cpu_s"] for row in rows)
                disk[(f, n, point.Gamma)] = statistics.mean(row["disk_B"] for row in rows)
    total_h = 0.0
    for f in freqs:
        scan = [p for p in points if p.f == f]
        at = [rate_at(p, rates) for p in scan]
        slowest = max(v for (g, _, _), v in rates.items() if g == f)
        hours = len(scan) * replicas * periods * statistics.mean(at) / 3600
        total_h += hours
        print(f"f = {f:g} Hz: {len(scan)} points x {replicas} runs: {hours:.2f} CPU-hours at the interpolated "
              f"rates (mean {1e3 * statistics.mean(at):.3f} ms/period), "
              f"{len(scan) * replicas * periods * slowest / 3600:.2f} at the slowest ({1e3 * slowest:.3f} ms/period)")
    print(f"priced: {total_h:.2f} CPU-hours" + ("" if set(freqs) == {p.f for p in points}
                                                 else " (the frequencies measured only)"))
    batches = {plan.batch_of(p) for p in points if p.f in freqs}
    job_min = max(sum(plan.replicas[p] * periods * rate_at(p, rates) for p in plan.batches[b]) / 60 for b in batches)
    per_batch = max(len(plan.batch_runs(*b)) for b in batches)
    print(f"{len(batches)} simulate jobs (batching.Gamma_bin_width = {plan.bin_width:g}), up to {per_batch} runs "
          f"each; the longest about {job_min:.0f} CPU-min at the interpolated rates; a run at most "
          f"{periods * largest['memory_B'] / 1e6:.0f} MB in memory, {periods * largest['disk_B'] / 1e6:.0f} MB "
          f"in its batch file; a batch holds about {math.ceil(2 * per_batch * periods * largest['memory_B'] / 1e6)} MB "
          "at most (its runs and their packed copy)")
    files = sum(replicas * periods * rate_at(p, disk) for p in points if p.f in freqs)
    print(f"batch files of the study: {files / 1e9:.2f} GB")
    scale = replicas * periods / (args.replicas * args.periods)   # the bootstrap resamples runs and blocks
    print(f"aggregate_occupation: {len(points) * replicas * periods * statistics.mean(detect_s) / 60:.1f} CPU-min "
          f"reading the runs as levels, about {len(points) * statistics.mean(statistics_s) * scale / 60:.1f} for the "
          f"points' statistics ({statistics.mean(statistics_s):.2f} s a point for {args.replicas} runs of "
          f"{args.periods} periods, scaled by runs x periods)")


if __name__ == "__main__":
    main()
