"""summarize_run on hand-built runs: locked, disordered, and switching in the middle.

:func:`synthetic_run` builds a run Dataset like :func:`granpipe.simulate.simulate`'s
from per-period series; the other analysis tests import it.
"""

import numpy as np
import pytest

from granpipe import physics
from granpipe.analysis import steady, summarize_run
from granpipe.analysis.energy import master_energy_J
from granpipe.variables import make_dataset
from granpipe.scene import Scene

LOCKED_PHASE = {"left": 0.77, "right": 0.27}


def synthetic_scene(N=3, Gamma=20.0, phi=0.5, f=50.0, periods=600) -> Scene:
    return Scene.from_dict({"grains": {"N": N}, "tube": {"phi": phi},
                            "drive": {"Gamma": Gamma, "frequency_Hz": f},
                            "integration": {"periods": periods}})


def locked_block(rng, periods, n, scene, jitter=0.005):
    """n impacts per wall per period at fixed phases, energy at the master equation."""
    counts = np.full((periods, 2), n)
    phases = np.column_stack([LOCKED_PHASE["left"] + jitter * rng.standard_normal(periods),
                              LOCKED_PHASE["right"] + jitter * rng.standard_normal(periods)]) % 1.0
    energy = master_energy_J(scene, n) * (1.0 + 0.01 * rng.standard_normal(periods))
    return counts, phases, energy


def disordered_block(rng, periods, scene):
    """Poisson impact counts at uniform random phases, energy fluctuating around E_1 / 3."""
    counts = rng.poisson(1.0, size=(periods, 2))
    phases = np.where(counts > 0, rng.uniform(0.0, 1.0, size=(periods, 2)), np.nan)
    energy = master_energy_J(scene, 1) / 3.0 * rng.uniform(0.5, 1.5, size=periods)
    return counts, phases, energy


def synthetic_run(scene, counts, phases, energy_J, elastic_fraction=0.1, episodes=None):
    """A run Dataset from per-period series (period, wall) and (period,)."""
    d = physics.derive(scene)
    periods = len(energy_J)
    episodes = episodes or {}
    n_episodes = len(episodes.get("episode_contact", []))
    data = {
        "energy_start": energy_J, "kinetic_energy": (1 - elastic_fraction) * energy_J,
        "elastic_energy": elastic_fraction * energy_J, "wall_work": np.zeros((periods, 2)),
        "dissipated_energy": np.zeros(periods), "impact_count": counts.astype(np.int32),
        "largest_impact_phase": phases, "largest_impact_force": np.where(np.isfinite(phases), 1.0, np.nan),
        **{name: np.asarray(episodes.get(name, np.full(n_episodes, np.nan)), dtype=float) for name in (
            "episode_start", "episode_end", "episode_peak_force", "episode_peak_time",
            "episode_entry_speed", "episode_exit_speed", "episode_max_overlap")},
        "episode_contact": np.asarray(episodes.get("episode_contact", []), dtype=np.int32),
    }
    coords = {"period": np.arange(periods), "wall": np.array(["left", "right"]),
              "grain": np.arange(scene.grains.N), "episode": np.arange(len(data["episode_contact"]))}
    attrs = {"scene": scene.to_json(), "Gamma": d.Gamma, "phi": d.phi, "N": scene.grains.N,
             "f": d.frequency_Hz, **d.as_attrs()}
    return make_dataset(data, coords, attrs)


def ramp(energy, periods=5):
    """The run starts from rest: the energy of its first periods climbs from zero."""
    energy = energy.copy()
    energy[:periods] *= np.linspace(0.0, 1.0, periods, endpoint=False)
    return energy


def test_locked_run_is_one_steady_state_after_the_ramp():
    rng = np.random.default_rng(1)
    scene = synthetic_scene(N=3)
    counts, phases, energy = locked_block(rng, 600, 3, scene)
    s = summarize_run(synthetic_run(scene, counts, phases, ramp(energy, 8)), window=(100, 600),
                      energy_window=(500, 600))
    assert s["mode"].item() == "CRM" and s["n_resonant"].item() == 3
    assert 3 <= s["transient_end_period"].item() <= 12
    assert list(s["state_mode"].values) == ["transient", "CRM"]
    assert not s["window_spans_switch"].item()
    assert s["n_switches"].item() == 0
    assert s["E_t_over_nE1"].item() == pytest.approx(1.0, rel=0.01)
    np.testing.assert_allclose(s["mean_impact_phase"].values, [0.77, 0.27], atol=0.002)
    np.testing.assert_allclose(s["impact_phase_lag"].values, [0.02, 0.02], atol=0.002)



def test_run_stationary_from_its_first_period_has_no_transient():
    """A locked run whose energy settles onto its limit cycle at round-off
    level (1e-14 of itself, as simulated locked runs do past a declared
    transient): MSER alone cuts that decay; it shifts nothing, so no
    transient and no window spanning a switch."""
    rng = np.random.default_rng(11)
    scene = synthetic_scene(N=3)
    counts, phases, energy = locked_block(rng, 600, 3, scene, jitter=0.0)
    decay = 1.0e-14 * np.exp(-np.arange(600) / 150.0) + 1.0e-16 * rng.standard_normal(600)
    energy = master_energy_J(scene, 3) * (1.0 + decay)
    assert steady.mser_truncation(energy / master_energy_J(scene, 1)) > 0  # what the rule guards against
    s = summarize_run(synthetic_run(scene, counts, phases, energy), window=(100, 600),
                      energy_window=(500, 600))
    assert s["transient_end_period"].item() == 0
    assert list(s["state_mode"].values) == ["CRM"]
    assert not s["window_spans_switch"].item()


def test_settled_truncation_keeps_a_real_start_up_shift():
    rng = np.random.default_rng(12)
    settled = 3.0 + 0.05 * rng.standard_normal(400)      # [E_1]
    climbing = settled.copy()
    climbing[:20] = np.linspace(0.0, 3.0, 20, endpoint=False)
    assert 15 <= steady.settled_truncation(climbing) <= 20
    assert steady.settled_truncation(settled) == 0
    # a shift below TRANSIENT_MIN_SHIFT (0.2 E_1) is not a transient
    small = settled.copy()
    small[:40] -= 0.1
    assert steady.settled_truncation(small) == 0
    small[:40] -= 0.4
    assert steady.settled_truncation(small) >= 35

def test_disordered_run_is_nrm_without_switches():
    rng = np.random.default_rng(2)
    scene = synthetic_scene(N=3)
    counts, phases, energy = disordered_block(rng, 600, scene)
    s = summarize_run(synthetic_run(scene, counts, phases, energy), window=(100, 600),
                      energy_window=(500, 600))
    assert s["mode"].item() == "NRM" and s["n_resonant"].item() == 0
    assert (s["impact_phase_resultant"].values < 0.2).all()
    assert s["n_switches"].item() == 0 and not s["window_spans_switch"].item()
    assert np.isnan(s["E_t_over_nE1"].item())


def test_disordered_run_that_locks_in_the_middle():
    rng = np.random.default_rng(3)
    scene = synthetic_scene(N=3)
    before = disordered_block(rng, 300, scene)
    after = locked_block(rng, 300, 2, scene)
    counts, phases, energy = (np.concatenate(pair) for pair in zip(before, after))
    run = synthetic_run(scene, counts, phases, energy)
    s = summarize_run(run, window=(100, 600), energy_window=(500, 600))
    steady = s.where(~s["state_is_transient"], drop=True)
    assert list(steady["state_mode"].values) == ["NRM", "PRM"]
    assert list(steady["state_n_resonant"].values) == [0, 2]
    switch = int(steady["state_start"].values[1])
    assert abs(switch - 300) <= 2
    assert s["window_spans_switch"].item()
    assert not s["energy_window_spans_switch"].item()
    final = s["window_final_state"].item()
    assert s["state_mode"].values[final] == "PRM" and s["final_state_n_resonant"].item() == 2
    # per-state energies separate what the window mixes
    np.testing.assert_allclose(steady["state_E_t"].values,
                               [energy[switch - 250:switch].mean(), energy[switch:].mean()], rtol=0.03)
    assert s["state_E_t_over_nE1"].values[final] == pytest.approx(1.0, rel=0.01)
    # the window mixes both: classified over 500 periods, 200 disordered
    assert s["impact_phase_resultant"].values.max() < 0.9 and s["mode"].item() == "NRM"
    # the final state's scalars are its row of the state table, which a sweep keeps
    assert s["final_state_mode_index"].item() == 1
    assert (s["final_state_start"].item(), s["final_state_end"].item()) == (switch, 600)
    assert s["final_state_E_t"].item() == s["state_E_t"].values[final]
    assert s["final_state_E_t_over_N2"].item() == pytest.approx(s["final_state_E_t"].item() / 9)
    np.testing.assert_allclose(s["final_state_mean_impact_phase"].values, list(LOCKED_PHASE.values()),
                               atol=0.005)
    assert (s["final_state_impact_phase_resultant"].values > 0.99).all()
    np.testing.assert_allclose(s["final_state_impact_phase_lag"].values, [0.02, 0.02], atol=0.005)
    # a window inside the locked state sees no switch
    late = summarize_run(run, window=(350, 600), energy_window=(500, 600))
    assert not late["window_spans_switch"].item() and late["mode"].item() == "PRM"


def test_n_jumps_by_one():
    rng = np.random.default_rng(4)
    scene = synthetic_scene(N=5)
    first = locked_block(rng, 250, 1, scene)
    second = locked_block(rng, 350, 2, scene)
    counts, phases, energy = (np.concatenate(pair) for pair in zip(first, second))
    s = summarize_run(synthetic_run(scene, counts, phases, energy), window=(100, 600),
                      energy_window=(500, 600))
    steady = s.where(~s["state_is_transient"], drop=True)
    assert list(steady["state_n_resonant"].values) == [1, 2]
    assert abs(int(steady["state_start"].values[1]) - 250) <= 1
    assert s["n_switches"].item() == 1 and s["window_spans_switch"].item()
    assert s["final_state_mode"].item() == "PRM"
    # each segment's evidence is kept: every segment locked at both walls
    assert (s["segment_impact_phase_resultant"].values[s["segment_n_resonant"].values >= 0] > 0.99).all()


@pytest.mark.parametrize("name, window, energy_window", [
    ("window", (500, 1000), (550, 600)), ("energy_window", (100, 600), (900, 1000)),
    ("window", (300, 200), (500, 600))])
def test_window_outside_the_run_is_refused(name, window, energy_window):
    rng = np.random.default_rng(5)
    scene = synthetic_scene()
    run = synthetic_run(scene, *locked_block(rng, 600, 3, scene))
    with pytest.raises(ValueError, match=rf"^{name} = .*600, the run's length"):
        summarize_run(run, window=window, energy_window=energy_window)


def test_window_in_unrecorded_transient_is_refused():
    rng = np.random.default_rng(6)
    scene = synthetic_scene()
    counts, phases, energy = locked_block(rng, 600, 3, scene)
    counts[:200] = -1
    phases[:200] = np.nan
    run = synthetic_run(scene, counts, phases, energy)
    with pytest.raises(ValueError, match="window .*period 200.*transient_periods"):
        summarize_run(run, window=(100, 600), energy_window=(500, 600))
    s = summarize_run(run, window=(200, 600), energy_window=(500, 600))
    assert s["state_is_transient"].values[0] and s["state_end"].values[0] >= 200
    assert s["mode"].item() == "CRM"


@pytest.mark.parametrize("unrecorded, window, energy_window", [
    (0, [300, 600], [540, 600]), (400, [400, 600], [540, 600])])
def test_windows_left_out_are_the_second_half_from_the_first_recorded_period_and_the_last_tenth(
        unrecorded, window, energy_window):
    rng = np.random.default_rng(7)
    scene = synthetic_scene()
    counts, phases, energy = locked_block(rng, 600, 3, scene)
    counts[:unrecorded] = -1
    phases[:unrecorded] = np.nan
    s = summarize_run(synthetic_run(scene, counts, phases, energy))
    assert s.attrs["analysis_window"] == window and s.attrs["energy_window"] == energy_window
    explicit = summarize_run(synthetic_run(scene, counts, phases, energy), window=window, energy_window=energy_window)
    assert float(s["E_t"]) == float(explicit["E_t"]) and int(s["n_resonant"]) == int(explicit["n_resonant"])


def test_summary_carries_the_run_attributes_and_survives_netcdf(tmp_path):
    from granpipe.datasets import open_dataset, write_netcdf

    rng = np.random.default_rng(7)
    scene = synthetic_scene(Gamma=17.5)
    run = synthetic_run(scene, *locked_block(rng, 600, 3, scene))
    s = summarize_run(run, window=(100, 600), energy_window=(500, 600))
    assert s.attrs["Gamma"] == 17.5 and s.attrs["N"] == 3 and s.attrs["scene"] == run.attrs["scene"]
    assert all("units" in var.attrs and "long_name" in var.attrs for var in s.variables.values())
    back = open_dataset(write_netcdf(s, tmp_path / "summary.nc"))
    assert back["mode"].item() == "CRM" and list(back["state_mode"].values) == list(s["state_mode"].values)
    assert bool(back["phase_locked"].values.all())


def test_run_without_episodes_has_nan_contact_durations():
    rng = np.random.default_rng(8)
    scene = synthetic_scene(N=3, periods=200)
    run = synthetic_run(scene, *locked_block(rng, 200, 3, scene))
    run = run.drop_vars([name for name in run.data_vars if name.startswith("episode_")])
    s = summarize_run(run, window=(50, 200), energy_window=(150, 200))
    assert s["mode"].item() == "CRM"
    for name in ("contact_episodes", "contact_duration_T", "contact_duration_ratio"):
        assert np.isnan(s[name].values).all(), name
    assert "no contact episodes" in s.attrs["contact_durations"]
