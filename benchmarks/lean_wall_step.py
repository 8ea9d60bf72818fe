"""What would a step cost without the cluster machinery? A lean, scalar step of one
wall contact, against the event driver's ns/step on the same contacts.

Issue 20 asks for <= 120 ns a step; the driver takes about 200-250 ns, and the
profile (benchmarks/profile_kernel.py) finds no hot part. One closed contact
is 80 % of the steps at N = 5, f = 50 Hz and 62 % at N = 10, f = 25 Hz, and
half of N = 5's integrated contacts are wall contacts. This measures the
cheapest step the present method allows for that case: grain 0 against the
left wall (N = 1's only kind of contact), its halo neighbour's gap watched,
written with scalars and no index lists, but with every operation the driver
does for it and the driver's own helpers (contact law, graded step size, the
walls' rotation, RKN4, the event search on the step's cubic with its retake,
end forces, the overlap guard, the energy integrals and a wall-force peak
follower). It runs wall collisions back to back at the default scene's
entry speeds, many times over, and prints ns per step; the driver's figure
comes from the same process, a 1000-period N = 1 run (f = 50 Hz, Gamma 20;
its steps are almost all wall-contact steps, a few flights and events aside).

    python benchmarks/lean_wall_step.py [--collisions 200000] [--speed 0.5]

It is a measurement for the decision that issue 20 names, not a kernel: its
numbers are not checked against the driver's bit for bit.
"""

from __future__ import annotations

import argparse
import math
import time

from granpipe import physics
from granpipe.kernels import contact as law
from granpipe.kernels.compiled import njit
from granpipe.kernels.event import STEPS_PER_PERIOD_MIN, _stepping
from granpipe.kernels.chain import read_chain, read_flags
from granpipe.kernels.layout import PHASE_COMPRESSION, PHASE_OPEN, PHASE_SEPARATION
from granpipe.kernels.locate import EV_END, EV_NONE, NOT_IN_STEP, contact_event
from granpipe.kernels.step import GRADE_ZONE, _grade
from granpipe.kernels.walls import advance, anchor, walls
from granpipe.scene import Scene
from granpipe.simulate import flag_bits, flags_from_scene, kernel_params, simulate


@njit(cache=True, inline="always")
def _force(phase, d, k, eta_sep):
    if d <= 0.0:
        return 0.0, 0.0, 0.0
    root = math.sqrt(d)
    elastic = k * d * root
    return (eta_sep if phase == PHASE_SEPARATION else 1.0) * elastic, elastic, root


@njit(cache=True)
def lean_collisions(chain, stepping, collisions, speed):
    """Wall collisions of grain 0 at approach ``speed`` [m/s], one after another;
    returns (steps, a checksum of the energy integrals)."""
    k, m, g, amp, om = chain.k_wall, chain.mass, chain.gravity, chain.amplitude, chain.omega
    inv_m = 1.0 / m
    r_grain = chain.radius
    inv_steps = stepping.inv_steps
    steps = 0
    total = 0.0
    t = 0.0
    for _ in range(collisions):
        sin_t, cos_t = anchor(t, om, True)
        off, vw, aw = walls(sin_t, cos_t, amp, om)
        x = chain.x_left0 + off + r_grain          # touching the wall, approaching it
        v = vw - speed
        xh = x + chain.diameter + 1e-4              # the halo grain, 0.1 mm away, flying with it
        vh = v
        a = g
        phase = PHASE_COMPRESSION
        entry = speed
        entry_duration = law.elastic_duration(k, m, entry)
        d0, r0 = chain.x_left0 + off + r_grain - x, vw - v
        f0, e0, root0 = 0.0, 0.0, 0.0
        kin = 0.0
        ela = 0.0
        work = 0.0
        diss = 0.0
        peak = 0.0
        while True:
            # the step's size, as step.step_size for one closed contact
            spd = abs(r0)
            scale = entry_duration if spd <= entry else law.elastic_duration(k, m, spd)
            dpos = max(d0, 0.0)
            if dpos > 0.0:
                scale = min(scale, 4.0 / math.sqrt(law.stiffness(k, root0) / m))
            h = scale * inv_steps
            if r0 != 0.0:
                to_zero = dpos / abs(r0)
                if to_zero < GRADE_ZONE * scale:
                    h *= max(stepping.min_fraction, _grade(to_zero / (GRADE_ZONE * scale)))
            h = min(h, stepping.step_max_s)
            event = EV_NONE
            target = phase
            for attempt in range(2):
                # RKN4, as step.rkn4_step for one grain
                xs = x + 0.5 * h * v + 0.125 * h * h * a
                sin_h, _ = advance(sin_t, cos_t, om, 0.5 * h)
                fs, _, _ = _force(phase, chain.x_left0 + amp * sin_h + r_grain - xs, k, chain.eta_sep)
                k2 = fs * inv_m + g
                xs = x + h * v + 0.5 * h * h * k2
                sin1, cos1 = advance(sin_t, cos_t, om, h)
                off1, vw1, aw1 = walls(sin1, cos1, amp, om)
                fs, _, _ = _force(phase, chain.x_left0 + off1 + r_grain - xs, k, chain.eta_sep)
                k3 = fs * inv_m + g
                x1 = x + h * v + h * h / 6.0 * (a + 2.0 * k2)
                v1 = v + h / 6.0 * (a + 4.0 * k2 + k3)
                xh1 = xh + h * vh + 0.5 * h * h * g
                vh1 = vh + h * g
                # the watched contacts' geometry and events (locate.contact_event)
                d1, r1 = chain.x_left0 + off1 + r_grain - x1, vw1 - v1
                if attempt == 1:
                    break
                th, kind, tgt = contact_event(phase, d0, r0, d1, r1, h, True, stepping)
                th_h, kind_h, tgt_h = contact_event(PHASE_OPEN, chain.diameter - (xh - x), v - vh,
                                                    chain.diameter - (xh1 - x1), v1 - vh1, h, True, stepping)
                if th_h < th:
                    th, kind, tgt = th_h, kind_h, tgt_h
                if th > 1.0:
                    break
                event = kind
                target = tgt
                h = th * h
            # the step's end: forces, the overlap guard, energy integrals, the peak follower
            f1, e1, root1 = _force(phase, d1, k, chain.eta_sep)
            a1 = -f1 * inv_m + g
            if d1 > chain.overlap_limit:
                return -1, 0.0
            kin += 0.5 * h * (v * v + v1 * v1 + vh * vh + vh1 * vh1) + h * h / 6.0 * (v * a - v1 * a1
                                                                                        + vh * g - vh1 * g)
            s0 = law.stored_energy_at(e0, dpos)
            s1 = law.stored_energy_at(e1, max(d1, 0.0))
            ela += 0.5 * h * (s0 + s1) + h * h / 12.0 * (e0 * r0 - e1 * r1)
            work += 0.5 * h * (f0 * vw + f1 * vw1) + h * h / 12.0 * (f0 * aw - f1 * aw1)
            if phase == PHASE_SEPARATION:
                diss += law.separation_dissipation(chain.eta_sep, s0, s1)
            if f1 > peak:
                peak = f1
            steps += 1
            t += h
            x, v, a, xh, vh = x1, v1, a1, xh1, vh1
            d0, r0, f0, e0, root0 = d1, r1, f1, e1, root1
            sin_t, cos_t, vw, aw = sin1, cos1, vw1, aw1
            if event == EV_END:
                break
            if event != EV_NONE:
                phase = target
                sin_t, cos_t = anchor(t, om, True)
        total += kin + ela + work + diss + peak * 1e-12
        t += 1e-3                                    # the next collision at another wall phase
    return steps, total


def driver_ns_per_step(periods: int) -> tuple[float, int]:
    """The event driver's CPU ns per step on N = 1 (every step a wall-contact step)."""
    scene = Scene.from_dict({"grains": {"N": 1}, "drive": {"Gamma": 20.0},
                             "integration": {"periods": periods, "transient_periods": periods // 2},
                             "observables": {"episodes": False}})
    simulate(scene.replace(integration={"periods": 5, "transient_periods": 0}), progress=False)   # compile
    best = math.inf
    for _ in range(3):
        start = time.process_time()
        ds = simulate(scene, progress=False)
        best = min(best, time.process_time() - start)
    return best / ds.attrs["kernel_steps"] * 1e9, int(ds.attrs["kernel_steps"])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--collisions", type=int, default=200_000)
    parser.add_argument("--speed", type=float, default=0.5, help="approach speed [m/s]")
    parser.add_argument("--periods", type=int, default=1000, help="periods of the driver's N = 1 run")
    args = parser.parse_args()
    scene = Scene.from_dict({"grains": {"N": 1}, "drive": {"Gamma": 20.0}})
    derived = physics.derive(scene)
    params = kernel_params(scene, derived)
    bits = flag_bits(flags_from_scene(scene, derived))
    chain, stepping = _chain_and_stepping(bits, params)
    lean_collisions(chain, stepping, 10, args.speed)            # compile
    best = math.inf
    for _ in range(3):
        start = time.process_time()
        steps, _ = lean_collisions(chain, stepping, args.collisions, args.speed)
        best = min(best, time.process_time() - start)
    lean = best / steps * 1e9
    driver, driver_steps = driver_ns_per_step(args.periods)
    print(f"lean wall step: {lean:.1f} ns a step ({steps} steps, {steps / args.collisions:.1f} a collision "
          f"at {args.speed:g} m/s)")
    print(f"event driver, N = 1, Gamma 20, {args.periods} periods: {driver:.1f} ns a step ({driver_steps} steps)")
    print(f"ratio lean / driver: {lean / driver:.3f}")


@njit(cache=True)
def _chain_and_stepping(bits, params):
    chain = read_chain(params, read_flags(bits))
    return chain, _stepping(chain)


if __name__ == "__main__":
    main()
