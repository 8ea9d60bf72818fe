"""Time the event integrator against the fixed-step reference on one scene, in one process.

Scene: N = 5, phi = 0.5, f = 50 Hz, Gamma = 20 (the defaults), 1000 periods for
the event integrator. The Verlet reference (dt = 1e-8 s) runs fewer periods
(``--reference-periods``, default 50) and its time is scaled to 1000 periods:
its cost per period is the same in every state, 10^6 steps of equal work.
Both are compiled by a short warm-up run first, so only integration is timed,
and each runs ``--repeats`` times (default 3): the fastest run counts. Times
are this process's CPU time, not wall time: on a shared machine the wall
clock also counts the other processes' turns (measured on 2 loaded cores: the
same event run 0.28 to 0.74 s by wall clock). CPU time still slows where
other processes share the core's caches, so compare two versions by runs
interleaved on one machine.

Prints the time per 1000 periods of each, the event integrator's time per
contact episode, and as the last line ``speedup: <ratio>``.

    python benchmarks/bench_integrators.py [--periods 1000] [--reference-periods 50] [--repeats 3]
"""

from __future__ import annotations

import argparse
import time

from granpipe.kernels import layout as L
from granpipe.scene import Scene
from granpipe.simulate import run_kernel


def timed(scene: Scene, repeats: int) -> tuple[float, int, int]:
    """CPU time [s] (the fastest of ``repeats`` runs), contact episodes and
    numerical steps of a run, after a compiling warm-up."""
    run_kernel(scene.replace(integration={"periods": 2, "duration_s": None}), progress=False)
    times = []
    for _ in range(repeats):
        start = time.process_time()
        run, _ = run_kernel(scene, progress=False)
        times.append(time.process_time() - start)
    return min(times), int(run.recordings.counts[L.RC_EPISODES]), int(run.state.counters[L.SC_STEP])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--periods", type=int, default=1000)
    parser.add_argument("--reference-periods", type=int, default=50)
    parser.add_argument("--repeats", type=int, default=3, help="runs of each, the fastest counts")
    parser.add_argument("--contact-steps", type=int, default=None,
                        help="event integrator's integration.contact_steps (default: the scene's)")
    args = parser.parse_args()
    base = Scene.from_dict({"drive": {"Gamma": 20.0}, "tube": {"phi": 0.5}, "grains": {"N": 5}})
    event_integ = {"integrator": "event", "periods": args.periods, "transient_periods": 0}
    if args.contact_steps is not None:
        event_integ["contact_steps"] = args.contact_steps
    event = base.replace(integration=event_integ)
    reference = base.replace(integration={"integrator": "verlet", "dt_s": 1e-8,
                                          "periods": args.reference_periods, "transient_periods": 0})
    ev_s, ev_contacts, ev_steps = timed(event, args.repeats)
    ref_s, _, _ = timed(reference, args.repeats)
    ev_1000 = ev_s * 1000 / args.periods
    ref_1000 = ref_s * 1000 / args.reference_periods
    print(f"event  (contact_steps {event.integration.contact_steps}): {args.periods} periods in "
          f"{ev_s * 1e3:.1f} ms, {ev_contacts} contacts, {ev_steps} numerical steps")
    print(f"verlet (dt 1e-8 s): {args.reference_periods} periods in {ref_s:.2f} s, "
          f"scaled to 1000 periods")
    print(f"time per 1000 periods: event {ev_1000 * 1e3:.1f} ms, verlet {ref_1000:.1f} s")
    print(f"event time per contact: {ev_s / max(ev_contacts, 1) * 1e6:.2f} us")
    print(f"speedup: {ref_1000 / ev_1000:.0f}")


if __name__ == "__main__":
    main()
