"""What a config's long-run study costs: CPU time, memory and disk, from a few measured runs.

The config is the one Snakemake would run: ``config/config.yaml`` with each
``--configfile`` merged over it key by key (as ``snakemake --configfile``
does), checked and planned by granpipe.workflow. At a few Gammas of the study
(``--gamma``, default four spread over its grid) it simulates ``--replicas``
runs of ``--periods`` periods each (the study's own scene: material, recordings,
integrator; replica r's seeded start, as the workflow's), and measures per
period:

- CPU time of the run (process time: simulation and the workflow's summary);
- bytes of the run in memory (the Dataset's ``nbytes``) and in its batch file
  (packed and written as the workflow writes it, zlib level 1);
- impacts recorded (the per-impact rows that make most of both);
- CPU time of reading the run as levels (granpipe.analysis.occupation's
  detect_states, as ``aggregate_occupation`` does) and of the point's
  statistics (occupation_dataset, its bootstrap of the config's draws) over
  the measured runs, scaled to the study's runs and periods.

It then prices the whole study from those rates: every point at the rate
interpolated between the measured Gammas (linearly; the end rates beyond
them), and again at the slowest rate, times its replicas and periods, in
CPU-hours; per simulate job (one batch, batching.Gamma_bin_width)
its runs, minutes and memory (the batch's runs are all held until the batch
file is written, and packing copies them); and the batch files on disk.

    python benchmarks/bench_long_runs.py --configfile config/deep.yaml [--study occupation]
        [--gamma 10 20 30 40] [--periods 2000] [--replicas 2] [--n 5]

The cost follows the state a run is in (more impacts a period in higher
levels), and a run of a few thousand periods samples one or two states: the
spread between Gammas and replicas is printed so that it can be judged.
"""

from __future__ import annotations

import argparse
import copy
import math
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parent.parent


def merged_config(overlays: list[str]) -> dict:
    """config/config.yaml with each overlay merged over it, as Snakemake merges them."""
    from snakemake.utils import update_config

    from granpipe.workflow.canonical import canonicalise

    config = yaml.safe_load((ROOT / "config" / "config.yaml").read_text())
    for path in overlays:
        update_config(config, yaml.safe_load(Path(path).read_text()))
    canonicalise(config)
    return config


def measure(scene_dict: dict, periods: int, replica: int, config: dict) -> tuple[dict, object]:
    """One run of the point's scene for ``periods`` periods: CPU s, bytes and impacts
    per period, and the run's states (detect_states)."""
    from granpipe import batchfile
    from granpipe.analysis import summarize_run
    from granpipe.analysis.occupation import detect_states
    from granpipe.datasets import write_netcdf
    from granpipe.scene import Scene
    from granpipe.simulate import simulate
    from granpipe.starts import replica_scene

    seeds = config["replicas"]
    scene = Scene.from_dict(scene_dict).replace(integration={"periods": periods})
    scene = replica_scene(scene, int(seeds["seed"]), replica, float(seeds["velocity_scale"]))
    start = time.process_time()
    run = simulate(scene, progress=False)
    summarize_run(run, **config["analysis"])
    cpu = time.process_time() - start
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "batch.nc"
        write_netcdf(batchfile.pack({"r": run}, {"r": {"replica": replica}}, "bench"), path)
        disk = path.stat().st_size
    settings = config["occupation"]
    start = time.process_time()
    states = detect_states(run, block_periods=settings["block_periods"], skip_periods=settings["skip_periods"])
    detect = time.process_time() - start
    impacts = run.sizes.get("impact", 0)
    return {"cpu_s": cpu / periods, "memory_B": run.nbytes / periods, "disk_B": disk / periods,
            "impacts": impacts / periods, "detect_s": detect / periods}, states


def point_statistics_s(states: list, point, config: dict) -> float:
    """CPU s of occupation_dataset (the bootstrap of the config's draws) over one point's runs."""
    from granpipe.analysis.occupation import occupation_dataset

    settings = config["occupation"]
    start = time.process_time()
    occupation_dataset({(point.Gamma, point.phi, point.N, point.f): states},
                       draws=settings["bootstrap_draws"], seed=settings["seed"])
    return time.process_time() - start


def sample_gammas(gammas: list[float], count: int = 4) -> list[float]:
    """``count`` Gammas of the grid spread from its first to its last."""
    if len(gammas) <= count:
        return gammas
    return [gammas[round(i * (len(gammas) - 1) / (count - 1))] for i in range(count)]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--configfile", action="append", default=[], help="overlay(s), in order")
    parser.add_argument("--study", default="occupation")
    parser.add_argument("--gamma", type=float, nargs="+", help="Gammas to measure (default: 4 over the grid)")
    parser.add_argument("--periods", type=int, default=2000, help="periods of each measured run")
    parser.add_argument("--replicas", type=int, default=2, help="runs at each measured Gamma (replicas 0..)")
    parser.add_argument("--n", type=int, help="only the study's points of this N (measured and priced)")
    args = parser.parse_args()

    from granpipe.workflow import Plan

    config = merged_config(args.configfile)
    plan = Plan.from_config(copy.deepcopy(config))
    points = [p for p in plan.study_points[args.study] if args.n is None or p.N == args.n]
    if not points:
        parser.error(f"--n {args.n}: the study {args.study} has no point of that N")
    study = config["studies"][args.study]
    replicas, periods = study.get("replicas", 1), study.get("periods", config["scene"]["integration"]["periods"])
    gammas = args.gamma or sample_gammas(sorted({p.Gamma for p in points}))
    measure(plan.scenes[points[0]], 1000, 0, config)   # loads the compiled kernels: not timed
    by_gamma, statistics_s = {}, []
    print(f"study {args.study}: {len(points)} points x {replicas} runs of {periods} periods; "
          f"measured: {args.replicas} runs of {args.periods} periods at each Gamma")
    print("Gamma  replica  CPU [ms/period]  impacts/period  memory [kB/period]  file [kB/period]")
    for gamma in gammas:
        point = min(points, key=lambda p: abs(p.Gamma - gamma))
        measured = [measure(plan.scenes[point], args.periods, r, config) for r in range(args.replicas)]
        rows = [row for row, _ in measured]
        statistics_s.append(point_statistics_s([states for _, states in measured], point, config))
        for r, row in enumerate(rows):
            print(f"{point.Gamma:5g}  {r:7d}  {1e3 * row['cpu_s']:15.3f}  {row['impacts']:14.2f}  "
                  f"{row['memory_B'] / 1e3:18.3f}  {row['disk_B'] / 1e3:16.3f}")
        by_gamma[point.Gamma] = {k: statistics.mean(row[k] for row in rows) for k in rows[0]}
    done = sorted(by_gamma)
    at_points = {k: [float(np.interp(p.Gamma, done, [by_gamma[g][k] for g in done])) for p in points]
                 for k in ("cpu_s", "memory_B", "disk_B")}
    mean = {k: statistics.mean(v) for k, v in at_points.items()}
    slowest = max(v["cpu_s"] for v in by_gamma.values())
    runs = len(points) * replicas
    cpu_h = runs * periods * mean["cpu_s"] / 3600
    print(f"\nstudy: {runs} runs, {runs * periods:.3g} periods: {cpu_h:.1f} CPU-hours at the interpolated "
          f"rates (mean {1e3 * mean['cpu_s']:.3f} ms/period), {runs * periods * slowest / 3600:.1f} at the "
          f"slowest ({1e3 * slowest:.3f} ms/period)")
    largest = {k: max(v[k] for v in by_gamma.values()) for k in ("memory_B", "disk_B")}
    batches = {plan.batch_of(p) for p in points}
    per_batch = max(sum(plan.replicas[p] for p in plan.batches[b] if p in set(points)) for b in batches)
    print(f"a run: {periods * mean['cpu_s'] / 60:.2f} CPU-min (at the slowest rate {periods * slowest / 60:.2f}); "
          f"{periods * mean['memory_B'] / 1e6:.0f} MB in memory (at most {periods * largest['memory_B'] / 1e6:.0f}), "
          f"{periods * mean['disk_B'] / 1e6:.0f} MB in its batch file (at most {periods * largest['disk_B'] / 1e6:.0f})")
    print(f"{len(batches)} simulate jobs (batching.Gamma_bin_width = {plan.bin_width:g}), up to {per_batch} runs "
          f"each: up to {per_batch * periods * slowest / 60:.0f} CPU-min; about "
          f"{math.ceil(2 * per_batch * periods * largest['memory_B'] / 1e6):.0f} MB held at most (its runs, "
          f"and their packed copy, as the batch file is written)")
    print(f"batch files of the study: {runs * periods * mean['disk_B'] / 1e9:.1f} GB")
    detect_h = runs * periods * statistics.mean(v["detect_s"] for v in by_gamma.values()) / 3600
    scale = replicas * periods / (args.replicas * args.periods)   # the bootstrap resamples runs and blocks
    bootstrap_h = len(points) * statistics.mean(statistics_s) * scale / 3600
    print(f"aggregate_occupation: {detect_h:.2f} CPU-hours reading the runs as levels, about "
          f"{bootstrap_h:.2f} for the points' statistics ({statistics.mean(statistics_s):.2f} s a point "
          f"for {args.replicas} runs of {args.periods} periods, scaled by runs x periods)")

if __name__ == "__main__":
    main()
