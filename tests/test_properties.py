"""Property tests over random valid scenes (issue 6): the energy balance
closes, and the mirrored scene gives the mirrored result.

Scenes are small (N <= 4, two or three periods at dt <= 1e-7 s) so that each
example costs well under a second after the JIT; deadline=None because the
first example of each kernel variant compiles it.

Mirror symmetry x -> L - x. With the paper's in-phase walls the mirror of a
driven scene is the same scene with the drive shifted by half a period; a
Scene cannot express a drive phase (the kernels start every drive at phase 0),
so the driven mirror is not testable here. Between static walls the mirror is
expressible: mirrored initial positions L - x_{N-1-i} and velocities
-v_{N-1-i}.
"""

from __future__ import annotations

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from granpipe import physics
from granpipe.scene import Scene
from granpipe.simulate import run_kernel, simulate
from test_hard_cases import check_invariants, traced

SETTINGS = settings(max_examples=8, deadline=None, derandomize=True,
                    suppress_health_check=[HealthCheck.too_slow])


def _stable_dt(scene: Scene) -> float:
    """1e-7 s, or a step that resolves the scene's shortest contact with 100 steps."""
    return min(1.0e-7, physics.derive(scene).shortest_contact_s / 100.0)


@st.composite
def driven_scenes(draw) -> Scene:
    scene = Scene.from_dict({
        "grains": {"N": draw(st.integers(1, 4))},
        "tube": {"phi": draw(st.floats(0.3, 0.9))},
        "drive": {"Gamma": draw(st.floats(0.0, 40.0)), "frequency_Hz": draw(st.floats(30.0, 100.0))},
        "contact": {"eta_sep": draw(st.floats(0.6, 1.0))},
        "integration": {"periods": draw(st.integers(2, 3))},
    })
    return scene.replace(integration={"dt_s": _stable_dt(scene)})


@st.composite
def static_wall_states(draw):
    """(N, phi, eta_sep, positions, velocities) of a chain between static walls."""
    n = draw(st.integers(1, 4))
    phi = draw(st.floats(0.3, 0.8))
    d = 5.0e-3
    clearance = n * d / phi - n * d
    weights = draw(st.lists(st.floats(0.05, 1.0), min_size=n + 1, max_size=n + 1))
    gaps = np.array(weights) / sum(weights) * clearance * (1.0 - 1.0e-9)
    x = [d / 2 + float(gaps[: i + 1].sum()) + i * d for i in range(n)]
    v = draw(st.lists(st.floats(-1.0, 1.0), min_size=n, max_size=n))
    return n, phi, draw(st.floats(0.6, 1.0)), x, v


def _static_scene(n, phi, eta_sep, x, v) -> Scene:
    scene = Scene.from_dict({
        "grains": {"N": n}, "tube": {"phi": phi}, "drive": {"Gamma": 0.0},
        "contact": {"eta_sep": eta_sep},
        "initial": {"positions_m": x, "velocities_m_s": v},
        "integration": {"periods": 1, "duration_s": 0.01},
        "observables": {"impacts": False},
    })
    return scene.replace(integration={"dt_s": _stable_dt(scene)})


@SETTINGS
@given(driven_scenes())
def test_energy_balance_closes(scene):
    ds = simulate(traced(scene, scene.integration.periods), progress=False)
    check_invariants(scene, ds)


@SETTINGS
@given(static_wall_states())
def test_static_wall_energy_balance_closes(state):
    scene = _static_scene(*state)
    ds = simulate(traced(scene.replace(integration={"duration_s": None, "periods": 2}), 2), progress=False)
    check_invariants(scene, ds)


@SETTINGS
@given(static_wall_states())
def test_mirrored_scene_gives_mirrored_result(state):
    """10 ms between static walls: the mirrored run ends in the mirrored state.

    Tolerance: the mirrored initial positions L - x carry a rounding of
    ~1e-18 m; each collision amplifies a position error by at most the ratio
    of contact stiffness times duration over mass, O(10), so after the tens of
    collisions of 10 ms an error of 1e-9 m (1e-7 d) is generous yet six orders
    below a real asymmetry (a wrong wall, a sign) which shifts grains by ~d.
    """
    n, phi, eta, x, v = state
    scene = _static_scene(n, phi, eta, x, v)
    length = physics.derive(scene).length_m
    mirror = _static_scene(n, phi, eta, [length - xi for xi in reversed(x)], [-vi for vi in reversed(v)])
    a, _ = run_kernel(scene, progress=False)
    b, _ = run_kernel(mirror, progress=False)
    assert np.abs(a.x - (length - b.x[::-1])).max() <= 1.0e-9
    scale = max(1.0, max(abs(u) for u in v))
    assert np.abs(a.v + b.v[::-1]).max() <= 1.0e-6 * scale
    ds_a = simulate(scene, progress=False)
    ds_b = simulate(mirror, progress=False)
    # the same collisions happen, at mirrored contacts c -> N - c
    assert ds_a.sizes["episode"] == ds_b.sizes["episode"]
    ca = sorted(zip(np.round(ds_a.episode_start.values, 9), ds_a.episode_contact.values))
    cb = sorted(zip(np.round(ds_b.episode_start.values, 9), n - ds_b.episode_contact.values))
    assert [c for _, c in ca] == [c for _, c in cb]
    assert np.allclose(ds_a.energy_start.values, ds_b.energy_start.values, rtol=1e-9, atol=1e-18)
