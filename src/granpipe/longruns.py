"""Long runs of a point's replicas, read as states as they come (``granpipe occupation``),
and continuation sweeps at several dwells (``granpipe hysteresis``).

Each replica (granpipe.starts: replica 0 the paper's start, r > 0 a seeded
random start) is simulated for the scene's periods, its states detected in
memory (:func:`granpipe.analysis.occupation.detect_states`) and the run
dropped, so K long runs cost the memory of one. The points' states become one
Dataset (:func:`granpipe.analysis.occupation.occupation_dataset`).

:func:`hysteresis_of_dwells` sweeps Gamma up and down as the workflow's
continuation does (:func:`granpipe.batch.continuation_sweep`: each step from
the previous step's final state, the first from a start), at several dwells
(periods a step), and gives the loop widths of
:func:`granpipe.analysis.occupation.hysteresis_widths`. A step of D periods
settles for :data:`SETTLE_PERIODS` and is analysed over the rest (the
coexistence study's 300-period steps: [100, 300), energies over the last 100),
and its state is the one it ends in (:func:`granpipe.analysis.states.run_outcome`),
so the sweeps differ only in how long each Gamma is held. Sweep k starts from
replica k's start (0: the paper's), so several sweeps give the spread of a width.
"""

from __future__ import annotations

from typing import Callable, Sequence

import numpy as np
import xarray as xr

from granpipe.scene import Scene, SceneError, integer

REPLICAS_MAX = 10_000
"""More long runs than this at a point is a typo, not a study."""


def occupation_of_points(scene: Scene, gammas: Sequence[float], replicas: int, seed: int,
                         velocity_scale: float = 1.0,
                         progress: Callable[[str], None] | None = None,
                         snapshot_periods: Sequence[int] | None = None) -> xr.Dataset:
    """Occupation and residence statistics at each Gamma of ``gammas`` [1] from
    ``replicas`` runs of ``scene`` (its periods, N, phi, f; energy and impacts
    recorded from the start, no episodes, no trajectory). Every scene is
    checked before the first run. ``snapshot_periods``: the periods at which the
    runs' levels are counted against the occupation (default
    :data:`granpipe.analysis.occupation.SNAPSHOT_PERIODS`), each within the runs."""
    from granpipe.analysis.occupation import (BLOCK_PERIODS, SKIP_PERIODS, SNAPSHOT_PERIODS, detect_states,
                                              occupation_dataset)
    from granpipe.simulate import simulate
    from granpipe.starts import replica_scene

    replicas = integer(1, REPLICAS_MAX).check("replicas", replicas)
    seed = integer(0, 2**63 - 1).check("seed", seed)
    shortest = SKIP_PERIODS + BLOCK_PERIODS
    if scene.integration.periods < shortest:
        raise SceneError(f"integration.periods = {scene.integration.periods}: must be at least {shortest} "
                         f"(the first {SKIP_PERIODS} are skipped, then blocks of {BLOCK_PERIODS} are read)")
    snapshot_periods = SNAPSHOT_PERIODS if snapshot_periods is None else tuple(
        integer(1, scene.integration.periods).check("snapshot_periods", p) for p in snapshot_periods)
    if not snapshot_periods:
        raise SceneError("snapshot_periods: give at least one period")
    base = scene.replace(integration={"transient_periods": 0},
                         observables={"energy": True, "impacts": True, "episodes": False,
                                      "trajectory_windows": []})
    points = {float(g): [replica_scene(base.replace(drive={"Gamma": g}), seed, r, velocity_scale)
                         for r in range(replicas)] for g in gammas}
    if not points:
        raise SceneError("gamma: give at least one Gamma")
    from granpipe.analysis.sweep import point_of

    states: dict[tuple, list] = {}
    for gamma, scenes in points.items():
        for r, replica in enumerate(scenes):
            run = simulate(replica, progress=False)
            states.setdefault(point_of(run), []).append(detect_states(run))
            if progress is not None:
                progress(f"Gamma = {gamma:g}, replica {r}: {run.attrs['wall_clock_s']:.1f} s")
    return occupation_dataset(states, snapshot_periods=snapshot_periods,
                              attrs={"replica_seed": int(seed), "replica_velocity_scale": float(velocity_scale)})


SETTLE_PERIODS = 100
"""Periods at a continuation step's start before it is analysed (the coexistence study's window)."""

ENERGY_PERIODS = 100
"""A step's last periods over which its energies are averaged (the coexistence study's energy window)."""

DWELL_MIN = SETTLE_PERIODS + ENERGY_PERIODS
"""Shortest dwell: the settling time, then at least an energy window analysed."""


def step_windows(dwell: int) -> dict[str, tuple[int, int]]:
    """summarize_run's windows for a step of ``dwell`` periods (module docstring)."""
    return {"window": (SETTLE_PERIODS, dwell), "energy_window": (dwell - ENERGY_PERIODS, dwell)}


def sweep_levels(base: Scene, gammas: Sequence[float], dwell: int, start: Scene,
                 min_state_periods: int, progress: Callable[[str], None] | None = None) -> list[float]:
    """n each step of one sweep ends in, in sweep order (NaN: unresolved): ``base`` at each
    Gamma of ``gammas`` for ``dwell`` periods, the first step from ``start``'s initial state."""
    from granpipe.analysis import summarize_run
    from granpipe.analysis.states import run_outcome
    from granpipe.simulate import simulate

    levels, parent = [], None
    for gamma in gammas:
        step = _step_scene(base, gamma, dwell)
        if parent is None:
            step = step.replace(initial={"positions_m": start.initial.positions_m,
                                         "velocities_m_s": start.initial.velocities_m_s})
        run = simulate(step, progress=False, continue_from=parent)
        outcome = run_outcome(summarize_run(run, **step_windows(dwell)), min_state_periods)
        levels.append(float(outcome.n_resonant) if outcome.resolved else float("nan"))
        parent = run
        if progress is not None:
            progress(f"dwell {dwell}, Gamma = {gamma:g}: n = {levels[-1]:g}")
    return levels


def _step_scene(base: Scene, gamma: float, dwell: int) -> Scene:
    """The scene of one continuation step: ``dwell`` periods at ``gamma``."""
    return base.replace(drive={"Gamma": gamma},
                        integration={"periods": int(dwell), "transient_periods": SETTLE_PERIODS})


def _branches(base: Scene, gammas: Sequence[float], dwell: int, start_at: Callable[[float], Scene],
              min_state_periods: int, progress: Callable[[str], None] | None) -> xr.Dataset:
    """``branch_n_resonant`` (direction, Gamma, phi, N, f) of an up and a down sweep of
    ``dwell`` periods a step, each from ``start_at(its first Gamma)``."""
    from granpipe.variables import make_dataset
    from granpipe.workflow.plan import DIRECTIONS

    n = np.full((len(DIRECTIONS), len(gammas)), np.nan)
    for d, direction in enumerate(DIRECTIONS):
        order = list(gammas) if direction == "up" else list(gammas)[::-1]
        levels = sweep_levels(base, order, dwell, start_at(order[0]), min_state_periods, progress)
        n[d] = levels if direction == "up" else levels[::-1]
    coords = {"direction": np.array(DIRECTIONS), "Gamma": np.array(gammas, float),
              "phi": np.array([float(base.tube.phi)]), "N": np.array([int(base.grains.N)]),
              "f": np.array([float(base.drive.frequency_Hz)])}
    return make_dataset({"branch_n_resonant": n[:, :, None, None, None]}, coords, attrs={})


def hysteresis_of_dwells(scene: Scene, gammas: Sequence[float], dwells: Sequence[int], sweeps: int = 1,
                         seed: int = 20261216, velocity_scale: float = 1.0, min_state_periods: int | None = None,
                         progress: Callable[[str], None] | None = None,
                         memory_limit_bytes: int | None = None) -> xr.Dataset:
    """Continuation sweeps up and down ``gammas`` (ascending) at each dwell of ``dwells``
    [periods a step], ``sweeps`` of them per dwell and direction (sweep k from replica k's
    start): ``branch_n_resonant`` (sweep_start, continuation_dwell, direction, Gamma, phi,
    N, f) and ``loop_width`` (sweep_start, continuation_dwell, phi, N, f, level),
    ``loop_area`` (sweep_start, continuation_dwell, phi, N, f) [Gamma]. A step of the
    longest dwell beyond ``memory_limit_bytes`` (default: granpipe.resources's limit)
    is refused before any run."""
    from granpipe.analysis.occupation import hysteresis_widths
    from granpipe.analysis.states import MIN_STATE_PERIODS
    from granpipe.resources import ResourceError, check_memory
    from granpipe.scene import PERIODS_MAX
    from granpipe.starts import replica_scene

    sweeps = integer(1, REPLICAS_MAX).check("sweeps", sweeps)
    seed = integer(0, 2**63 - 1).check("seed", seed)
    min_state_periods = integer(1, PERIODS_MAX).check(
        "min_state_periods", MIN_STATE_PERIODS if min_state_periods is None else min_state_periods)
    dwells = sorted({integer(DWELL_MIN, PERIODS_MAX).check("dwell", d) for d in dwells})
    gammas = [scene.replace(drive={"Gamma": g, "amplitude_m": None}).drive.Gamma for g in gammas]
    if len(gammas) < 2 or any(b <= a for a, b in zip(gammas, gammas[1:])):
        raise SceneError(f"gamma = [{', '.join(f'{g:g}' for g in gammas)}]: give at least two Gammas, "
                         "in ascending order, none twice")
    if not dwells:
        raise SceneError("dwell: give at least one dwell [periods a step]")
    base = scene.replace(observables={"energy": True, "impacts": True, "episodes": False,
                                      "trajectory_windows": []})
    try:
        check_memory(_step_scene(base, gammas[-1], dwells[-1]), memory_limit_bytes)
    except ResourceError as err:
        raise ResourceError(f"dwell = {dwells[-1]}: a step of {dwells[-1]} periods (its integration.periods): "
                            f"{err}") from None

    def replica_scene_of(k: int):
        return lambda gamma: replica_scene(base.replace(drive={"Gamma": gamma}), seed, k, velocity_scale)

    widths, branches = [], []
    for k in range(sweeps):
        by_dwell = {float(dwell): _branches(base, gammas, dwell, replica_scene_of(k), min_state_periods, progress)
                    for dwell in dwells}
        widths.append(hysteresis_widths(by_dwell))
        branches.append(xr.concat(list(by_dwell.values()), dim="continuation_dwell")
                        .assign_coords(continuation_dwell=np.array(dwells, float)))
    out = xr.merge([xr.concat(widths, dim="sweep_start"), xr.concat(branches, dim="sweep_start")],
                   combine_attrs="override")
    out = out.assign_coords(sweep_start=np.arange(sweeps))
    out.attrs.update({"title": "granpipe hysteresis loops against the continuation dwell",
                      "replica_seed": int(seed), "replica_velocity_scale": float(velocity_scale),
                      "settle_periods": SETTLE_PERIODS, "energy_periods": ENERGY_PERIODS,
                      "min_state_periods": int(min_state_periods), "scene": base.to_json()})
    return out
