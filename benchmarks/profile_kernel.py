"""Where the event kernel's time goes, by part, from a build with cycle-counter probes.

Runs each scene once with the probes of granpipe.kernels.probes compiled in
(GRANPIPE_KERNEL_PROFILE=1; this script sets it for itself, so the kernels
compile afresh into a private cache: about a minute), and prints for each
part of the driver its calls, cycles per call, ns per numerical step and
share of the loop's time, then the counts: steps by the number of closed
contacts, retaken steps, events, and every contact start, taken as a
closed-form pair or integrated, with the reason it was integrated.

The cycle counter runs at a constant rate and keeps counting while the
process waits for a core (on a loaded machine most of the counted cycles
may be other processes' turns, spread over the parts in proportion to
their length), so the parts are given as shares of the loop's cycles, and
as ns per numerical step: that share of the profiled run's CPU time per
step. The probes themselves cost about 20-40 cycles each (several per
step), so the profiled run is slower than the default build (its ns/step is
printed beside the default build's, measured in a child process): compare
the parts' shares, not their sum with bench_points.py.

Scenes (phi = 0.5, 1000 periods, 500 transient, contact_steps 32, energy
and impacts recorded, no episodes, as bench_points.py's points):

    N5-f50-G20    N = 5, f = 50 Hz, Gamma = 20
    N10-f25-G25   N = 10, f = 25 Hz, Gamma = 25

    python benchmarks/profile_kernel.py [--scene N5-f50-G20 ...] [--periods 1000] [--contact-steps 32]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time

SCENES = {"N5-f50-G20": (5, 50.0, 20.0), "N10-f25-G25": (10, 25.0, 25.0)}


def scene_of(n: int, f: float, gamma: float, periods: int, contact_steps: int):
    from granpipe.scene import Scene

    return Scene.from_dict({
        "drive": {"Gamma": gamma, "frequency_Hz": f}, "grains": {"N": n}, "tube": {"phi": 0.5},
        "integration": {"integrator": "event", "contact_steps": contact_steps, "periods": periods,
                        "transient_periods": periods // 2},
        "observables": {"energy": True, "impacts": True, "episodes": False}})


def default_ns_per_step(names: list[str], periods: int, contact_steps: int) -> dict[str, float]:
    """ns/step of the default build (no probes), fastest of 3, in a child process."""
    code = (
        "import sys, time, json\n"
        "sys.path.insert(0, %r)\n"
        "from profile_kernel import SCENES, scene_of\n"
        "from granpipe.simulate import run_kernel\n"
        "from granpipe.kernels import layout as L\n"
        "out = {}\n"
        "for name in %r:\n"
        "    scene = scene_of(*SCENES[name], %d, %d)\n"
        "    run_kernel(scene.replace(integration={'periods': 2, 'transient_periods': 0}), progress=False)\n"
        "    best = None\n"
        "    for _ in range(3):\n"
        "        t0 = time.process_time(); run, _ = run_kernel(scene, progress=False)\n"
        "        dt = time.process_time() - t0; best = dt if best is None else min(best, dt)\n"
        "    out[name] = best / int(run.state.counters[L.SC_STEP]) * 1e9\n"
        "print(json.dumps(out))\n" % (os.path.dirname(os.path.abspath(__file__)), names, periods, contact_steps))
    env = {k: v for k, v in os.environ.items() if k != "GRANPIPE_KERNEL_PROFILE"}
    res = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    import json

    return json.loads(res.stdout.strip().splitlines()[-1])


def profile(name: str, periods: int, contact_steps: int) -> tuple[dict, float, int, int, float]:
    """(totals by slot, cycle-counter rate [1/ns], steps, events, CPU time [s]) of one run."""
    from numba import njit

    from granpipe.kernels import layout as L
    from granpipe.kernels import probes as pr
    from granpipe.simulate import run_kernel

    read_cycles = njit(lambda: pr.tic())
    scene = scene_of(*SCENES[name], periods, contact_steps)
    run_kernel(scene.replace(integration={"periods": 2, "transient_periods": 0}), progress=False)
    read_cycles()
    pr.TOTALS[:] = 0
    wall0, cyc0, cpu0 = time.perf_counter(), read_cycles(), time.process_time()
    run, _ = run_kernel(scene, progress=False)
    wall1, cyc1, cpu1 = time.perf_counter(), read_cycles(), time.process_time()
    rate = (cyc1 - cyc0) / ((wall1 - wall0) * 1e9)
    return (pr.TOTALS.copy(), rate, int(run.state.counters[L.SC_STEP]), int(run.state.counters[L.SC_EVENTS]),
            cpu1 - cpu0)


def report(name: str, totals, rate: float, steps: int, events: int, cpu_s: float, default_ns: float) -> None:
    from granpipe.kernels import probes as pr

    n_parts = pr.N_PARTS
    loop_cycles = totals[pr.P_LOOP]
    cpu_ns_per_cycle = cpu_s * 1e9 / loop_cycles    # the loop's cycles spread over the run's CPU time
    print(f"\n## {name}: {steps} steps, {events} events, profiled run {cpu_s * 1e3:.0f} ms CPU "
          f"({cpu_s / steps * 1e9:.0f} ns/step; default build {default_ns:.0f} ns/step); "
          f"cycle counter {rate:.3f} GHz by the wall clock, {loop_cycles / (cpu_s * 1e9):.2f} counted "
          f"cycles per CPU ns\n")
    print(f"| {'part':<14} | {'calls':>9} | {'cycles/call':>11} | {'ns/step':>7} | {'% of loop':>9} |")
    print(f"|{'-' * 16}|{'-' * 11}|{'-' * 13}|{'-' * 9}|{'-' * 11}|")
    inner = 0
    for p, part in enumerate(pr.PART_NAMES):
        cycles, calls = totals[p], totals[p + n_parts]
        if p != pr.P_LOOP:
            if p != pr.P_PAIR_WINDOW:   # inside "events"
                inner += cycles
        per_call = cycles / calls if calls else 0.0
        print(f"| {part:<14} | {calls:9d} | {per_call:11.0f} | {cycles * cpu_ns_per_cycle / steps:7.1f} | "
              f"{100.0 * cycles / loop_cycles:8.1f}% |")
    rest = loop_cycles - inner
    print(f"| {'loop, rest':<14} | {'':>9} | {'':>11} | {rest * cpu_ns_per_cycle / steps:7.1f} | "
          f"{100.0 * rest / loop_cycles:8.1f}% |")
    print()
    starts = totals[pr.C_EV_START]
    for c, count_name in enumerate(pr.COUNT_NAMES):
        value = totals[pr.C_FIRST + c]
        share = f" ({100.0 * value / starts:.1f}% of starts)" if count_name.startswith("start_") and starts else ""
        print(f"- {count_name}: {value}{share}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scene", action="append", choices=sorted(SCENES))
    parser.add_argument("--periods", type=int, default=1000)
    parser.add_argument("--contact-steps", type=int, default=32)
    args = parser.parse_args()
    names = args.scene or list(SCENES)
    if os.environ.get("GRANPIPE_KERNEL_PROFILE") != "1":
        os.environ["GRANPIPE_KERNEL_PROFILE"] = "1"
        os.execv(sys.executable, [sys.executable] + sys.argv)
    default = default_ns_per_step(names, args.periods, args.contact_steps)
    print(f"event kernel profile: {args.periods} periods, contact_steps {args.contact_steps}, "
          f"phi 0.5, energy and impacts recorded")
    for name in names:
        totals, rate, steps, events, cpu_s = profile(name, args.periods, args.contact_steps)
        report(name, totals, rate, steps, events, cpu_s, default[name])


if __name__ == "__main__":
    main()
