"""What accuracy costs in time (SPEC Fig. 8): error versus wall clock for each integrator.

Two ladders, each a pure function returning a Dataset (variables registered in
:mod:`granpipe.datasets`):

:func:`collision_ladder` (a)
    single collisions against their closed form (:func:`granpipe.collide.collide`)
    for every Verlet step ``dt_s`` and every event ``contact_steps``, in
    each case (partner, approach speed, wall speed).
    Dims ``collision_setting`` x ``collision_case``. The event integrator's
    grain-grain case is run with ``closed_form_pairs = false``: a closed-form
    pair is exact to rounding, and the ladder measures the integrated contact.
:func:`steady_state_ladder` (b)
    one point's steady state (Gamma, N, phi, f: the result's attributes name
    it) measured as statistics over replicas, never on one trajectory: the
    chain is chaotic and multistable, so a single run measures which state a
    setting lands in, not how accurately it integrates. Each setting runs the
    same seeded starts (granpipe.starts) as a fine event reference; every run
    is mapped to the state it ends in (granpipe.analysis.states). Errors: the
    largest relative error of the mean E_t of a state that both the setting
    and the reference visit, the largest error of such a state's mean impact
    phase, and the total-variation distance between their state fractions
    (the unresolved share included), each with a 95 % bootstrap interval
    over the replicas. ``steady_fraction_distance_null`` is the distance
    that as many resampled starts of the reference itself reach from the
    whole reference (95th percentile): closer fractions are not resolved. Verlet settings
    run ``verlet_replicas`` starts for ``verlet_periods`` (they cost ~100x).
    Dims ``steady_setting`` and ``steady_outcome`` (the states, then
    "unresolved").
:func:`accuracy_cost`
    both, merged into one Dataset.

The ladders' settings have no defaults here: they are the workflow config's
``accuracy`` section (config/config.yaml for the study, config/smoke.yaml
for a CI version of a few seconds), passed on through the rule's ``params:``.
:func:`granpipe.counts.check_ladders` refuses, before any run, a setting whose scene
granpipe.scene refuses and counts beyond their limits (runs, resamples); the
workflow calls it at parse time, :func:`accuracy_cost` before it starts.

=============================  ==============  =====  =====================================
variable                       dims            units  meaning
=============================  ==============  =====  =====================================
collision_integrator           setting         1      verlet or event
collision_dt                   setting         s      Verlet step (NaN for event)
collision_contact_steps        setting         1      event contact_steps (-1 for verlet)
collision_duration_error       setting, case   1      relative error of the contact duration
collision_restitution_error    setting, case   1      relative error of the restitution
collision_overlap_error        setting, case   1      relative error of the peak overlap
collision_wall_clock           setting, case   s      wall time of the collision run
steady_integrator, _dt,        setting         1, s   as above, and periods simulated
_contact_steps, _periods
steady_replicas                setting         1      starts run for the setting
steady_energy_error            setting         1      largest relative E_t error of a shared state
steady_phase_error             setting         1      largest mean-phase error of a shared state
steady_fraction_distance       setting         1      TV distance of the state fractions
steady_fraction_distance_null  setting         1      the distance the replicas cannot resolve
steady_*_low, steady_*_high    setting         1      95 % bootstrap interval of each error
steady_shared_states           setting         1      states both the setting and the reference visit
steady_fraction                setting, outc.  1      fraction of the starts per state
steady_wall_clock              setting         s      mean wall time of a run
=============================  ==============  =====  =====================================

(setting is collision_setting or steady_setting, case is collision_case.)
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields
from typing import Mapping, Sequence

import numpy as np
import xarray as xr

from granpipe.analysis import summarize_run
from granpipe.analysis.phase import circular_mean_phase
from granpipe.analysis.states import Outcome, label_order, run_outcome
from granpipe.collide import collide
from granpipe.counts import check_collision_ladder, check_ladders, steady_state_runs, steady_state_scenes
from granpipe.variables import make_dataset
from granpipe.scene import Scene
from granpipe.simulate import simulate
from granpipe.starts import replica_scene


def _settings(dt_s: Sequence[float], contact_steps: Sequence[int]) -> list[tuple[str, dict]]:
    return ([("verlet", {"integrator": "verlet", "dt_s": float(dt)}) for dt in dt_s]
            + [("event", {"integrator": "event", "contact_steps": int(k)}) for k in contact_steps])


def _setting_columns(prefix: str, settings: list[tuple[str, dict]]) -> dict[str, np.ndarray]:
    return {
        f"{prefix}_integrator": np.array([name for name, _ in settings]),
        f"{prefix}_dt": np.array([s.get("dt_s", math.nan) if name == "verlet" else math.nan
                                  for name, s in settings]),
        f"{prefix}_contact_steps": np.array([s.get("contact_steps", -1) for _, s in settings]),
    }


def _warm_up(settings: list[tuple[str, dict]]) -> None:
    """Load (or compile) each integrator's kernel once, so that no wall time includes it."""
    for name in sorted({name for name, _ in settings}):
        integ = next(s for n, s in settings if n == name)
        collide("wall", 1.0, 0.5, integration=integ)
        collide("grain", 1.0, integration={**integ, "closed_form_pairs": False})


def collision_ladder(dt_s: Sequence[float], contact_steps: Sequence[int],
                     cases: Sequence[tuple[str, float, float]]) -> xr.Dataset:
    """Single collisions vs closed form for each setting and case (see the module docstring).

    dt_s: Verlet steps [s]; contact_steps: event settings; cases: (partner,
    speed [m/s], wall speed [m/s]). Returns dims (collision_setting, collision_case).
    """
    check_collision_ladder({"dt_s": dt_s, "contact_steps": contact_steps})
    settings = _settings(dt_s, contact_steps)
    _warm_up(settings)
    shape = (len(settings), len(cases))
    errors = {name: np.full(shape, math.nan) for name in
              ("collision_duration_error", "collision_restitution_error", "collision_overlap_error",
               "collision_wall_clock")}
    for i, (name, integ) in enumerate(settings):
        for j, (partner, speed, wall_speed) in enumerate(cases):
            run = dict(integ)
            if name == "event" and partner == "grain":
                run["closed_form_pairs"] = False
            report = collide(partner, speed, wall_speed, integration=run)
            errors["collision_duration_error"][i, j] = report.duration_s.relative_error
            errors["collision_restitution_error"][i, j] = report.velocity_restitution.relative_error
            errors["collision_overlap_error"][i, j] = report.peak_overlap_m.relative_error
            errors["collision_wall_clock"][i, j] = report.wall_clock_s
    labels = np.array([f"{p} {v:g} m/s, wall {w:g} m/s" for p, v, w in cases])
    data = {**_setting_columns("collision", settings), **errors}
    coords = {"collision_setting": np.arange(len(settings)), "collision_case": labels}
    return make_dataset(data, coords, {"title": "granpipe single-collision accuracy ladder"})


def _replica_outcomes(base: Scene, integ: dict, periods: int, transient: int, replicas: int, seed: int,
                      min_state_periods: int) -> tuple[list[Outcome], float]:
    """Where each of ``replicas`` starts ends under one integrator setting, and the
    mean wall time [s] of a run."""
    scene = base.replace(integration={**integ, "periods": periods, "transient_periods": transient})
    outcomes, wall = [], 0.0
    for r in range(replicas):
        ds = simulate(replica_scene(scene, seed, r), progress=False)
        wall += ds.attrs["wall_clock_s"]
        summary = summarize_run(ds, window=(transient, periods), energy_window=(transient, periods))
        outcomes.append(run_outcome(summary, min_state_periods))
    return outcomes, wall / replicas


def _state_means(outcomes: Sequence[Outcome]) -> dict[str, tuple[float, np.ndarray]]:
    """{label: (mean E_t [J], circular mean phase per wall)} of the resolved outcomes."""
    means = {}
    for label in {o.label for o in outcomes if o.resolved}:
        mine = [o for o in outcomes if o.label == label]
        phases = np.array([o.mean_impact_phase for o in mine])
        means[label] = (float(np.mean([o.E_t_J for o in mine])),
                        np.array([circular_mean_phase(phases[:, w])[0] for w in range(phases.shape[1])]))
    return means


def _fractions(outcomes: Sequence[Outcome], labels: Sequence[str]) -> np.ndarray:
    """Fraction of the outcomes per label, the unresolved ones last."""
    names = [o.label or "unresolved" for o in outcomes]
    return np.array([names.count(label) for label in [*labels, "unresolved"]]) / max(len(names), 1)


def steady_errors(setting: Sequence[Outcome], reference: Sequence[Outcome],
                  labels: Sequence[str]) -> tuple[float, float, float, int]:
    """(largest relative error of a shared state's E_t, largest error of its mean
    phase [periods], total-variation distance of the state fractions, shared states)."""
    mine, ref = _state_means(setting), _state_means(reference)
    shared = sorted(set(mine) & set(ref))
    energy = max((abs(mine[s][0] / ref[s][0] - 1.0) for s in shared), default=math.nan)
    phase = max((float(np.nanmax(np.abs((mine[s][1] - ref[s][1] + 0.5) % 1.0 - 0.5))) for s in shared),
                default=math.nan)
    distance = 0.5 * float(np.abs(_fractions(setting, labels) - _fractions(reference, labels)).sum())
    return energy, phase, distance, len(shared)


def _bootstrap(setting: Sequence[Outcome], reference: Sequence[Outcome], labels: Sequence[str],
               rng: np.random.Generator, draws: int) -> np.ndarray:
    """(draws, 3) errors of steady_errors over resamples of both sets of replicas."""
    out = np.full((draws, 3), math.nan)
    for b in range(draws):
        s = [setting[i] for i in rng.integers(0, len(setting), len(setting))]
        r = [reference[i] for i in rng.integers(0, len(reference), len(reference))]
        out[b] = steady_errors(s, r, labels)[:3]
    return out


def _null_distance(reference: Sequence[Outcome], replicas: int, labels: Sequence[str],
                   rng: np.random.Generator, draws: int) -> float:
    """95th percentile of the fraction distance between ``replicas`` resampled
    reference starts and the whole reference: what so many starts cannot resolve."""
    distances = [steady_errors([reference[j] for j in rng.integers(0, len(reference), replicas)],
                               reference, labels)[2] for _ in range(draws)]
    return float(np.percentile(distances, 95))


@dataclass(frozen=True)
class SteadyStateLadder:
    """What the steady-state ladder runs (the config's ``accuracy.steady_state``).

    The point: Gamma [1], N, phi [1], frequency_Hz [Hz], the rest of the scene
    granpipe.scene's defaults. Each event setting (``contact_steps``) and the
    reference (event at ``reference_contact_steps``) run the same ``replicas``
    starts (granpipe.starts, ``seed``) for ``periods`` periods, the first
    ``transient_periods`` unrecorded; Verlet settings (``dt_s`` [s]) the first
    ``verlet_replicas`` of them for ``verlet_periods`` (``verlet_transient_periods``).
    A run ends in a state that lasted ``min_state_periods``; ``bootstrap``
    resamples give the 95 % intervals.
    """

    Gamma: float
    N: int
    phi: float
    frequency_Hz: float
    periods: int
    transient_periods: int
    replicas: int
    contact_steps: tuple[int, ...]
    dt_s: tuple[float, ...]
    verlet_replicas: int
    verlet_periods: int
    verlet_transient_periods: int
    reference_contact_steps: int
    seed: int
    min_state_periods: int
    bootstrap: int

    @classmethod
    def from_mapping(cls, values: Mapping[str, object]) -> "SteadyStateLadder":
        """The settings from a mapping of the field names (a config section), unknown or
        missing names refused by name."""
        names = [f.name for f in fields(cls)]
        unknown = sorted(set(values) - set(names))
        missing = [n for n in names if n not in values]
        if unknown or missing:
            raise ValueError(f"accuracy.steady_state: {'unknown ' + ', '.join(unknown) if unknown else ''}"
                             f"{'; ' if unknown and missing else ''}"
                             f"{'missing ' + ', '.join(missing) if missing else ''}; it takes {', '.join(names)}")
        return cls(**{**values, "contact_steps": tuple(values["contact_steps"]), "dt_s": tuple(values["dt_s"])})

    def base_scene(self) -> Scene:
        """The point's scene: granpipe.scene's defaults, episodes off."""
        return Scene.from_dict({"grains": {"N": self.N}, "tube": {"phi": self.phi},
                                "drive": {"Gamma": self.Gamma, "frequency_Hz": self.frequency_Hz},
                                "observables": {"episodes": False}})

    def outcomes(self, base: Scene, integrator: str, integ: dict) -> tuple[list[Outcome], float]:
        """Where the replicas of one setting end, and their mean wall time [s]: Verlet's
        fewer and shorter runs, or the event integrator's."""
        if integrator == "verlet":
            return _replica_outcomes(base, integ, self.verlet_periods, self.verlet_transient_periods,
                                     self.verlet_replicas, self.seed, self.min_state_periods)
        return _replica_outcomes(base, integ, self.periods, self.transient_periods, self.replicas, self.seed,
                                 self.min_state_periods)


def steady_state_ladder(ladder: SteadyStateLadder) -> xr.Dataset:
    """Steady-state statistics of each setting over replicas against a fine event run
    (see the module docstring and :class:`SteadyStateLadder`). Returns dim
    steady_setting; the attributes name the point and the reference. Refused
    (SceneError) before any run where granpipe.counts.steady_state_scenes or
    .steady_state_runs refuse."""
    steady_state_scenes(asdict(ladder))
    steady_state_runs(asdict(ladder))
    base = ladder.base_scene()
    settings = _settings(ladder.dt_s, ladder.contact_steps)
    for _, integ in settings[:1] + settings[-1:]:
        simulate(base.replace(integration={**integ, "periods": 2, "transient_periods": 1}), progress=False)
    reference, ref_wall = ladder.outcomes(base, "event", {"integrator": "event",
                                                          "contact_steps": ladder.reference_contact_steps})
    runs = [ladder.outcomes(base, name, integ) for name, integ in settings]
    labels = label_order(o.label for outcomes, _ in runs + [(reference, 0)] for o in outcomes if o.resolved)
    rng = np.random.default_rng(ladder.seed)
    out = {name: np.full(len(settings), math.nan) for name in (
        "steady_energy_error", "steady_phase_error", "steady_fraction_distance", "steady_wall_clock",
        *(f"steady_{q}_{end}" for q in ("energy_error", "phase_error", "fraction_distance")
          for end in ("low", "high")))}
    out["steady_shared_states"] = np.zeros(len(settings), dtype=np.int64)
    out["steady_replicas"] = np.zeros(len(settings), dtype=np.int64)
    out["steady_periods"] = np.zeros(len(settings), dtype=np.int64)
    fractions = np.zeros((len(settings), len(labels) + 1))
    for i, ((name, _), (outcomes, wall)) in enumerate(zip(settings, runs)):
        energy, phase, distance, shared = steady_errors(outcomes, reference, labels)
        draws = _bootstrap(outcomes, reference, labels, rng, ladder.bootstrap)
        for k, q in enumerate(("energy_error", "phase_error", "fraction_distance")):
            out[f"steady_{q}"][i] = (energy, phase, distance)[k]
            finite = draws[:, k][np.isfinite(draws[:, k])]
            if finite.size:
                out[f"steady_{q}_low"][i], out[f"steady_{q}_high"][i] = np.percentile(finite, [2.5, 97.5])
        out["steady_shared_states"][i] = shared
        out["steady_wall_clock"][i] = wall
        out["steady_replicas"][i] = len(outcomes)
        out["steady_periods"][i] = ladder.verlet_periods if name == "verlet" else ladder.periods
        fractions[i] = _fractions(outcomes, labels)
    out["steady_fraction_distance_null"] = np.array([
        _null_distance(reference, int(k), labels, rng, ladder.bootstrap) for k in out["steady_replicas"]])
    data = {**_setting_columns("steady", settings), **out, "steady_fraction": fractions}
    coords = {"steady_setting": np.arange(len(settings)),
              "steady_outcome": np.array([*labels, "unresolved"])}
    attrs = {"title": "granpipe steady-state accuracy ladder", "Gamma": ladder.Gamma, "N": ladder.N,
             "phi": ladder.phi, "f": ladder.frequency_Hz, "reference_contact_steps": ladder.reference_contact_steps,
             "replicas": ladder.replicas,
             "reference_wall_clock_s": ref_wall,
             "reference_fractions": _fractions(reference, labels).tolist()}
    return make_dataset(data, coords, attrs)


def accuracy_cost(collisions: Mapping[str, object], steady_state: Mapping[str, object]) -> xr.Dataset:
    """Both ladders in one Dataset (SPEC Fig. 8): ``collisions`` are the
    keyword arguments of :func:`collision_ladder`, ``steady_state`` the fields of
    :class:`SteadyStateLadder` (the config's ``accuracy`` section); refused
    before any run where :func:`check_ladders` refuses them."""
    check_ladders(collisions, steady_state)
    steady = steady_state_ladder(SteadyStateLadder.from_mapping(steady_state))
    ds = xr.merge([collision_ladder(**collisions), steady], combine_attrs="drop_conflicts")
    ds.attrs["title"] = "granpipe accuracy-cost ladder (SPEC Fig. 8)"
    return ds
