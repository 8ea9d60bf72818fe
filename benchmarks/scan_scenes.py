"""Does any scene hang the kernel? Random scenes, each run under a watchdog.

Scenes are drawn from a fixed seed over the hard corners of the parameter
space (N 1-20, phi 0.05-0.97, Gamma 0-80 and just off round values, f 10-100
Hz, ramp or sign switch, eta_sep 0.5-1, gravity on or off, 16-64 contact
steps), 5 periods each, from the default touching start. A run that has not
returned after --watchdog seconds is a hang: the scan prints its scene and
the stack, and stops (faulthandler). A run that stops with a clear
SimulationError (an overlap beyond the fault limit, no progress) is counted,
not a failure of the scan.

    python benchmarks/scan_scenes.py [--first 0] [--count 160] [--watchdog 300] [--watched]

With ``--watched`` each scene that ran runs again with episodes and a
trajectory (periods 1-4, 10,000 samples a period), and every variable the
unwatched run has must be the same bit for bit (the trajectory's own schedule,
final_next_sample_time and final_trajectory_window, aside): what a scene
records never changes its dynamics. Measured 2026-12-25 (``--count 240
--watched`` and ``--first 1000 --count 240 --watched``): 471 scenes compared,
none differed; the same comparison against a run at Gamma 20.001 instead of
20 names every per-period variable.

Measured 2026-12-24 (160 scenes, about 2 min): 156 ran; 4 stopped with a
SimulationError, all at an overlap beyond the fault limit (Gamma 79-81 at
10 Hz: the fault limit to change, as the message says); none
hung. At 9833cb6, 151 ran and 9 stopped: also 5 touching starts under
gravity without a ramp band that made no progress (fixed in kernels/locate.py
since). At 8abecc5 the kernel hung on such scenes (tests/test_hard_cases.py).

Measured 2026-12-25 (480 scenes, ``--count 480``): 473 ran; 7 stopped with a
SimulationError, all at an overlap beyond the fault limit (Gamma 79-81 at 10
Hz); none hung. Scene 252 (N = 20, phi 0.7, Gamma 39.6, 10 Hz, the hysteresis
at eta_sep 0.5, gravity) is the slowest: 223 s and 37 million events for its 5
periods, the hysteresis chattering (granpipe.scene.Contact; 7 s with the ramp),
which a 90 s watchdog took for a hang: hence the default of 300 s. One scene of
an earlier draw (N = 5, phi 0.7, Gamma 40, 25 Hz, the hysteresis at eta_sep
0.5, gravity, 64 contact steps) stopped on the crawl bound at t = 1.8e-8 s
until kernels/locate.py's fix of that day
(tests/test_hard_cases.py::test_a_falling_chain_that_lands_on_itself_goes_on).

Measured 2026-12-25 (``--first 2000 --count 480 --watched``): 471 ran, none
changed by watching; 9 stopped at an overlap beyond the fault limit (Gamma
39.6-80.8, mostly elastic grains in long tubes at 10-25 Hz); none hung. The
overlaps are the collisions' own: seed 2187 peaks at 5.039% of d at 16 and 64
contact steps and with Verlet at 1e-8 s, its grains meeting at 28.6 m/s, so
the fault's message now says so and no longer sends the user to the step
(tests/test_hard_cases.py). Seed 2388, the same chattering scene as 252, took
222 s, and its watched run as long: each run has a watchdog of its own.
"""

from __future__ import annotations

import argparse
import faulthandler
import json
import time
from collections import Counter

import numpy as np

from granpipe.scene import Scene
from granpipe.simulate import SimulationError, simulate


def random_scene(seed: int) -> dict:
    rng = np.random.default_rng(seed)
    gamma = rng.choice([0, 0.3, 1, 1.5, 2, 2.5, 3, 5, 10, 20, 40, 80]) * rng.choice([1, 1, 0.99, 1.01])
    return {"grains": {"N": int(rng.choice([1, 2, 3, 5, 8, 12, 20]))},
            "tube": {"phi": float(rng.choice([0.05, 0.2, 0.5, 0.7, 0.9, 0.97]))},
            "drive": {"Gamma": float(np.round(gamma, 4)), "frequency_Hz": float(rng.choice([10, 25, 50, 100]))},
            "contact": {"switch": str(rng.choice(["ramp", "hysteresis"])),
                        "eta_sep": float(rng.choice([0.5, 0.9, 1.0]))},
            "effects": {"gravity": bool(rng.random() < 0.5)},
            "integration": {"periods": 5, "contact_steps": int(rng.choice([16, 32, 64]))}}


SCHEDULE = ("final_next_sample_time", "final_trajectory_window")
"""What a trajectory changes of a run: its own schedule, not the dynamics."""


def watched_differences(scene: Scene, unwatched) -> list[str]:
    """The variables of ``unwatched`` (a run of the scene with episodes) that the same
    scene with a trajectory does not reproduce bit for bit."""
    interval_s = 1e-4 / scene.drive.frequency_Hz
    watched = simulate(scene.replace(observables={"trajectory_windows": [[1, 4]], "trajectory_interval_s": interval_s}),
                       progress=False)
    return [name for name in unwatched.data_vars
            if name not in SCHEDULE and not np.array_equal(unwatched[name].values, watched[name].values,
                                                           equal_nan=unwatched[name].dtype.kind == "f")]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--first", type=int, default=0, help="first seed")
    parser.add_argument("--count", type=int, default=160, help="number of scenes")
    parser.add_argument("--watchdog", type=float, default=300.0, help="seconds before a run counts as hung")
    parser.add_argument("--watched", action="store_true",
                        help="also compare each run with the same run watched (a trajectory)")
    args = parser.parse_args()
    outcomes: Counter = Counter()
    for seed in range(args.first, args.first + args.count):
        spec = random_scene(seed)
        faulthandler.dump_traceback_later(args.watchdog, exit=True)
        print(f"scene {seed}: {json.dumps(spec)}", flush=True)
        start = time.perf_counter()
        scene = Scene.from_dict(spec)
        if args.watched:
            scene = scene.replace(observables={"episodes": True})
        try:
            ds = simulate(scene, progress=False)
            outcomes["ran"] += 1
            print(f"  ran, {time.perf_counter() - start:.2f} s, {ds.attrs['kernel_steps']} steps", flush=True)
            if args.watched:   # a watchdog of its own: a chattering scene takes minutes twice
                faulthandler.dump_traceback_later(args.watchdog, exit=True)
                differ = watched_differences(scene, ds)
                outcomes["differ"] += bool(differ)
                print(f"  watched: {', '.join(differ) + ' differ' if differ else 'the same'}", flush=True)
        except SimulationError as err:
            outcomes["stopped"] += 1
            print(f"  stopped, {time.perf_counter() - start:.2f} s: {err}", flush=True)
        faulthandler.cancel_dump_traceback_later()
    watched = f", {outcomes['differ']} changed by watching" if args.watched else ""
    print(f"{args.count} scenes: {outcomes['ran']} ran, {outcomes['stopped']} stopped with an error, none hung"
          + watched)


if __name__ == "__main__":
    main()
