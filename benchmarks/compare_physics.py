"""Are this checkout's physics observables those of another commit? Statistics over replicas.

A kernel change that alters results at round-off level makes chaotic runs
diverge, so single trajectories cannot be compared. This script compares
what the figures draw instead, over replicas: for each Gamma it runs
``--replicas`` starts (granpipe.starts.replica_scene; replica 0 the paper's
touching start), summarises each run (granpipe.analysis.summarize_run) and
prints, per version, how many runs end in each state (final_state_n_resonant;
-1: still in its transient) and, per state, the mean and the standard error
over runs of final_state_E_t_over_N2 and of the impact phase lag at each wall
(final_state_impact_phase_lag). ``z`` is the difference of the means in
units of their combined standard error (|z| of 2-3 happens by chance among
many comparisons; a real change of the physics shows as many large z or
different fractions). It also prints the single-collision errors of
granpipe.accuracy.collision_ladder at contact_steps 32 and 128 for both.

Both versions run in child processes, each with its checkout's ``src`` first
on PYTHONPATH (the other commit in a temporary worktree, benchmarks/checkout.py).

    python benchmarks/compare_physics.py [--against perf] [--N 5] [--frequency 50]
        [--Gamma 17 20 25] [--replicas 8] [--contact-steps 128] [--periods 1000]
        [--other-contact-steps K] [--save FILE]

With ``--against HEAD --other-contact-steps 128 --contact-steps 32`` it
compares two accuracy settings of this checkout instead, and with
``--against HEAD --other-seed 7`` it is a control: the same code from other
starts, which shows how far the statistics scatter when nothing changed.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np

from checkout import ROOT, imported_from, start_worker, worktree

SEED = 2026
"""The replicas' seed (granpipe.starts.replica_scene); --other-seed draws the other's starts elsewhere."""
LADDER_STEPS = (32, 128)
LADDER_CASES = (("wall", 1.0, 0.0), ("wall", 1.0, 0.5), ("grain", 1.0, 0.0))


def measure(args: argparse.Namespace) -> dict:
    """Per Gamma, each replica's final state, E_t / N^2 and phase lags; the collision ladder."""
    from granpipe.accuracy import collision_ladder
    from granpipe.analysis import summarize_run
    from granpipe.scene import Scene
    from granpipe.simulate import simulate
    from granpipe.starts import replica_scene

    runs = {}
    for gamma in args.Gamma:
        base = Scene.from_dict({
            "drive": {"Gamma": gamma, "frequency_Hz": args.frequency}, "grains": {"N": args.N},
            "tube": {"phi": 0.5},
            "integration": {"integrator": "event", "contact_steps": args.contact_steps, "periods": args.periods,
                            "transient_periods": args.periods // 2},
            "observables": {"episodes": False}})
        rows = []
        for r in range(args.replicas):
            summary = summarize_run(simulate(replica_scene(base, args.seed, r), progress=False),
                                    window=(args.periods // 2, args.periods),
                                    energy_window=(args.periods * 9 // 10, args.periods))
            rows.append({"n": int(summary["final_state_n_resonant"]),
                         "E_t_over_N2": float(summary["final_state_E_t_over_N2"]),
                         "phase_lag": [float(p) for p in summary["final_state_impact_phase_lag"].values]})
        runs[str(gamma)] = rows
    ladder = collision_ladder([], LADDER_STEPS, LADDER_CASES)
    errors = {name: ladder[name].values.tolist() for name in
              ("collision_duration_error", "collision_restitution_error", "collision_overlap_error")}
    return {"runs": runs, "ladder": errors}


def _mean_and_error(values: list[float]) -> tuple[float, float]:
    a = np.array([v for v in values if math.isfinite(v)])
    if a.size == 0:
        return math.nan, math.nan
    return float(a.mean()), float(a.std(ddof=1) / math.sqrt(a.size)) if a.size > 1 else math.nan


def _z(a: tuple[float, float], b: tuple[float, float]) -> str:
    err = math.hypot(a[1], b[1])
    return f"{(b[0] - a[0]) / err:+.1f}" if err > 0 and math.isfinite(err) else "  -"


def report(other: dict, this: dict, against: str) -> None:
    for gamma, rows_other in other["runs"].items():
        rows_this = this["runs"][gamma]
        states = sorted({r["n"] for r in rows_other} | {r["n"] for r in rows_this})
        print(f"Gamma {gamma}: runs ending in state n ({against} / this)")
        for n in states:
            a = [r for r in rows_other if r["n"] == n]
            b = [r for r in rows_this if r["n"] == n]
            line = f"  n = {n:2d}: {len(a):2d} / {len(b):2d}"
            ea = _mean_and_error([r["E_t_over_N2"] for r in a])
            eb = _mean_and_error([r["E_t_over_N2"] for r in b])
            line += f"   E_t/N^2 [J] {ea[0]:.4e} +- {ea[1]:.1e} / {eb[0]:.4e} +- {eb[1]:.1e} (z {_z(ea, eb)})"
            for wall, name in enumerate(("left", "right")):
                pa = _mean_and_error([r["phase_lag"][wall] for r in a])
                pb = _mean_and_error([r["phase_lag"][wall] for r in b])
                line += f"   lag {name} {pa[0]:.4f} / {pb[0]:.4f} (z {_z(pa, pb)})"
            print(line)
    print(f"single collisions, relative errors ({against} / this):")
    for name, values in this["ladder"].items():
        for i, steps in enumerate(LADDER_STEPS):
            for j, case in enumerate(LADDER_CASES):
                print(f"  {name} contact_steps {steps} {case[0]} {case[1]:g} m/s wall {case[2]:g} m/s: "
                      f"{other['ladder'][name][i][j]:.3e} / {values[i][j]:.3e}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--against", default="main", help="commit to compare with (default: main)")
    parser.add_argument("--N", type=int, default=5)
    parser.add_argument("--frequency", type=float, default=50.0, help="drive frequency [Hz]")
    parser.add_argument("--Gamma", type=float, nargs="+", default=[17.0, 20.0, 25.0])
    parser.add_argument("--replicas", type=int, default=8)
    parser.add_argument("--contact-steps", type=int, default=128)
    parser.add_argument("--periods", type=int, default=1000)
    parser.add_argument("--other-contact-steps", type=int, help="the other commit's (default: --contact-steps)")
    parser.add_argument("--seed", type=int, default=SEED, help=argparse.SUPPRESS)
    parser.add_argument("--other-seed", type=int, default=SEED,
                        help="the other's replica seed: a control, same physics from other starts")
    parser.add_argument("--save", help="write both versions' per-run values to this JSON file")
    parser.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    parser.add_argument("--expect-src", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.worker:
        imported_from(args.expect_src)
        print(json.dumps(measure(args)))
        return

    def child_args(steps: int, seed: int) -> list[str]:
        return (["--seed", str(seed), "--N", str(args.N), "--frequency", str(args.frequency), "--replicas", str(args.replicas),
                 "--contact-steps", str(steps), "--periods", str(args.periods), "--Gamma"]
                + [str(g) for g in args.Gamma])

    other_steps = args.other_contact_steps or args.contact_steps
    script = Path(__file__).resolve()
    with worktree(args.against) as tree:
        # both at once: each is one process, and they share the machine's load alike
        procs = [start_worker(script, tree / "src", child_args(other_steps, args.other_seed)),
                 start_worker(script, ROOT / "src", child_args(args.contact_steps, SEED))]
        outputs = [json.loads(proc.communicate()[0]) for proc in procs]
        if any(proc.returncode for proc in procs):
            raise SystemExit("a worker failed")
    if args.save:
        Path(args.save).write_text(json.dumps({"other": outputs[0], "this": outputs[1]}))
    print(f"N = {args.N}, f = {args.frequency:g} Hz, phi = 0.5, contact_steps {other_steps} ({args.against}) / "
          f"{args.contact_steps} (this), {args.periods} periods, {args.replicas} replicas (seed {args.other_seed} / {SEED})")
    report(outputs[0], outputs[1], args.against)


if __name__ == "__main__":
    main()
