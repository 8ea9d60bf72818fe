"""What recordings cost: the reference kernel with energy-only against full recording.

Each variant is compiled separately (compile-time flags), warmed up on one
period, then timed on the same scene in this process (CPU time, the fastest
of ``--repeats`` runs; see bench_integrators.py). Prints ns per step for
each variant, their ratio, and the contact fraction (share of time in which
at least one contact is closed) at the paper's point.

    python benchmarks/bench_recording.py [--periods 5] [--gamma 20] [--repeats 3]
"""

import argparse
import time

import numpy as np

from granpipe.kernels import layout as L
from granpipe.scene import Scene
from granpipe.simulate import run_kernel, simulate, to_dataset

VARIANTS = {
    "energy only": {"energy": True, "impacts": False, "episodes": False},
    "impacts only": {"energy": False, "impacts": True, "episodes": False},
    "full (energy, impacts, episodes, trajectory)": {
        "energy": True, "impacts": True, "episodes": True, "trajectory_interval_s": 1e-5},
}


def contact_fraction(ds) -> float:
    """Fraction of the run's time covered by the union of all contact episodes."""
    start, end = ds.episode_start.values, ds.episode_end.values
    order = np.argsort(start)
    covered, reach = 0.0, -np.inf
    for s, e in zip(start[order], end[order]):
        if s > reach:
            covered += e - s
            reach = e
        elif e > reach:
            covered += e - reach
            reach = e
    return covered / (ds.sizes["period"] / ds.attrs["f"])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--periods", type=int, default=5)
    parser.add_argument("--gamma", type=float, default=20.0)
    parser.add_argument("--repeats", type=int, default=3, help="runs of each, the fastest counts")
    args = parser.parse_args()
    timings = {}
    for name, observables in VARIANTS.items():
        obs = dict(observables)
        def scene(periods):
            windows = [[0, periods]] if "trajectory_interval_s" in obs else []
            return Scene.from_dict({"drive": {"Gamma": args.gamma},
                                    "integration": {"integrator": "verlet", "periods": periods},
                                    "observables": {**obs, "trajectory_windows": windows}})
        simulate(scene(1))  # compile or load this variant
        cpu_s = []
        for _ in range(args.repeats):
            start = time.process_time()
            run, wall_s = run_kernel(scene(args.periods), progress=False)
            cpu_s.append(time.process_time() - start)
        timings[name] = min(cpu_s) / run.state.counters[L.SC_STEP] * 1e9
        ds = to_dataset(scene(args.periods), run, wall_s)
        print(f"{name:<48} {timings[name]:7.1f} ns/step")
        if "episode_start" in ds:
            print(f"contact fraction at Gamma={args.gamma:g}: {contact_fraction(ds):.4f}")
    full = timings["full (energy, impacts, episodes, trajectory)"]
    print(f"full / energy-only: {full / timings['energy only']:.2f}")


if __name__ == "__main__":
    main()
