"""One sha256 per scene over every data variable of its run: a quick check that a
kernel edit meant to change no results changes none.

Scenes: event N = 5, phi = 0.5, f = 50 Hz at Gamma 20 and 25 (300 periods);
event N = 10, f = 25 Hz, Gamma 25 (100 periods); event N = 2, Gamma 25 with
episodes and a trajectory (100 periods); verlet N = 5, Gamma 20 (20 periods);
and, for gravity's per-period work, event (100 periods) and verlet (10
periods) at N = 5, Gamma 20 with gravity on.
Run it in two checkouts (PYTHONPATH=<checkout>/src) and compare the lines;
benchmarks/compare_outputs.py is the thorough version (more scenes, the
final state, attributes).

    python benchmarks/kernel_digest.py [--only NAME ...]
"""

import argparse
import hashlib

import numpy as np

from granpipe.scene import Scene
from granpipe.simulate import simulate

SCENES = {
    "event N5 Gamma20": {"drive": {"Gamma": 20.0}, "integration": {"periods": 300}},
    "event N5 Gamma25": {"drive": {"Gamma": 25.0}, "integration": {"periods": 300}},
    "event N10 f25 Gamma25": {"grains": {"N": 10},
                              "drive": {"Gamma": 25.0, "frequency_Hz": 25.0},
                              "integration": {"periods": 100}},
    "event N2 Gamma25 recorded": {"grains": {"N": 2}, "drive": {"Gamma": 25.0},
                                  "integration": {"periods": 100},
                                  "observables": {"episodes": True,
                                                  "trajectory_windows": [[90, 100]],
                                                  "trajectory_interval_s": 2e-5}},
    "verlet N5 Gamma20": {"drive": {"Gamma": 20.0},
                          "integration": {"integrator": "verlet", "periods": 20}},
    # gravity's per-period work (off in the scenes above)
    "event N5 Gamma20 gravity": {"drive": {"Gamma": 20.0}, "effects": {"gravity": True},
                                 "integration": {"periods": 100}},
    "verlet N5 Gamma20 gravity": {"drive": {"Gamma": 20.0}, "effects": {"gravity": True},
                                  "integration": {"integrator": "verlet", "periods": 10}},
}


def digest(ds) -> str:
    """sha256 over every data variable's name, dtype, shape and bytes, in name order."""
    h = hashlib.sha256()
    for name in sorted(ds.data_vars):
        values = np.ascontiguousarray(ds[name].values)
        h.update(f"{name}|{values.dtype}|{values.shape}|".encode())
        h.update(values.tobytes() if values.dtype != object else repr(values.tolist()).encode())
    return h.hexdigest()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--only", nargs="*", help="scene names to run (default: all)")
    args = parser.parse_args()
    for name, sections in SCENES.items():
        if args.only and name not in args.only:
            continue
        ds = simulate(Scene().replace(**sections), progress=False)
        print(f"{name:<28} {len(ds.data_vars):3d} vars  {digest(ds)}", flush=True)


if __name__ == "__main__":
    main()
