"""Initial states of replicas: the paper's start, or a seeded random one.

A multistable chain lands in one of several coexisting states; which one
depends on where it starts. Replica 0 of a point is the paper's start (at
rest, touching, the leftmost grain on the left wall); replica r > 0 starts
from a random state drawn from this distribution, which samples the state
space broadly:

* positions uniform over every ordered, non-overlapping placement of the N
  grains in the tube: N points drawn uniformly in [0, L - N d] and sorted,
  s_1 <= ... <= s_N, give x_i = s_i + d/2 + (i - 1) d. That is exactly the
  uniform distribution on the configuration space of N hard rods, and it
  never fails to place them, however close phi is to 1 (the gaps s_{i+1} - s_i
  are then tiny, never negative);
* velocities independent and uniform in [-s A omega, s A omega], with A omega
  the walls' peak speed and s = ``velocity_scale`` (default 1);
* the drive at phase 0 (t = 0, walls at their rest position), as for every run.

The draw is a function of (seed, replica) only, through numpy's PCG64 seeded
by ``SeedSequence([seed, replica])``: replica r gets the same uniform numbers
at every point of a sweep (common random numbers, so that fractions vary
smoothly along Gamma), scaled to each point's tube and wall speed. The start
becomes the scene's ``initial`` section, so every run file records it; the
seed and replica index go into the file's attributes.
"""

from __future__ import annotations

import numpy as np

from granpipe import physics
from granpipe.scene import Scene, SceneError

START_DISTRIBUTION = (
    "replica 0: the paper's start; replica r > 0: positions uniform over ordered non-overlapping "
    "placements (sorted uniform gaps in [0, L - N d]), velocities uniform in "
    "[-s A omega, s A omega]; numpy PCG64 seeded by SeedSequence([seed, replica])")
"""One-line statement of the distribution, written into every replica's attributes."""


def random_start(scene: Scene, seed: int, replica: int,
                 velocity_scale: float = 1.0) -> tuple[list[float], list[float]]:
    """Positions [m] and velocities [m/s] of replica ``replica`` > 0 (module docstring)."""
    for name, value in (("seed", seed), ("replica", replica)):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 0:
            raise SceneError(f"{name} = {value!r}: must be an integer >= 0")
    if not (np.isfinite(velocity_scale) and velocity_scale >= 0.0):
        raise SceneError(f"velocity_scale = {velocity_scale!r}: must be a finite number >= 0")
    derived = physics.derive(scene)
    n = scene.grains.N
    d = scene.grains.diameter_m
    rng = np.random.Generator(np.random.PCG64(np.random.SeedSequence([int(seed), int(replica)])))
    free = rng.uniform(0.0, 1.0, n)
    unit_velocity = rng.uniform(-1.0, 1.0, n)
    gaps = np.sort(free) * derived.clearance_m
    # the last grain lands at most at L - d/2; clip the rounding of the sum
    positions = np.minimum(gaps + d / 2.0 + d * np.arange(n), derived.length_m - d / 2.0)
    velocities = unit_velocity * velocity_scale * derived.wall_speed_amplitude_m_s
    return positions.tolist(), velocities.tolist()


def replica_scene(scene: Scene, seed: int, replica: int, velocity_scale: float = 1.0) -> Scene:
    """The scene of one replica: the paper's start for replica 0, else :func:`random_start`."""
    if replica == 0:
        return scene.replace(initial={"positions_m": None, "velocities_m_s": None})
    positions, velocities = random_start(scene, seed, replica, velocity_scale)
    return scene.replace(initial={"positions_m": positions, "velocities_m_s": velocities})


def replica_attrs(seed: int, replica: int, velocity_scale: float) -> dict[str, object]:
    """Attributes that say how a replica's start was drawn."""
    return {"replica": int(replica), "replica_seed": int(seed),
            "replica_velocity_scale": float(velocity_scale),
            "replica_start_distribution": START_DISTRIBUTION}
