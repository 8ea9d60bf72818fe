"""What a workflow batch costs beyond its kernel (issue 19, item 3).

The case: a replica batch of 64 runs at N = 5, phi = 0.5, f = 50 Hz,
Gamma = 20, 1000 periods, on the default config's scene and analysis
windows, run by the simulate job's own code (granpipe.batch.replica_batch)
into a scratch folder: each run simulated, summarised from memory and kept
in the job's checkpoint folder, then the batch's two files written once.

Overhead is everything the job spends outside the kernel (the kernel's own
``wall_clock_s`` per run): the run's variables, the summary, the
checkpoint and the batch files. Process start-up and compilation are left
out: one short run first compiles (or loads) the kernels, and one call the
analysis's compiled change-point search (loading it from numba's cache cost
0.6-0.9 s of CPU, which the first summary used to carry: 9-15 ms a run of 64).

    python benchmarks/bench_overhead.py [--replicas 64] [--periods 1000] [--rounds 3]

The batch runs ``--rounds`` times, each into a new scratch folder: one
batch's ratio moves by a percentage point between rounds on this shared
machine (the kernel's and the disk's speed move with the load). Prints each
round's overhead, then kernel, other simulate, analysis and I/O seconds per
run and the batch files' sizes of the median round, and last ``overhead:
X%`` (of the kernel time), the median over rounds.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import yaml

REPO = Path(__file__).resolve().parents[1]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--replicas", type=int, default=64)
    parser.add_argument("--periods", type=int, default=1000)
    parser.add_argument("--rounds", type=int, default=3)
    args = parser.parse_args()

    import numpy as np

    from granpipe.analysis.steady import pelt_l2
    from granpipe.scene import Scene
    from granpipe.simulate import simulate
    from granpipe.workflow.plan import Point, point_scene

    config = yaml.safe_load((REPO / "config" / "config.yaml").read_text())
    scene = point_scene(config["scene"], Point(20.0, 0.5, 5, 50.0), [{}])
    transient = config["scene"]["integration"]["transient_periods"] * args.periods // 1000
    scene["integration"].update(periods=args.periods, transient_periods=transient)
    scale = args.periods / config["scene"]["integration"]["periods"]
    analysis = {name: [int(round(p * scale)) for p in config["analysis"][name]]
                for name in ("window", "energy_window")}
    simulate(Scene.from_dict(scene).replace(integration={"periods": 2, "transient_periods": 1}),
             progress=False)  # compile (or load) the kernels before the clock starts ...
    pelt_l2(np.zeros((4, 5)), 1.0, 1)  # ... and the analysis's change-point search (~0.6 s to load)
    rounds = []
    for r in range(args.rounds):
        rounds.append(one_batch(scene, config, analysis, args.replicas))
        print(f"round {r + 1}: overhead {rounds[-1]['overhead']:.1f}%  (kernel {rounds[-1]['kernel']:.4f} s/run)")
    median = sorted(rounds, key=lambda row: row["overhead"])[len(rounds) // 2]
    print(f"{args.replicas} runs, N = 5, phi = 0.5, f = 50 Hz, Gamma = 20, {args.periods} periods; "
          f"median of {args.rounds} rounds:")
    print(f"kernel          {median['kernel']:.4f} s/run")
    print(f"simulate, rest  {median['simulate_rest']:.4f} s/run  (the run's variables)")
    print(f"analysis        {median['analysis']:.4f} s/run  (the summary)")
    print(f"I/O             {median['io']:.4f} s/run  (checkpoints, batch files)")
    print(f"other           {median['other']:.4f} s/run")
    print(f"batch files: runs {median['runs_MB']:.2f} MB, summaries {median['summaries_MB']:.2f} MB")
    print(f"overhead: {median['overhead']:.1f}%")


def one_batch(scene: dict, config: dict, analysis: dict, replicas: int) -> dict[str, float]:
    """The simulate job's code on a batch of ``replicas`` runs in a scratch folder: seconds per run."""
    from granpipe.batch import replica_batch

    runs = {f"G20_r{r}": {"scene": scene, "replica": r} for r in range(replicas)}
    with tempfile.TemporaryDirectory() as scratch:
        root = Path(scratch)
        start = time.perf_counter()
        t = replica_batch(runs, root / "runs.nc", root / "summaries.nc", config["replicas"], analysis,
                          {"simulation": "bench", "analysis": "bench"}, root / "checkpoints")
        total = time.perf_counter() - start
        sizes = {name: (root / f"{name}.nc").stat().st_size / 1e6 for name in ("runs", "summaries")}
    n = t.simulated
    return {"kernel": t.kernel / n, "simulate_rest": (t.simulate - t.kernel) / n, "analysis": t.analysis / n,
            "io": t.io / n, "other": (total - t.simulate - t.analysis - t.io) / n,
            "runs_MB": sizes["runs"], "summaries_MB": sizes["summaries"],
            "overhead": 100 * (total - t.kernel) / t.kernel}


if __name__ == "__main__":
    main()
