"""Long runs of a point's replicas, read as states as they come (``granpipe occupation``).

Each replica (granpipe.starts: replica 0 the paper's start, r > 0 a seeded
random start) is simulated for the scene's periods, its states detected in
memory (:func:`granpipe.analysis.occupation.detect_states`) and the run
dropped, so K long runs cost the memory of one. The points' states become one
Dataset (:func:`granpipe.analysis.occupation.occupation_dataset`).
"""

from __future__ import annotations

from typing import Callable, Sequence

import xarray as xr

from granpipe.scene import Scene, SceneError, integer

REPLICAS_MAX = 10_000
"""More long runs than this at a point is a typo, not a study."""


def occupation_of_points(scene: Scene, gammas: Sequence[float], replicas: int, seed: int,
                         velocity_scale: float = 1.0,
                         progress: Callable[[str], None] | None = None) -> xr.Dataset:
    """Occupation and residence statistics at each Gamma of ``gammas`` [1] from
    ``replicas`` runs of ``scene`` (its periods, N, phi, f; energy and impacts
    recorded from the start, no episodes, no trajectory). Every scene is
    checked before the first run."""
    from granpipe.analysis.occupation import BLOCK_PERIODS, SKIP_PERIODS, detect_states, occupation_dataset
    from granpipe.simulate import simulate
    from granpipe.starts import replica_scene

    replicas = integer(1, REPLICAS_MAX).check("replicas", replicas)
    seed = integer(0, 2**63 - 1).check("seed", seed)
    shortest = SKIP_PERIODS + BLOCK_PERIODS
    if scene.integration.periods < shortest:
        raise SceneError(f"integration.periods = {scene.integration.periods}: must be at least {shortest} "
                         f"(the first {SKIP_PERIODS} are skipped, then blocks of {BLOCK_PERIODS} are read)")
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
    return occupation_dataset(states, attrs={"replica_seed": int(seed), "replica_velocity_scale": float(velocity_scale)})
