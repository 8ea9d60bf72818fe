"""Replica starts (granpipe.starts): deterministic, valid, and uniform as documented."""

import numpy as np
import pytest

from granpipe import physics
from granpipe.scene import Scene, SceneError
from granpipe.starts import random_start, replica_scene


def scene(N=5, phi=0.5, Gamma=20.0):
    return Scene.from_dict({"grains": {"N": N}, "tube": {"phi": phi}, "drive": {"Gamma": Gamma},
                            "integration": {"periods": 4}})


def test_replica_zero_is_the_paper_start():
    s = replica_scene(scene(), seed=1, replica=0)
    assert s.initial.positions_m is None and s.initial.velocities_m_s is None


def test_a_start_depends_on_seed_and_replica_only():
    a = random_start(scene(), 7, 3)
    assert a == random_start(scene(), 7, 3)
    assert a != random_start(scene(), 7, 4)
    assert a != random_start(scene(), 8, 3)
    # common random numbers: the same replica at another Gamma has the same positions,
    # velocities scaled by the wall speed
    b = random_start(scene(Gamma=10.0), 7, 3)
    assert b[0] == a[0]
    np.testing.assert_allclose(np.array(b[1]) * 2.0, a[1], rtol=1e-12)


@pytest.mark.parametrize("phi", [0.05, 0.5, 0.9, 0.999])
@pytest.mark.parametrize("N", [1, 2, 10])
def test_starts_never_overlap_and_stay_in_the_tube(N, phi):
    base = scene(N=N, phi=phi)
    d = base.grains.diameter_m
    length = physics.derive(base).length_m
    v0 = physics.derive(base).wall_speed_amplitude_m_s
    for replica in range(1, 40):
        s = replica_scene(base, seed=11, replica=replica)   # the scene validates the positions
        x, v = np.array(s.initial.positions_m), np.array(s.initial.velocities_m_s)
        assert (np.diff(x) >= d * (1 - 1e-12)).all()
        assert x[0] >= d / 2 and x[-1] <= length - d / 2
        assert (np.abs(v) <= v0).all()


def test_positions_are_uniform_over_non_overlapping_placements():
    # For sorted uniform gaps in [0, L_c], the first grain's free space s_1 is the minimum
    # of N uniforms: mean L_c / (N + 1); the last grain's L_c N / (N + 1); one grain: uniform.
    base = scene(N=3, phi=0.5)
    d = base.grains.diameter_m
    clearance = physics.derive(base).clearance_m
    x = np.array([random_start(base, 5, r)[0] for r in range(1, 4001)])
    first = x[:, 0] - d / 2
    last = x[:, 2] - d / 2 - 2 * d
    stderr = clearance / np.sqrt(4000)
    assert abs(first.mean() - clearance / 4) < 4 * stderr
    assert abs(last.mean() - 3 * clearance / 4) < 4 * stderr
    one = np.array([random_start(scene(N=1), 5, r)[0][0] for r in range(1, 4001)])
    free = (one - d / 2) / physics.derive(scene(N=1)).clearance_m
    hist = np.histogram(free, bins=10, range=(0, 1))[0]
    assert hist.min() > 400 - 4 * 20 and hist.max() < 400 + 4 * 20  # binomial sd ~19


def test_velocities_span_the_wall_speed():
    base = scene()
    v0 = physics.derive(base).wall_speed_amplitude_m_s
    v = np.concatenate([random_start(base, 2, r)[1] for r in range(1, 1001)])
    assert v.min() < -0.98 * v0 and v.max() > 0.98 * v0
    assert abs(v.mean()) < 4 * v0 / np.sqrt(3 * v.size)
    v2 = np.concatenate([random_start(base, 2, r, velocity_scale=0.5)[1] for r in range(1, 1001)])
    np.testing.assert_allclose(v2, 0.5 * v)


@pytest.mark.parametrize("kwargs, name", [({"seed": -1, "replica": 1}, "seed"),
                                          ({"seed": 1.5, "replica": 1}, "seed"),
                                          ({"seed": 1, "replica": True}, "replica"),
                                          ({"seed": 1, "replica": 1, "velocity_scale": float("nan")},
                                           "velocity_scale")])
def test_bad_seeds_are_refused_by_name(kwargs, name):
    with pytest.raises(SceneError, match=f"^{name} = "):
        random_start(scene(), **kwargs)
