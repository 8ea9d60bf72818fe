"""aggregate_states at the size of the default config's coexistence study (issue 19, item 6).

The study: N = 2..5, Gamma = 5..40 in steps of 1, 8 replicas a point (1,152
replica summaries in 12 batch files of bin width 20), and a sweep up and
down per N with each step seeded from up to 2 states (8 files of 108
summaries). The summaries are copies of one real summary (a short run's,
made here) with their point, replica and origin set, packed and written as
the simulate and continuation jobs write them (granpipe.batchfile); the
timed part is what workflow/scripts/aggregate_states.py does: read the
variables a state table needs from every file, tabulate, write.

    python benchmarks/bench_aggregate_states.py

Prints the files' sizes and the seconds to read, to tabulate and to write.
"""

from __future__ import annotations

import math
import tempfile
import time
from pathlib import Path


def summary_template():
    from granpipe.analysis import summarize_run
    from granpipe.scene import Scene
    from granpipe.simulate import simulate

    scene = Scene.from_dict({"integration": {"periods": 40, "transient_periods": 20}})
    return summarize_run(simulate(scene, progress=False), window=(20, 40), energy_window=(30, 40))


def main() -> None:
    from granpipe import batchfile
    from granpipe.analysis.states import aggregate_states
    from granpipe.datasets import open_rule_inputs, write_netcdf

    template = summary_template()
    gammas = [float(g) for g in range(5, 41)]
    with tempfile.TemporaryDirectory() as scratch:
        root = Path(scratch)
        refs, sweeps, batches = [], [], []
        for n in (2, 3, 4, 5):
            bins: dict[int, dict] = {}
            for gamma in gammas:
                for r in range(8):
                    ds = template.copy()
                    ds.attrs.update(Gamma=gamma, N=n, replica=r, start_origin="replica")
                    bins.setdefault(math.floor(gamma / 20), {})[f"G{gamma:g}_r{r}"] = ds
            for b, runs in bins.items():
                path = root / f"f50_N{n}_phi0.5_b{b:03d}.nc"
                index = {name: {"Gamma": ds.attrs["Gamma"], "replica": ds.attrs["replica"]}
                         for name, ds in runs.items()}
                write_netcdf(batchfile.pack(runs, index, "bench"), path)
                batches.append(path)
                refs += [batchfile.reference(path, name) for name in runs]
            for direction in ("up", "down"):
                runs = {}
                for step, gamma in enumerate(gammas if direction == "up" else gammas[::-1]):
                    for k, origin in enumerate(("continuation", "seed", "seed")):
                        ds = template.copy()
                        ds.attrs.update(Gamma=gamma, N=n, start_origin=origin, direction=direction)
                        runs[f"G{gamma:g}_{k}"] = ds
                path = root / f"sweep_N{n}_{direction}.nc"
                write_netcdf(batchfile.pack(runs, {name: {"Gamma": ds.attrs["Gamma"]} for name, ds in runs.items()},
                                            "bench"), path)
                sweeps.append(path)
        size = sum(p.stat().st_size for p in root.glob("*.nc")) / 1e6
        batchfile._LOADED.clear()
        start = time.perf_counter()
        summaries = open_rule_inputs(refs, views=True)
        for path in sweeps:
            summaries += batchfile.run_views(batchfile.load_batch(path))
        read = time.perf_counter() - start
        start = time.perf_counter()
        states = aggregate_states(summaries, 100)
        table = time.perf_counter() - start
        start = time.perf_counter()
        write_netcdf(states, root / "states.nc")
        written = time.perf_counter() - start
    print(f"{len(refs)} replica summaries in {len(batches)} files, {len(summaries) - len(refs)} "
          f"sweep summaries in {len(sweeps)}; {size:.1f} MB")
    print(f"read {read:.2f} s, tabulate {table:.2f} s, write {written:.2f} s")
    print(f"aggregate_states: {read + table + written:.2f} s")


if __name__ == "__main__":
    main()
