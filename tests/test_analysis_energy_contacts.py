"""Energies against the master equation and contact durations against Hertz."""

import math

import numpy as np
import pytest

from granpipe import physics
from granpipe.analysis import summarize_run
from granpipe.analysis.impacts import duration_table
from test_analysis_synthetic import locked_block, synthetic_run, synthetic_scene


def test_master_energy_matches_the_papers_second_form():
    scene = synthetic_scene(N=4, Gamma=25.0, phi=0.6, periods=200)
    rng = np.random.default_rng(0)
    s = summarize_run(synthetic_run(scene, *locked_block(rng, 200, 2, scene)), window=(50, 200),
                      energy_window=(150, 200))
    d = physics.derive(scene)
    m, N, dia, f, A, phi = d.mass_kg, 4, scene.grains.diameter_m, 50.0, d.amplitude_m, 0.6
    e1 = 2 * N**2 * m * dia**2 * f**2 * ((1 / phi - 1) + 2 * A / (N * dia)) ** 2
    assert s["master_energy_n1"].item() == pytest.approx(e1, rel=1e-12)
    assert s["master_energy"].item() == pytest.approx(2 * e1, rel=1e-12)
    assert s["E_t_over_N2"].item() == pytest.approx(s["E_t"].item() / 16)
    assert s["E_t"].item() == pytest.approx(s["mean_kinetic_energy"].item() + s["mean_elastic_energy"].item())


def hertz_s(k, mu, v, eta):
    """2.9432 (4 k / (5 mu))^(-2/5) v^(-1/5), slowed by (1 + eta^-1/2) / 2 (SPEC section 2)."""
    return 2.9432 * (4 * k / (5 * mu)) ** -0.4 * v ** -0.2 * (1 + eta**-0.5) / 2


def test_durations_per_kind_use_the_right_stiffness_and_mass():
    scene = synthetic_scene(N=3, periods=10)
    d = physics.derive(scene)
    eta = scene.contact.eta_sep
    contact = np.array([0, 1, 2, 3, 0, 1, 3])
    speed = np.array([1.0, 2.0, 0.5, 1.5, 2.5, 1.0, 0.8])
    wall = (contact == 0) | (contact == 3)
    tau = np.where(wall, hertz_s(d.k_wall, d.mass_kg, speed, eta), hertz_s(d.k_grain, d.mass_kg / 2, speed, eta))
    start = np.linspace(0.01, 0.1, contact.size)
    episodes = {"episode_contact": contact, "episode_start": start, "episode_end": start + tau,
                "episode_entry_speed": speed}
    rng = np.random.default_rng(1)
    run = synthetic_run(scene, *locked_block(rng, 10, 3, scene), episodes=episodes)
    table = duration_table(run, scene, 0, 10)
    assert table["contact_episodes"].tolist() == [4, 3]
    np.testing.assert_allclose(table["contact_duration_ratio"], [1.0, 1.0], rtol=1e-4)
    np.testing.assert_allclose(table["contact_duration_T"],
                               [np.median(tau[wall]) * 50, np.median(tau[~wall]) * 50], rtol=1e-12)
    elastic = table["contact_duration_elastic_T"] / table["contact_duration_theory_T"]
    np.testing.assert_allclose(elastic, 2 / (1 + eta**-0.5), rtol=0.05)
    assert math.isclose(table["contact_entry_speed"][0], np.median(speed[wall]))
