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
    one point's steady state (Gamma, N, phi, f: the result's attributes
    name it) against a tight-tolerance event run: relative error of the mean
    energy (kinetic plus elastic, over the recorded periods), total-variation
    distance of the impact-count histograms (both walls pooled) and the
    largest error of the mean phase of each wall's largest impact. Dim
    ``steady_setting``. Verlet points run ``verlet_periods`` (fewer, so the
    study's ladder takes a few minutes on 2 cores): their error includes the
    statistical error of the shorter window, which is what a user of that
    budget gets. The runs are chaotic, and the study's point (Gamma = 20,
    N = 5, phi = 0.5, f = 50 Hz) holds more than one locked state (n = 3 and
    4): a setting that settles in the other state shows an energy error of
    ~30 % and a histogram distance near 1, which says which state, not how
    accurate.
:func:`accuracy_cost`
    both, merged into one Dataset.

The ladders' settings have no defaults here: they are the workflow config's
``accuracy`` section (config/config.yaml for the study, config/smoke.yaml
for a CI version of a few seconds), passed on through the rule's ``params:``.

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
steady_energy                  setting         J      mean energy over the recorded periods
steady_energy_error            setting         1      relative to the reference run
steady_impact_histogram_error  setting         1      total-variation distance of histograms
steady_impact_phase_error      setting         1      largest |mean phase - reference|
steady_wall_clock              setting         s      wall time of the run
=============================  ==============  =====  =====================================

(setting is collision_setting or steady_setting, case is collision_case.)
"""

from __future__ import annotations

import math
from typing import Mapping, Sequence

import numpy as np
import xarray as xr

from granpipe.collide import collide
from granpipe.datasets import make_dataset
from granpipe.scene import Scene
from granpipe.simulate import simulate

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


def _steady_observables(ds: xr.Dataset, transient: int) -> tuple[float, np.ndarray, np.ndarray]:
    """Mean energy [J], impact-count histogram (normalised) and mean largest-impact phase per wall."""
    energy = float((ds.kinetic_energy.values[transient:] + ds.elastic_energy.values[transient:]).mean())
    counts = ds.impact_count.values[transient:].ravel()
    hist = np.bincount(counts, minlength=64)[:64] / max(len(counts), 1)
    phase = np.nanmean(ds.largest_impact_phase.values[transient:], axis=0)
    return energy, hist, phase


def steady_state_ladder(*, Gamma: float, N: int, phi: float, frequency_Hz: float, periods: int,
                        transient_periods: int, contact_steps: Sequence[int], dt_s: Sequence[float],
                        verlet_periods: int, verlet_transient_periods: int,
                        reference_contact_steps: int) -> xr.Dataset:
    """Steady-state observables vs a tight-tolerance event run (see the module docstring).

    The point: Gamma [1], N, phi [1], frequency_Hz [Hz], the rest of the scene
    granpipe.scene's defaults. Event settings run ``periods``
    (``transient_periods`` of them unrecorded), Verlet settings
    ``verlet_periods``. Returns dim steady_setting; the attributes Gamma, N,
    phi and f name the point.
    """
    base = Scene.from_dict({"grains": {"N": N}, "tube": {"phi": phi},
                            "drive": {"Gamma": Gamma, "frequency_Hz": frequency_Hz},
                            "observables": {"episodes": False}})

    def run(integ: dict, n_periods: int, transient: int) -> tuple[xr.Dataset, int]:
        scene = base.replace(integration={**integ, "periods": n_periods,
                                          "transient_periods": transient})
        return simulate(scene, progress=False), transient

    settings = _settings(dt_s, contact_steps)
    for _, integ in settings[:1] + settings[-1:]:
        run(integ, 2, 1)  # load each kernel before timing
    ref_ds, ref_tr = run({"integrator": "event", "contact_steps": reference_contact_steps},
                         periods, transient_periods)
    ref_energy, ref_hist, ref_phase = _steady_observables(ref_ds, ref_tr)
    out = {name: np.full(len(settings), math.nan) for name in
           ("steady_energy", "steady_energy_error", "steady_impact_histogram_error",
            "steady_impact_phase_error", "steady_wall_clock")}
    n_periods = np.zeros(len(settings), dtype=np.int64)
    for i, (name, integ) in enumerate(settings):
        if name == "verlet":
            ds, tr = run(integ, verlet_periods, verlet_transient_periods)
        else:
            ds, tr = run(integ, periods, transient_periods)
        energy, hist, phase = _steady_observables(ds, tr)
        out["steady_energy"][i] = energy
        out["steady_energy_error"][i] = abs(energy / ref_energy - 1.0)
        out["steady_impact_histogram_error"][i] = 0.5 * np.abs(hist - ref_hist).sum()
        out["steady_impact_phase_error"][i] = float(np.nanmax(np.abs(phase - ref_phase)))
        out["steady_wall_clock"][i] = ds.attrs["wall_clock_s"]
        n_periods[i] = ds.sizes["period"]
    data = {**_setting_columns("steady", settings), "steady_periods": n_periods, **out}
    attrs = {"title": "granpipe steady-state accuracy ladder", "Gamma": Gamma, "N": N, "phi": phi,
             "f": frequency_Hz,
             "reference_contact_steps": reference_contact_steps,
             "reference_energy_J": ref_energy, "reference_wall_clock_s": ref_ds.attrs["wall_clock_s"],
             "reference_mean_impact_phase": ref_phase.tolist()}
    return make_dataset(data, {"steady_setting": np.arange(len(settings))}, attrs)


def accuracy_cost(collisions: Mapping[str, object], steady_state: Mapping[str, object]) -> xr.Dataset:
    """Both ladders in one Dataset (SPEC Fig. 8): ``collisions`` are the
    keyword arguments of :func:`collision_ladder`, ``steady_state`` those of
    :func:`steady_state_ladder` (the config's ``accuracy`` section)."""
    ds = xr.merge([collision_ladder(**collisions), steady_state_ladder(**steady_state)],
                  combine_attrs="drop_conflicts")
    ds.attrs["title"] = "granpipe accuracy-cost ladder (SPEC Fig. 8)"
    return ds
