"""Continue a run from where it ended (issue 11, item 1).

* 1000 periods in one run against 600 continued for 400 (the continued run
  read back from its file), both integrators: every per-period variable of
  periods 600..999, every impact and episode in them, a trajectory window and
  the final state are bit-identical. The event integrator runs at the paper's
  point (N = 5, phi = 0.5, f = 50 Hz, Gamma = 20); the reference one on a
  cheap chain, N = 2 at dt = 5e-7 s (the step guard allows up to 7.0e-7 s
  there; T / dt = 40000 steps a period, about 1 s for 1000 periods).
* A continued run with a new Gamma: the walls stay where they were, the
  chain's energy is continuous across the boundary and the balance closes in
  every period, for a chain pressed onto the left wall by gravity (a wall
  contact open at the boundary, so the drive's change acts at once).
* What a continued scene may not change is refused by name, before any work.
* The final state's digest changes with any part of the state and nothing else.
* ``granpipe simulate --continue-from``: the same through the command line,
  and a clear error (exit 2, no traceback) for a file it cannot continue.
"""

from __future__ import annotations

import math
import re

import numpy as np
import pytest
import xarray as xr

from granpipe import cli, restart
from granpipe.analysis import summarize_run
from granpipe.datasets import open_dataset, write_netcdf
from granpipe.variables import REGISTRY, RUN_STATE_VARIABLES
from granpipe.kernels import layout as L
from granpipe.scene import Scene
from granpipe.simulate import final_state_digest, simulate

PER_PERIOD = ("energy_start", "kinetic_energy", "elastic_energy", "wall_work", "dissipated_energy",
              "impact_count", "largest_impact_phase", "largest_impact_force")
IMPACTS = ("impact_wall", "impact_time", "impact_force", "impact_period", "impact_phase")
EPISODES = ("episode_contact", "episode_start", "episode_end", "episode_peak_force", "episode_peak_time",
            "episode_entry_speed", "episode_exit_speed", "episode_max_overlap")
TRAJECTORY = ("time", "x", "v", "wall_position", "wall_force")
CHAINS = {
    "event": {"integration": {"integrator": "event"}},
    "verlet": {"grains": {"N": 2}, "integration": {"integrator": "verlet", "dt_s": 5e-7}},
}


def _scene(chain: str, periods: int, transient: int, window: tuple[float, float] | None) -> Scene:
    data = CHAINS[chain]
    return Scene.from_dict({
        **data, "integration": {**data["integration"], "periods": periods, "transient_periods": transient},
        "observables": {"trajectory_windows": [list(window)] if window else [],
                        "trajectory_interval_s": 1e-4}})


def _round_trip(ds: xr.Dataset, tmp_path, name: str) -> xr.Dataset:
    return open_dataset(write_netcdf(ds, tmp_path / name))


def _final(ds: xr.Dataset) -> dict[str, bytes]:
    return {name: ds[name].values.tobytes() for name in ds.data_vars if name.startswith("final_")}


def _same_bytes(a: xr.Dataset, b: xr.Dataset, names) -> None:
    for name in names:
        assert a[name].dtype == b[name].dtype, name
        assert a[name].values.tobytes() == b[name].values.tobytes(), f"{name} differs"


@pytest.mark.parametrize("chain", list(CHAINS))
def test_1000_periods_equal_600_continued_for_400_bit_for_bit(chain, tmp_path):
    whole = simulate(_scene(chain, 1000, 500, (995, 1000)), progress=False)
    first = simulate(_scene(chain, 600, 500, None), progress=False)
    second = simulate(_scene(chain, 400, 0, (395, 400)), progress=False,
                      continue_from=_round_trip(first, tmp_path, "first.nc"))

    assert second.period.values.tolist() == list(range(600, 1000))
    tail = whole.sel(period=slice(600, None))
    _same_bytes(tail, second, PER_PERIOD)
    assert (second.impact_count.values >= 0).all()   # no transient in the continued run

    t0 = 600 / 50.0
    later = whole.isel(impact=whole.impact_time.values >= t0)
    assert later.sizes["impact"] > 1000
    _same_bytes(later, second, IMPACTS)
    # a continued run records the episodes that start in it (record_from = its start)
    begun = whole.isel(episode=whole.episode_start.values >= t0)
    assert begun.sizes["episode"] > 1000
    _same_bytes(begun, second, EPISODES)
    assert second.sizes["time"] > 900
    _same_bytes(whole, second, TRAJECTORY)

    assert _final(whole) == _final(second)
    assert int(second.final_period) == 1000
    assert final_state_digest(whole) == final_state_digest(second)
    assert second.attrs["continued_from_period"] == 600
    assert second.attrs["continued_from_digest"] == final_state_digest(first)
    assert restart.state_digest(second, "start") == final_state_digest(first)
    assert "start_x" not in whole and "continued_from_period" not in whole.attrs
    assert 0 < second.attrs["kernel_steps"] < whole.attrs["kernel_steps"]


def test_a_continued_run_continues_again(tmp_path):
    """600 + 200 + 200 periods are the 1000 as well (the event integrator at the paper's point)."""
    whole = simulate(_scene("event", 1000, 0, None), progress=False)
    run = simulate(_scene("event", 600, 0, None), progress=False)
    for start in (600, 800):
        run = simulate(_scene("event", 200, 0, None), progress=False,
                       continue_from=_round_trip(run, tmp_path, f"{start}.nc"))
        assert run.period.values[0] == start
        _same_bytes(whole.sel(period=slice(start, start + 199)), run, PER_PERIOD)
    assert _final(whole) == _final(run)


def test_a_continued_run_counts_its_transient_and_windows_from_its_own_start():
    first = simulate(_scene("event", 20, 0, None), progress=False)
    second = simulate(_scene("event", 10, 4, (6, 8)), progress=False, continue_from=first)
    counts = second.impact_count.values
    assert (counts[:4] == -1).all() and (counts[4:] >= 0).all()
    assert second.episode_start.values.min() >= 24 / 50.0
    assert second.impact_time.values.min() >= 24 / 50.0
    t = second.time.values
    assert 26 / 50.0 <= t[0] < 26 / 50.0 + 1e-4 and 28 / 50.0 - 1e-4 <= t[-1] < 28 / 50.0
    summary = summarize_run(second, window=(4, 10), energy_window=(5, 10))
    assert int(summary.n_resonant) >= 0


def test_summarize_run_finds_the_contacts_of_a_continued_run():
    first = simulate(_scene("event", 20, 0, None), progress=False)
    second = simulate(_scene("event", 10, 0, None), progress=False, continue_from=first)
    summary = summarize_run(second, window=(0, 10), energy_window=(5, 10))
    assert (summary.contact_episodes.values > 0).all()


# --- a new drive at the boundary -----------------------------------------------------------------------

PRESSED = {"drive": {"Gamma": 2.0}, "effects": {"gravity": True, "gravity_m_s2": -200.0},
           "observables": {"trajectory_interval_s": 2e-5}}
"""Gravity (20 g against the walls' 2 g) holds the chain on the left wall. (A window that
ends where such a run ends once hung the event integrator:
tests/test_hard_cases.py::test_pressed_chain_with_a_window_to_the_run_s_end_returns.)"""


def _pressed(integrator: str, gamma: float, periods: int, window) -> Scene:
    return Scene.from_dict({**PRESSED, "drive": {"Gamma": gamma},
                            "integration": {"integrator": integrator, "periods": periods},
                            "observables": {**PRESSED["observables"], "trajectory_windows": [window]}})


def _residual(ds: xr.Dataset) -> tuple[np.ndarray, float]:
    """Each period's energy balance residual [J], and its scale (the largest term)."""
    gain = ds.wall_work.sum("wall").values + ds.gravity_work.values - ds.dissipated_energy.values
    e = ds.energy_start.values
    scale = max(np.abs(ds.wall_work.values).max(), np.abs(ds.gravity_work.values).max(),
                np.abs(ds.dissipated_energy.values).max())
    return e[1:] - e[:-1] - gain[:-1], scale


@pytest.mark.parametrize("integrator", ["event", "verlet"])
def test_a_new_gamma_keeps_the_walls_and_the_energy_continuous(integrator):
    """Tolerances: the balance as tests/test_event.py (2e-5 of the largest term).
    Verlet's residual in the first period, 1e-8 of that scale as in its other
    periods, is held to 1e-7: had its first step started from the old drive's
    wall power and dissipation rate (carried in the state), it would be 0.5 dt
    F dv_wall, 6e-6 of the scale here."""
    parent = simulate(_pressed(integrator, 2.0, 3, [2, 2.5]), progress=False)
    child = simulate(_pressed(integrator, 6.0, 3, [0, 0.5]), progress=False, continue_from=parent)
    assert (parent.final_contact_phase.values[0] != L.PHASE_OPEN)   # the left wall contact is closed
    residual, scale = _residual(child)
    assert np.abs(residual).max() < 2e-5 * scale
    if integrator == "verlet":
        assert abs(residual[0]) < 1e-7 * scale
    end_energy = (parent.energy_start.values[-1] + parent.wall_work.values[-1].sum()
                  + parent.gravity_work.values[-1] - parent.dissipated_energy.values[-1])
    assert abs(child.energy_start.values[0] - end_energy) < 2e-5 * scale
    # the left wall at the child's first sample: at rest position at the boundary, then A' sin(omega t')
    omega = 2 * math.pi * 50.0
    t1 = child.time.values[0] - 3 / 50.0
    amplitude = 6.0 * 9.81 / omega**2
    assert 0 <= t1 < 2e-5 + 1e-12
    assert child.wall_position.values[0, 0] == pytest.approx(amplitude * math.sin(omega * t1), abs=1e-15)


@pytest.mark.parametrize("integrator", ["event", "verlet"])
def test_eta_sep_may_change_and_the_balance_still_closes(integrator):
    parent = simulate(_pressed(integrator, 2.0, 2, [1, 1.5]), progress=False)
    scene = _pressed(integrator, 2.0, 2, [0, 1]).replace(contact={"eta_sep": 0.7})
    child = simulate(scene, progress=False, continue_from=parent)
    residual, scale = _residual(child)
    assert np.abs(residual).max() < 2e-5 * scale
    if integrator == "verlet":
        assert abs(residual[0]) < 1e-7 * scale


# --- refusals ---------------------------------------------------------------------------------------------

REFUSED = {
    "grains.N": {"grains": {"N": 6}},
    "grains.diameter_m": {"grains": {"diameter_m": 4e-3}},
    "grains.density_kg_m3": {"grains": {"density_kg_m3": 2500.0}},
    "tube.phi": {"tube": {"phi": 0.6}},
    "drive.frequency_Hz": {"drive": {"frequency_Hz": 25.0}},
    "integration.integrator": {"integration": {"integrator": "verlet"}},
    "contact.switch": {"contact": {"switch": "hysteresis"}},
    "contact.switch_width_m_s": {"contact": {"switch_width_m_s": 2e-3}},
    "effects.gravity": {"effects": {"gravity": True}},
    "contact.eta_sep": {"contact": {"eta_sep": 1.0}},
}


@pytest.fixture(scope="module")
def short_run():
    return simulate(Scene.from_dict({"integration": {"periods": 4}}), progress=False)


@pytest.mark.parametrize("name", list(REFUSED))
def test_a_change_that_makes_the_state_meaningless_is_refused_by_name(name, short_run, monkeypatch):
    scene = Scene.from_dict({"integration": {"periods": 2}}).replace(**REFUSED[name])
    monkeypatch.setattr("granpipe.simulate.run_kernel", lambda *a, **k: pytest.fail("work was done"))
    with pytest.raises(restart.ContinuationError, match=re.escape(name)):
        simulate(scene, continue_from=short_run)


def test_verlet_keeps_its_step():
    parent = simulate(_scene("verlet", 2, 0, None), progress=False)
    scene = _scene("verlet", 2, 0, None).replace(integration={"dt_s": 4e-7})
    with pytest.raises(restart.ContinuationError, match="integration.dt_s"):
        simulate(scene, continue_from=parent)


ALLOWED = {
    "Gamma": {"drive": {"Gamma": 25.0}},
    "amplitude": {"drive": {"amplitude_m": 1e-3}},
    "eta_sep": {"contact": {"eta_sep": 0.8}},
    "contact_steps": {"integration": {"contact_steps": 64, "closed_form_pairs": False}},
    "event's dt_s (unused)": {"integration": {"dt_s": 1e-7}},
    "observables": {"observables": {"episodes": False, "peak_drop_ratio": 0.3,
                                    "trajectory_windows": [[0, 1]]}},
    "initial (ignored)": {"initial": {"velocities_m_s": [0.1, 0, 0, 0, 0]}},
}


@pytest.mark.parametrize("name", list(ALLOWED))
def test_what_may_change_is_accepted(name, short_run):
    scene = Scene.from_dict({"integration": {"periods": 2}}).replace(**ALLOWED[name])
    ds = simulate(scene, progress=False, continue_from=short_run)
    assert ds.period.values.tolist() == [4, 5]
    assert ds.start_x.values.tobytes() == short_run.final_x.values.tobytes()


def test_a_run_that_ended_inside_a_period_is_not_continued():
    parent = simulate(Scene.from_dict({"integration": {"periods": 2, "duration_s": 0.03}}), progress=False)
    with pytest.raises(restart.ContinuationError, match="ended inside a period"):
        simulate(Scene.from_dict({"integration": {"periods": 2}}), continue_from=parent)


def test_a_dataset_without_a_final_state_is_refused(short_run):
    with pytest.raises(restart.ContinuationError, match="no final state"):
        simulate(Scene(), continue_from=short_run.drop_vars("final_v"))
    with pytest.raises(restart.ContinuationError, match="run Dataset"):
        simulate(Scene(), continue_from=xr.Dataset())
    damaged = short_run.assign(final_x=("contact", np.zeros(6)))
    with pytest.raises(restart.ContinuationError, match="damaged"):
        simulate(Scene(), continue_from=damaged)


# --- the state's variables and digest --------------------------------------------------------------------

def test_every_part_of_the_kernel_state_is_stored_and_registered():
    named = {getattr(L, name) for name in dir(L) if name.startswith("KS_")}
    for field, prefix in (("contacts", "CS_"), ("detectors", "PS_"), ("scalars", "KS_"), ("counters", "SC_")):
        columns = {getattr(L, name) for name in dir(L) if name.startswith(prefix)}
        stored = {column for _, f, column in restart.STATE_PARTS if f == field}
        assert stored == columns, field
    assert named
    stored_names = [name for name, _, _ in restart.STATE_PARTS] + [restart.PERIOD]
    assert stored_names == [row[0] for row in RUN_STATE_VARIABLES]
    for name in stored_names:
        assert f"final_{name}" in REGISTRY and f"start_{name}" in REGISTRY


def test_the_digest_changes_with_the_state_and_nothing_else(short_run, tmp_path):
    digest = final_state_digest(short_run)
    assert re.fullmatch(r"[0-9a-f]{64}", digest)
    assert final_state_digest(_round_trip(short_run, tmp_path, "run.nc")) == digest
    other = short_run.assign(energy_start=short_run.energy_start * 2)
    other.attrs["Gamma"] = 99.0
    assert final_state_digest(other) == digest
    for name in _final(short_run):
        values = short_run[name].values.copy()
        flat = values.reshape(-1)
        if values.dtype.kind == "i":
            flat[0] += 1
        else:   # the next float up (next_sample_time is inf when no window is left: take 0)
            flat[0] = np.nextafter(flat[0], np.inf) if np.isfinite(flat[0]) else 0.0
        assert final_state_digest(short_run.assign({name: (short_run[name].dims, values)})) != digest, name


def test_every_run_file_holds_its_final_state_with_cf_attributes(short_run):
    for name, dims, units, *_ in RUN_STATE_VARIABLES:
        var = short_run[f"final_{name}"]
        assert var.dims == dims and var.attrs["units"] == units and var.attrs["long_name"]
    assert short_run.sizes["contact"] == 6
    assert short_run.final_time.values == pytest.approx(4 / 50.0, abs=0)


# --- the command line ----------------------------------------------------------------------------------

def test_cli_continues_a_run_with_a_new_gamma(tmp_path, capsys):
    first = tmp_path / "run.nc"
    assert cli.main(["simulate", "--periods", "6", "--transient", "2", "--trajectory", "5:6",
                     "--progress", "-o", str(first)]) == 0
    nxt = tmp_path / "next.nc"
    assert cli.main(["simulate", "--continue-from", str(first), "--periods", "3", "--gamma", "22",
                     "--no-progress", "-o", str(nxt)]) == 0
    parent, ds = open_dataset(first), open_dataset(nxt)
    assert ds.period.values.tolist() == [6, 7, 8]
    assert ds.attrs["Gamma"] == 22.0 and ds.attrs["continued_from_digest"] == final_state_digest(parent)
    assert (ds.impact_count.values >= 0).all() and "time" not in ds.coords   # no transient, no window
    assert ds.start_v.values.tobytes() == parent.final_v.values.tobytes()


@pytest.mark.parametrize("case", ["missing", "damaged", "not granpipe", "no final state", "refused change"])
def test_cli_refuses_what_it_cannot_continue_with_exit_2(case, tmp_path, capsys, short_run):
    path = tmp_path / "in.nc"
    options = ["--periods", "2"]
    if case == "damaged":
        path.write_bytes(b"\x89HDF\r\n\x1a\n" + b"no netCDF here" * 8)
    elif case == "not granpipe":
        xr.Dataset({"a": ("x", [1.0])}).to_netcdf(path)
    elif case == "no final state":
        write_netcdf(short_run.drop_vars([n for n in short_run.data_vars if n.startswith("final_")]), path)
    elif case == "refused change":
        write_netcdf(short_run, path)
        options += ["--n", "4"]
    out = tmp_path / "out.nc"
    assert cli.main(["simulate", "--continue-from", str(path), *options, "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("granpipe: error:") and "Traceback" not in err
    assert {"missing": "no such file", "damaged": "not a readable netCDF", "not granpipe": "not written by granpipe",
            "no final state": "no final state", "refused change": "grains.N"}[case] in err
    assert not out.exists()
