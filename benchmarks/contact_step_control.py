"""Issue 20 / goal 6: error-controlled steps for the event integrator's contacts?

Standalone measurement (no project code is changed). Single collisions under
the damped Hertz law of SPEC section 2 with the exact sign switch (eta = 1
while the overlap grows, eta_sep = 0.9 while it shrinks), as `granpipe
collide` runs them, integrated by:

* fixed   : the project's scheme, reproduced from kernels/step.py and
            kernels/event.py: RKN4 (3 force evaluations a step), h = tau /
            contact_steps, capped by 4 / omega_local, graded as
            (time to zero / (0.1 tau))^(5/8) near the ends, floor
            contact_steps^-0.6; switch and end located on the step's cubic
            Hermite and the step retaken to the event.
* law     : the same with other grading zones / powers (a step law in the
            overlap, deterministic, memoryless).
* fsal    : RKN4 with an embedded estimate from the FSAL end acceleration,
            err = h/6 |a(x_stage_end) - a(x1)| (an O(h^4) velocity error), I
            controller, 3 evaluations per trial step.
* double  : RKN4 step doubling (two half steps against one full), err =
            |y_half - y_full| / 15, 8 evaluations per 2 half steps.
* RK45, DOP853 : scipy's embedded pairs on the overlap ODE, events on their
            dense output (nfev as scipy counts it).

Error norm of the adaptive variants: per contact, the overlap error over the
closed-form delta_max at the entry speed and the rate error over the entry
speed (what a kernel knows at a contact's start). Errors reported: relative
errors of the duration, the velocity restitution and the peak overlap,
against the closed form (no external acceleration) or a 4096-step fixed
reference (20 g cases), worst over the three and the cases.

Run: python benchmarks/contact_step_control.py [--quick] [--json rows.json]   (about 40 s; needs scipy, which the test extras bring)
"""
import json
import math
import sys
import time

import numpy as np
from scipy.integrate import solve_ivp

from granpipe import physics
from granpipe.kernels.locate import first_crossing   # the kernel's own root search

# ---------------------------------------------------------------- material
D = 5.0e-3
R = D / 2
RHO = 7800.0
E_MOD = 1.0e10
NU = 0.3
ETA = 0.9
G = 9.81
MASS = physics.grain_mass_kg(D, RHO)
Y = physics.plane_strain_modulus_Pa(E_MOD, NU)
K_WALL = physics.hertz_stiffness(Y, Y, R, math.inf)
K_GRAIN = physics.hertz_stiffness(Y, Y, R, R)

COMP, SEP = 1, 2
SWITCH, END, NONE = 1, 2, 0


class Case:
    """One collision: a grain against the left wall (moving at uw, accelerating at aw
    towards the grain) or two grains; approach speed u [m/s]."""

    def __init__(self, name, kind, u, uw=0.0, aw=0.0):
        self.name, self.kind, self.u, self.uw, self.aw = name, kind, u, uw, aw
        self.k, self.mu = (K_WALL, MASS) if kind == "wall" else (K_GRAIN, MASS / 2)
        self.dmax = physics.peak_overlap_m(self.k, self.mu, u)
        self.tau_el = physics.elastic_duration_s(self.k, self.mu, u)
        self.closed = aw == 0.0
        self.dur_cf = physics.contact_duration_s(self.k, self.mu, u, ETA)
        self.rest_cf = math.sqrt(ETA)

    def init(self):
        if self.kind == "wall":
            return np.array([R]), np.array([self.uw - self.u])
        L = 0.1
        return np.array([L / 2 - R, L / 2 + R]), np.array([self.u / 2, -self.u / 2])

    def geom(self, t, x, v):
        if self.kind == "wall":
            xw = self.uw * t + 0.5 * self.aw * t * t
            return xw + R - x[0], self.uw + self.aw * t - v[0]
        return D - (x[1] - x[0]), v[0] - v[1]

    def acc(self, t, x, eta):
        d, _ = self.geom(t, x, x)  # the overlap only (the rate is unused)
        f = eta * self.k * d * math.sqrt(d) if d > 0.0 else 0.0
        if self.kind == "wall":
            return np.array([f / MASS])
        return np.array([-f / MASS, f / MASS])

    # relative-coordinate ODE (scipy variants): y = (delta, rate)
    def rel_rhs(self, eta):
        k, mu, aw = self.k, self.mu, self.aw

        def f(t, y):
            d = y[0]
            return [y[1], aw - (eta * k * d * math.sqrt(d) / mu if d > 0.0 else 0.0)]
        return f


def rkn4(case, t, x, v, a0, h, eta):
    """The project's RKN4 step (kernels/step.py rkn4_step): 2 new force evaluations."""
    xs = x + 0.5 * h * v + 0.125 * h * h * a0
    k2 = case.acc(t + 0.5 * h, xs, eta)
    xs = x + h * v + 0.5 * h * h * k2
    k3 = case.acc(t + h, xs, eta)
    return x + h * v + h * h / 6.0 * (a0 + 2.0 * k2), v + h / 6.0 * (a0 + 4.0 * k2 + k3), k3


# ---------------------------------------------------------------- event location (kernels/locate.py first_crossing)
def contact_event(phase, d0, r0, d1, r1, h):
    """(th, kind) of the first switch (compression) or end (separation) in a step."""
    b1 = h * r0
    b2 = -3.0 * d0 - 2.0 * h * r0 + 3.0 * d1 - h * r1
    b3 = 2.0 * d0 + h * r0 - 2.0 * d1 + h * r1
    if phase == COMP:
        if r0 <= 0.0:
            return 0.0, SWITCH
        if r1 < 0.0 or b3 > 0.0:
            return first_crossing(b1, 2.0 * b2, 3.0 * b3, 0.0, False), SWITCH
        return 2.0, NONE
    if d0 <= 0.0:
        return 0.0, END
    if d1 <= 0.0 or (r0 < 0.0 and r1 > 0.0):
        return first_crossing(d0, b1, b2, b3, False), END
    return 2.0, NONE


# ---------------------------------------------------------------- step proposals
def retake_rkn4(self, case, t, x, v, a, h, eta):
    x1, v1, _ = rkn4(case, t, x, v, a, h, eta)
    return x1, v1, 2


class ProjectLaw:
    """kernels/step.py step_size, with the grading's zone, power and floor as parameters."""
    retake = retake_rkn4

    def __init__(self, steps, zone=0.1, power=0.625, floor_exp=0.6, local_cap=True):
        self.steps, self.zone, self.power = steps, zone, power
        self.floor = steps ** -floor_exp
        self.local_cap = local_cap

    def start(self, case):
        self.scale_entry = physics.elastic_duration_s(case.k, case.mu, case.u)

    def substeps(self, case, t, x, v, a, eta, phase):
        h = self.size(case, t, x, v)
        x1, v1, n = self.retake(case, t, x, v, a, h, eta)
        return [(h, x1, v1, None)], n

    def size(self, case, t, x, v):
        d, r = case.geom(t, x, v)
        speed = abs(r)
        scale = self.scale_entry if speed <= case.u else physics.elastic_duration_s(case.k, case.mu, speed)
        dpos = max(d, 0.0)
        if dpos > 0.0 and self.local_cap:
            scale = min(scale, 4.0 / math.sqrt(1.5 * case.k * math.sqrt(dpos) / case.mu))
        h = scale / self.steps
        if r != 0.0:
            to_zero = dpos / speed
            if to_zero < self.zone * scale:
                h *= max(self.floor, (to_zero / (self.zone * scale)) ** self.power)
        return h


def _dop853_tableau():
    from scipy.integrate._ivp import dop853_coefficients as dc
    return dc.A[:12, :12], dc.B, dc.C[:12]


class Dop853Fixed(ProjectLaw):
    """Not error control: the project's memoryless step law with DOP853's 8th-order
    12-stage formula (11 new evaluations a step, the end's the 12th), to see what order
    buys. Retakes with itself."""

    def __init__(self, steps, newton=0, **kw):
        super().__init__(steps, **kw)
        self.newton = newton
        self.A, self.B, self.C = _dop853_tableau()

    def retake(self, case, t, x, v, a, h, eta):
        kx, kv = [v], [a]
        for s_ in range(1, 12):
            xs = x + h * sum(self.A[s_, j] * kx[j] for j in range(s_))
            vs = v + h * sum(self.A[s_, j] * kv[j] for j in range(s_))
            kx.append(vs)
            kv.append(case.acc(t + self.C[s_] * h, xs, eta))
        return (x + h * sum(self.B[j] * kx[j] for j in range(12)),
                v + h * sum(self.B[j] * kv[j] for j in range(12)), 11)


class Controller:
    """Elementary (I) controller on a per-contact error norm; deterministic."""
    retake = retake_rkn4

    def __init__(self, tol, order, h0_frac=1e-3, fac_max=4.0, fac_min=0.2, safety=0.9):
        self.tol, self.expo = tol, 1.0 / order
        self.h0_frac, self.fac_max, self.fac_min, self.safety = h0_frac, fac_max, fac_min, safety
        self.rejects = 0

    def start(self, case):
        self.h = self.h0_frac * case.tau_el
        self.rejects = 0

    def norm(self, case, t, xa, va, xb, vb):
        da, ra = case.geom(t, xa, va)
        db, rb = case.geom(t, xb, vb)
        return max(abs(da - db) / case.dmax, abs(ra - rb) / case.u)

    def factor(self, err):
        if err == 0.0:
            return self.fac_max
        return min(self.fac_max, max(self.fac_min, self.safety * (self.tol / err) ** self.expo))


class Fsal(Controller):
    """RKN4 with the FSAL embedded estimate h/6 (a(stage end) - a(x1)) of the velocity."""

    def __init__(self, tol, **kw):
        super().__init__(tol, 4.0, **kw)

    def substeps(self, case, t, x, v, a, eta, phase):
        ev = 0
        while True:
            h = self.h
            x1, v1, k3 = rkn4(case, t, x, v, a, h, eta)
            a1 = case.acc(t + h, x1, eta)
            ev += 3
            # the velocity estimate h/6 (k3 - a1) as an error of (delta, rate)
            err = self.norm(case, t + h, x1, v1, x1, v1 + h / 6.0 * (k3 - a1))
            fac = self.factor(err)
            if err <= self.tol:
                self.h = h * fac
                return [(h, x1, v1, a1)], ev
            self.rejects += 1
            self.h = h * fac


class Doubling(Controller):
    """RKN4 step doubling: two half steps against one full step; the half steps kept."""

    def __init__(self, tol, extrapolate=False, **kw):
        super().__init__(tol, 5.0, **kw)
        self.extrapolate = extrapolate

    def substeps(self, case, t, x, v, a, eta, phase):
        ev = 0
        while True:
            H = self.h
            hh = 0.5 * H
            xa, va, _ = rkn4(case, t, x, v, a, hh, eta)
            aa = case.acc(t + hh, xa, eta)
            xb, vb, _ = rkn4(case, t + hh, xa, va, aa, hh, eta)
            xf, vf, _ = rkn4(case, t, x, v, a, H, eta)
            ev += 6
            err = self.norm(case, t + H, xb, vb, xf, vf) / 15.0
            fac = self.factor(err)
            if err <= self.tol:
                self.h = H * fac
                if self.extrapolate:
                    xb = xb + (xb - xf) / 15.0
                    vb = vb + (vb - vf) / 15.0
                    self.h = min(self.h, H * self.fac_max)
                ab = case.acc(t + H, xb, eta)
                ev += 1
                return [(hh, xa, va, aa), (hh, xb, vb, ab)], ev
            ev += 0
            self.rejects += 1
            self.h = H * fac


# ---------------------------------------------------------------- the event-driven driver
def collide(case, method, max_steps=200000):
    """One collision as the event kernel runs it: (duration, restitution, peak overlap,
    force evaluations, steps)."""
    t = 0.0
    x, v = case.init()
    phase = COMP
    eta = 1.0
    a = case.acc(t, x, eta)
    ev = 2          # the period's restart and the start event's restart (event.py)
    steps = 0
    dmax = 0.0
    method.start(case)
    u0 = case.geom(t, x, v)[1]
    while steps < max_steps:
        subs, n = method.substeps(case, t, x, v, a, eta, phase)
        ev += n
        for (h, x1, v1, a1) in subs:
            d0, r0 = case.geom(t, x, v)
            d1, r1 = case.geom(t + h, x1, v1)
            th, kind = contact_event(phase, d0, r0, d1, r1, h)
            if th <= 1.0:
                # retake to the event (one more RKN4 step, as event.py does)
                h = th * h
                x1, v1, n_re = method.retake(case, t, x, v, a, h, eta)
                ev += n_re
                a1 = None
                for _ in range(getattr(method, "newton", 0)):
                    # Newton retakes on the event's function (overlap: slope the rate;
                    # rate: slope the closing acceleration, from the end's force)
                    d1, r1 = case.geom(t + h, x1, v1)
                    if kind == END:
                        f_, df_ = d1, r1
                    else:
                        a1 = case.acc(t + h, x1, eta)
                        ev += 1
                        f_, df_ = r1, case.geom(t + h, a1 * 0.0, a1)[1] + case.aw * (case.kind == "wall")
                    if df_ == 0.0 or abs(f_) <= 1e-15 * (case.dmax if kind == END else case.u):
                        break
                    h = h - f_ / df_
                    x1, v1, n_re = method.retake(case, t, x, v, a, h, eta)
                    ev += n_re
                    a1 = None
            if a1 is None:
                a1 = case.acc(t + h, x1, eta)
                ev += 1
            t += h
            x, v, a = x1, v1, a1
            steps += 1
            d, r = case.geom(t, x, v)
            dmax = max(dmax, d)
            if th <= 1.0:
                if kind == SWITCH:
                    phase, eta = SEP, ETA
                    a = case.acc(t, x, eta)
                    ev += 1
                    break
                if kind == END:
                    return t, -r / u0, dmax, ev, steps
                break
    raise RuntimeError("no end")


def scipy_collide(case, method, tol):
    """The same collision with scipy's embedded pair on (delta, rate), events on its
    dense output; the switch restarts the solver (as a kernel would at the event)."""
    atol = [tol * case.dmax, tol * case.u]
    nfev = 0
    ev_rate = lambda t, y: y[1]
    ev_rate.terminal, ev_rate.direction = True, -1
    s1 = solve_ivp(case.rel_rhs(1.0), (0.0, 10 * case.tau_el), [0.0, case.u], method=method,
                   rtol=tol, atol=atol, events=ev_rate)
    nfev += s1.nfev
    t1 = s1.t_events[0][0]
    y1 = s1.y_events[0][0]
    ev_end = lambda t, y: y[0]
    ev_end.terminal, ev_end.direction = True, -1
    # start just after the peak; the end event must not fire at delta > 0
    s2 = solve_ivp(case.rel_rhs(ETA), (t1, t1 + 10 * case.tau_el), [y1[0], y1[1]], method=method,
                   rtol=tol, atol=atol, events=ev_end)
    nfev += s2.nfev
    t2 = s2.t_events[0][0]
    y2 = s2.y_events[0][0]
    return t2, -y2[1] / case.u, y1[0], nfev, len(s1.t) + len(s2.t) - 2


CASES = [
    Case("wall static 1 m/s", "wall", 1.0),
    Case("wall moving 0.5 m/s", "wall", 1.0, uw=0.5),
    Case("grain-grain 1 m/s", "grain", 1.0),
    Case("wall 1 m/s, 20 g", "wall", 1.0, aw=20 * G),
    Case("wall 0.1 m/s, 20 g", "wall", 0.1, aw=20 * G),
]


def references():
    """Fine fixed-step references (4096 steps; checked against DOP853 at rtol 1e-13)."""
    refs = {}
    for c in CASES:
        dur, rest, dm, _, _ = collide(c, ProjectLaw(4096))
        sd, sr, sdm, _, _ = scipy_collide(c, "DOP853", 1e-13)
        refs[c.name] = (dur, rest, dm)
        if c.closed:
            print(f"# ref {c.name}: 4096-step vs closed form: dur {abs(dur / c.dur_cf - 1):.1e} "
                  f"rest {abs(rest / c.rest_cf - 1):.1e} overlap {abs(dm / c.dmax - 1):.1e}", flush=True)
        print(f"# ref {c.name}: 4096-step vs DOP853 1e-13: dur {abs(dur / sd - 1):.1e} "
              f"rest {abs(rest / sr - 1):.1e} overlap {abs(dm / sdm - 1):.1e}", flush=True)
    return refs


def errors(case, result, refs):
    dur, rest, dm = result[:3]
    if case.closed:
        ref = (case.dur_cf, case.rest_cf, case.dmax)
    else:
        ref = refs[case.name]
    return [abs(dur / ref[0] - 1), abs(rest / ref[1] - 1), abs(dm / ref[2] - 1)]


def measure(label, setting, make, refs, cases=CASES, scipy_method=None):
    row = {"method": label, "setting": setting, "cases": {}}
    worst, worst_main, evs, evs_main = 0.0, 0.0, [], []
    for c in cases:
        res = scipy_collide(c, scipy_method, setting) if scipy_method else collide(c, make())
        err = errors(c, res, refs)
        row["cases"][c.name] = {"dur": err[0], "rest": err[1], "overlap": err[2], "evals": res[3],
                                "steps": res[4]}
        worst = max(worst, max(err))
        evs.append(res[3])
        if c.u == 1.0:
            worst_main = max(worst_main, max(err))
            evs_main.append(res[3])
    row["worst"] = worst
    row["worst_1ms"] = worst_main          # the four 1 m/s cases the brief asks for
    row["evals_mean"] = float(np.mean(evs))
    row["evals_max"] = int(max(evs))
    row["evals_mean_1ms"] = float(np.mean(evs_main))
    print(f"{label:9s} {str(setting):>24s}  evals/contact {row['evals_mean_1ms']:6.1f} (max {max(evs_main):4d}) "
          f" worst(1 m/s) {worst_main:8.2e}  worst(all) {worst:8.2e}  evals 0.1 m/s {evs[-1]}", flush=True)
    return row


def main():
    quick = "--quick" in sys.argv
    out = sys.argv[sys.argv.index("--json") + 1] if "--json" in sys.argv else None
    t0 = time.time()
    refs = references()
    rows = []
    for cs in [16, 24, 32, 48, 64, 96, 128]:
        rows.append(measure("fixed", cs, lambda cs=cs: ProjectLaw(cs), refs))
    # step laws in the overlap: the grading's zone and power
    for zone, power in [(0.05, 0.625), (0.2, 0.625), (0.3, 0.625), (0.1, 0.5), (0.1, 0.75), (0.2, 0.75),
                        (0.3, 0.75), (0.3, 0.875)]:
        for cs in [16, 24, 32, 64]:
            rows.append(measure("law", f"cs={cs} z={zone} p={power}",
                                lambda cs=cs, z=zone, p=power: ProjectLaw(cs, zone=z, power=p), refs))
    tols = [1e-7, 1e-8, 1e-9, 1e-10, 1e-11, 1e-12] if quick else \
        [3e-7, 1e-7, 3e-8, 1e-8, 3e-9, 1e-9, 3e-10, 1e-10, 3e-11, 1e-11, 3e-12, 1e-12, 3e-13]
    for tol in tols:
        rows.append(measure("fsal", tol, lambda tol=tol: Fsal(tol), refs))
    for tol in tols:
        rows.append(measure("double", tol, lambda tol=tol: Doubling(tol), refs))
    for tol in tols:
        rows.append(measure("double-x", tol, lambda tol=tol: Doubling(tol, extrapolate=True), refs))
    for power in [0.625, 0.75, 0.875]:
        for cs in [4, 6, 8, 12, 16, 24]:
            rows.append(measure("dop853-fixed", f"cs={cs} p={power}",
                                lambda cs=cs, p=power: Dop853Fixed(cs, power=p), refs))
            rows.append(measure("dop853-fixed+N", f"cs={cs} p={power}",
                                lambda cs=cs, p=power: Dop853Fixed(cs, power=p, newton=2), refs))
    for m in ["RK45", "DOP853"]:
        for tol in tols:
            rows.append(measure(m, tol, None, refs, scipy_method=m))
    if out:   # every row, for a table of one's own
        with open(out, "w") as f:
            json.dump(rows, f, indent=1)
    print(f"# {time.time() - t0:.0f} s")


if __name__ == "__main__":
    main()
