"""granpipe.workflow and granpipe.tempfiles as plain functions: the workflow's
points, studies, batches, file names, parse-time checks, integrity test and
temporary-file rule, without Snakemake (tests/test_workflow.py runs them
through it)."""

from __future__ import annotations

import math
import os
import subprocess
import sys
import time
from pathlib import Path

import netCDF4
import pytest
import yaml

from config_files import merged_config
from granpipe import tempfiles
from granpipe.workflow import FIGURES, ConfigError, Plan, Point, validate_schema
from granpipe.workflow.config import axis_values, range_count
from granpipe.workflow.integrity import damage, damaged_files
from granpipe.workflow.plan import DIRECTIONS, bin_id, grid_points, merge_observables, point_scene, scan_id
from granpipe.workflow.sources import source_hash

REPO = Path(__file__).resolve().parents[1]
SCHEMA = REPO / "workflow" / "schemas" / "config.schema.yaml"
LIMIT = 100_000


def grid(**axes):
    return {"Gamma": [20], "phi": [0.5], "N": [5], "f": [50], **axes}


# --- axes and ranges -----------------------------------------------------------

def test_axis_joins_ranges_and_numbers_sorted_unique():
    # 0.3 as a range's third value is 0.30000000000000004: rounding makes it 0.3
    assert axis_values([{"from": 0.1, "to": 0.5, "step": 0.1}, 0.3, 0.05], "a", LIMIT) == [
        0.05, 0.1, 0.2, 0.3, 0.4, 0.5]
    assert axis_values([{"from": 5, "to": 5, "step": 1}], "a", LIMIT) == [5]


@pytest.mark.parametrize("item, needle", [
    ({"from": 24, "to": 16, "step": 4}, "runs backwards"),
    ({"from": 16, "to": 24, "step": 0}, "step must be > 0"),
    ({"from": 16, "to": 24, "step": -4}, "step must be > 0"),
    ({"from": 16, "to": 25, "step": 4}, "use to = 24 or 28"),
    ({"from": 16, "to": float("inf"), "step": 4}, "finite"),
])
def test_a_range_that_is_not_one_is_refused_naming_its_key(item, needle):
    with pytest.raises(ConfigError, match=needle) as err:
        grid_points(grid(Gamma=[1, item]), "studies.fig3_phase.grid", LIMIT)
    assert str(err.value).startswith("studies.fig3_phase.grid.Gamma[1] = {from:")


def test_a_huge_range_is_refused_without_listing_it():
    # 1e15 values: listing them would never end, counting them is one division
    with pytest.raises(ConfigError, match=r"studies.fig5_energy.grid.Gamma: 999999999999001 values, more than "
                                          r"limits.points_per_study = 100000"):
        grid_points(grid(Gamma=[{"from": 1, "to": 1e12, "step": 0.001}]), "studies.fig5_energy.grid", LIMIT)
    assert range_count({"from": 1, "to": 100000, "step": 0.001}, "x") == 99_999_001


def test_a_grid_over_the_limit_is_refused_naming_the_axes_and_the_limit_can_be_raised():
    big = grid(Gamma=[{"from": 1, "to": 1000, "step": 1}], phi=[{"from": 0.01, "to": 0.99, "step": 0.01}],
               N=[1, 2])
    with pytest.raises(ConfigError, match=r"studies.fig6.grid: 198000 points \(1000 Gamma x 99 phi x 2 N x 1 f\)"):
        grid_points(big, "studies.fig6.grid", LIMIT)
    assert len(grid_points(big, "studies.fig6.grid", 200_000)) == 198_000
    # a list of grids whose union is over the limit
    with pytest.raises(ConfigError, match=r"studies.fig7.grid: 20 points, more than limits.points_per_study = 15"):
        grid_points([grid(Gamma=list(range(10))), grid(Gamma=list(range(10, 20)))], "studies.fig7.grid", 15)


@pytest.mark.parametrize("bad, needle", [
    (grid(phi=[]), r"studies.s.grid.phi: the axis is empty"),
    ([], r"studies.s.grid: the list of grids is empty"),
])
def test_empty_grids_are_refused(bad, needle):
    with pytest.raises(ConfigError, match=needle):
        grid_points(bad, "studies.s.grid", LIMIT)


def test_a_fractional_grain_count_is_refused_by_the_scene_naming_the_point():
    config = merged_config("config.yaml", "smoke.yaml")
    config["studies"]["fig5_energy"]["grid"]["N"] = [2.5]
    with pytest.raises(ConfigError, match=r"^scene\.grains\.N = 2\.5: .*integer.* \(at Gamma = 16, phi = 0\.5, "
                                          r"N = 2\.5, f = 50 of studies fig5_energy\)"):
        Plan.from_config(config)


def test_an_integral_float_n_names_the_same_point_and_files():
    (point,) = grid_points(grid(N=[5.0]), "g", LIMIT)
    assert point == Point(20, 0.5, 5, 50) and isinstance(point.N, int)
    assert scan_id(point) == "f50_N5_phi0.5"


def test_bins_are_fixed_intervals_of_gamma():
    assert bin_id(Point(0.3, 0.5, 5, 50), 0.1) == "b003"  # 0.3 / 0.1 = 2.9999999999999996
    assert bin_id(Point(39.5, 0.5, 5, 50), 20.0) == "b001"
    assert bin_id(Point(40.0, 0.5, 5, 50), 20.0) == "b002"


# --- observables and scenes ----------------------------------------------------

def test_merged_observables_give_every_study_what_it_asked_for():
    merged = merge_observables([
        {"episodes": False, "trajectory_windows": [[995, 1000]], "trajectory_interval_s": 1e-4},
        {"episodes": True, "trajectory_windows": [[999, 1000], [995, 1000]], "trajectory_interval_s": 5e-7},
        {},
    ])
    assert merged == {"episodes": True, "trajectory_windows": [[995, 1000], [999, 1000]],
                      "trajectory_interval_s": 5e-7}


def test_point_scene_sets_the_point_on_the_base_and_leaves_the_config_alone():
    base = {"grains": {"diameter_m": 4e-3}, "observables": {"episodes": False}}
    scene = point_scene(base, Point(17.5, 0.4, 3, 25), [{"episodes": True}])
    assert scene["grains"]["N"] == 3 and scene["grains"]["diameter_m"] == 4e-3
    assert scene["tube"]["phi"] == 0.4
    assert (scene["drive"]["Gamma"], scene["drive"]["frequency_Hz"]) == (17.5, 25)
    assert scene["observables"]["episodes"] is True
    assert base == {"grains": {"diameter_m": 4e-3}, "observables": {"episodes": False}}


def test_a_point_no_scene_can_be_made_of_names_the_key_the_point_and_its_studies():
    config = merged_config("config.yaml", "smoke.yaml")
    config["scene"]["integration"]["dt"] = 1e-8
    with pytest.raises(ConfigError, match=r"^scene\.integration\.dt = .*unknown key.*"
                                          r"\(at Gamma = 15, phi = 0.5, N = 5, f = 50 of studies fig2_positions\)"):
        Plan.from_config(config)


def test_analysis_windows_outside_the_recorded_run_are_refused():
    config = merged_config("config.yaml", "smoke.yaml")
    config["analysis"]["energy_window"] = [30, 41]
    with pytest.raises(ConfigError, match=r"^analysis.energy_window = \[30, 41\]: needs "
                                          r".* <= scene.integration.periods = 40$"):
        Plan.from_config(config)


def test_a_study_s_own_windows_reach_its_runs_alone_and_are_checked_against_its_length():
    config = merged_config("config.yaml", "smoke.yaml")
    plan = Plan.from_config(config)
    assert plan.scan_analysis("f50_N5_phi0.5_p60t40") == {"window": [40, 60], "energy_window": [50, 60]}
    # every other scan, the occupation study's long runs too, keeps the config's windows
    assert {plan.scan_analysis(scan)["window"][1] for scan, _ in plan.batches
            if not scan.endswith("_p60t40")} == {40}
    config["studies"]["coexistence"]["analysis"]["energy_window"] = [30, 50]
    with pytest.raises(ConfigError, match=r"^studies.coexistence.analysis.energy_window = \[30, 50\]: needs "
                                          r"studies.coexistence.transient_periods = 40 <= start"):
        Plan.from_config(config)


def test_two_studies_reading_the_same_runs_over_different_windows_are_refused():
    config = merged_config("config.yaml", "smoke.yaml")
    config["studies"]["extra"] = {"grid": {"Gamma": [16], "phi": [0.5], "N": [1], "f": [50]},
                                  "periods": 60, "transient_periods": 40}
    with pytest.raises(ConfigError, match=r"^analysis \(for studies.extra\) = \{'window': \[20, 40\].*"
                                          r"but studies.coexistence.analysis = \{'window': \[40, 60\].*"
                                          r"60 periods, 40 transient"):
        Plan.from_config(config)
    config["studies"]["extra"]["analysis"] = {"window": [40, 60], "energy_window": [50, 60]}
    assert Plan.from_config(config).scan_analysis("f50_N1_phi0.5_p60t40")["window"] == [40, 60]


# --- the plan -------------------------------------------------------------------

def test_plan_of_the_smoke_config_batches_and_names_files():
    plan = Plan.from_config(merged_config("config.yaml", "smoke.yaml"))
    # Gamma = 20 serves Figs. 2-6: one point, one scene recording what Figs. 2 and 4 both ask for
    shared = plan.scenes[Point(20, 0.5, 5, 50)]["observables"]
    assert shared["trajectory_windows"] == [[38, 40], [39, 40]] and shared["episodes"] is True
    assert plan.batches[("f50_N5_phi0.5", "b002")] == [Point(20, 0.5, 5, 50), Point(24, 0.5, 5, 50)]
    # fig6 asks Gamma = 24 of N = 5 for 2 replicas; the coexistence study's 3 are runs of its own length
    assert sorted(plan.batch_runs("f50_N5_phi0.5", "b002")) == ["G20_r0", "G24_r0", "G24_r1"]
    assert sorted(plan.batch_runs("f50_N5_phi0.5_p60t40", "b002")) == [f"G{g}_r{r}" for g in (20, 24)
                                                                       for r in range(3)]
    assert plan.study_batches("runs", "fig3_phase") == ["results/runs/f50_N5_phi0.5/b001.nc",
                                                       "results/runs/f50_N5_phi0.5/b002.nc"]
    assert plan.study_files("summaries", "fig3_phase") == [
        f"results/summaries/f50_N5_phi0.5/{b}.nc::G{g}_r0" for b, g in (("b001", 16), ("b002", 20), ("b002", 24))]
    assert plan.study_replica_files("summaries", "coexistence")[:3] == [
        f"results/summaries/f50_N2_phi0.5_p60t40/b001.nc::G16_r{r}" for r in range(3)]
    targets = plan.targets()
    assert "results/figures/fig8_accuracy_cost.png" in targets
    # 12 batches of the scene's runs, 4 of the coexistence study's and the occupation study's one
    assert sum(t.startswith("results/runs/") for t in targets) == len(plan.batches) == 17
    # a sweep up and down for each of the coexistence study's two scans
    assert sorted(t for t in targets if t.startswith("results/continuation/")) == [
        f"results/continuation/coexistence/f50_N{n}_phi0.5_p60t40/{d}/{stage}.nc" for n in (2, 5)
        for d in ("down", "up") for stage in ("runs", "summaries")]
    steps = plan.sweep_steps("coexistence", "f50_N5_phi0.5_p60t40", "down")
    assert [step["Gamma"] for step in steps] == [24, 20, 16]
    assert steps[0]["seeds"] == [] and len(steps[1]["seeds"]) == 3
    assert steps[1]["seeds"][0]["summary"] == "results/summaries/f50_N5_phi0.5_p60t40/b002.nc::G24_r0"


def test_each_figure_reads_what_the_figure_table_names():
    """granpipe.workflow.figures: datasets by name, Figs. 2 and 4 the runs of their own study,
    captions their datasets or their study's summaries (the batch files as inputs, the runs as params)."""
    plan = Plan.from_config(merged_config("config.yaml", "smoke.yaml"))
    fig2_batches = ["results/runs/f50_N5_phi0.5/b001.nc", "results/runs/f50_N5_phi0.5/b002.nc"]
    assert plan.figure_inputs("fig2_positions") == {
        "runs": fig2_batches, "summaries": [b.replace("/runs/", "/summaries/") for b in fig2_batches]}
    assert plan.figure_runs("fig2_positions", "runs") == [
        f"results/runs/f50_N5_phi0.5/{b}.nc::G{g}_r0" for b, g in (("b001", 15), ("b002", 20))]
    assert plan.figure_runs("fig4_collisions", "summaries") == [] == plan.figure_runs("fig3_phase", "runs")
    assert plan.figure_inputs("fig3_phase") == {"sweep": "results/sweeps/fig3_phase.nc",
                                                "fit": "results/sweeps/fig3_phase_fit.nc"}
    assert plan.caption_inputs("fig4_collisions") == ["results/summaries/f50_N5_phi0.5/b002.nc"]
    assert plan.caption_datasets("fig4_collisions") == ["results/summaries/f50_N5_phi0.5/b002.nc::G20_r0"]
    assert plan.caption_inputs("fig9_hysteresis") == plan.caption_datasets("fig9_hysteresis") == [
        "results/sweeps/coexistence_states.nc", "results/sweeps/occupation.nc"]
    assert [t for t in plan.targets() if t.startswith("results/figures/")] == [
        f"results/figures/{figure}.{ext}" for figure in FIGURES for ext in ("pdf", "png")]


def test_the_schema_s_figure_options_are_the_figure_table_s():
    schema = yaml.safe_load(SCHEMA.read_text())["properties"]["figures"]
    assert schema["required"] == list(FIGURES) and set(schema["properties"]) == set(FIGURES)


def test_the_full_config_plan_is_what_the_readme_says():
    plan = Plan.from_config(merged_config("config.yaml"))
    # 957 points of the figures' studies, the occupation study's 4 N x 36 Gamma long runs in 12 batches,
    # and the coexistence study's 4 N x 36 Gamma read at period 2000 in 12 more
    assert (len(plan.scenes), len(plan.batches)) == (1245, 96)
    long = [p for p in plan.scenes if p.length]
    assert len(long) == 288 and {p.length for p in long} == {(20000, 0), (2000, 1500)}
    assert plan.replicas[Point(21, 0.5, 5, 50, (20000, 0))] == 4
    assert plan.replicas[Point(21, 0.5, 5, 50, (2000, 1500))] == 8
    assert plan.scan_analysis("f50_N5_phi0.5_p2000t1500") == {"window": [1500, 2000], "energy_window": [1900, 2000]}
    assert plan.scan_analysis("f50_N5_phi0.5") == {"window": [500, 1000], "energy_window": [900, 1000]}


def test_a_study_s_own_run_length_makes_points_and_scans_of_their_own():
    """The smoke occupation study's (12, 0.5, 3, 50) is not the scene's 40-period run."""
    config = merged_config("config.yaml", "smoke.yaml")
    config["studies"]["fig5_energy"]["grid"]["N"] = [2, 3, 5]   # the same point at the scene's length
    plan = Plan.from_config(config)
    short, long = Point(16, 0.5, 3, 50), Point(16, 0.5, 3, 50, (600, 0))
    assert plan.scenes[short]["integration"]["periods"] == 40
    assert plan.scenes[long]["integration"]["periods"] == 600
    assert plan.scenes[long]["integration"]["transient_periods"] == 0
    assert scan_id(long) == "f50_N3_phi0.5_p600t0" and plan.batch_of(short) == ("f50_N3_phi0.5", "b001")
    assert plan.study_replica_files("runs", "occupation") == [
        f"results/runs/f50_N3_phi0.5_p600t0/b001.nc::G{g}_r{r}" for g in (12, 16) for r in (0, 1)]
    assert "results/figures/fig11_residence.png" in plan.targets()


def test_occupation_runs_shorter_than_a_block_after_the_skip_are_refused():
    config = merged_config("config.yaml", "smoke.yaml")
    config["occupation"]["skip_periods"] = 590
    with pytest.raises(ConfigError, match=r"^studies.occupation.periods = 600: needs at least "
                                          r"occupation.skip_periods \+ occupation.block_periods = 615"):
        Plan.from_config(config)


FIG7_LONG = {"grid": {"Gamma": [16, 24], "phi": [0.5], "N": [1, 2], "f": [25, 50]}, "replicas": 2,
             "periods": 600, "transient_periods": 0, "occupation": True}
"""Long runs on the smoke config's Fig. 7 grid, read for occupation (as config/fig7_long.yaml)."""


def test_any_study_marked_for_occupation_gets_its_own_dataset_and_fig7_reads_it():
    config = merged_config("config.yaml", "smoke.yaml")
    config["studies"]["fig7_occupation"] = FIG7_LONG
    plan = Plan.from_config(config)
    assert set(plan.occupation_studies) == {"occupation", "fig7_occupation"}
    assert {"results/sweeps/occupation.nc", "results/sweeps/fig7_occupation.nc"} <= set(plan.targets())
    assert plan.figure_inputs("fig7_phase_diagram_N") == {
        "states": "results/sweeps/fig7_phase_diagram_N_states.nc", "occupation": "results/sweeps/fig7_occupation.nc"}
    assert plan.caption_datasets("fig7_phase_diagram_N")[-1] == "results/sweeps/fig7_occupation.nc"
    assert plan.study_replica_files("runs", "fig7_occupation")[:2] == [
        "results/runs/f25_N1_phi0.5_p600t0/b001.nc::G16_r0", "results/runs/f25_N1_phi0.5_p600t0/b001.nc::G16_r1"]
    without = Plan.from_config(merged_config("config.yaml", "smoke.yaml"))
    assert without.occupation_studies == ("occupation",)
    assert without.figure_inputs("fig7_phase_diagram_N") == {"states": "results/sweeps/fig7_phase_diagram_N_states.nc"}
    assert without.caption_datasets("fig7_phase_diagram_N") == ["results/sweeps/fig7_phase_diagram_N_states.nc"]


def _with_study(name, study):
    def change(config):
        config["studies"][name] = study
    return change


@pytest.mark.parametrize("change, message", [
    (lambda c: c["studies"]["occupation"].update(occupation=False),
     "studies.occupation.occupation: must be true: fig5_energy, fig9_hysteresis, fig10_occupation, "
     "fig11_residence read its runs as levels (results/sweeps/occupation.nc)"),
    (_with_study("fig7_occupation", {**FIG7_LONG, "occupation": False}),
     "studies.fig7_occupation.occupation: must be true: fig7_phase_diagram_N reads its runs as levels "
     "(results/sweeps/fig7_occupation.nc)"),
    (_with_study("fig7_occupation", {"grid": FIG7_LONG["grid"], "occupation": True}),
     "studies.fig7_occupation.occupation: a study read for occupation needs a run length of its own "
     "(studies.fig7_occupation.periods and transient_periods), so that its long runs are simulations apart "
     "from the other studies' points"),
    (lambda c: c["studies"]["fig3_phase"].update(periods=600, transient_periods=0, occupation=True),
     "studies.fig3_phase.occupation: fig3_phase is aggregated as a sweep (results/sweeps/fig3_phase.nc); "
     "read long runs for occupation in a study of their own"),
    (lambda c: c["studies"]["coexistence"].update(occupation=True),
     "studies.coexistence.occupation: coexistence has its states tabulated "
     "(results/sweeps/coexistence_states.nc); read long runs for occupation in a study of their own"),
    (_with_study("fig7_occupation", {**FIG7_LONG, "periods": 200}),
     "studies.fig7_occupation.periods = 200: needs at least occupation.skip_periods + "
     "occupation.block_periods = 225, so that a run holds one block to read"),
])
def test_a_bad_occupation_study_is_refused_by_name(change, message):
    config = merged_config("config.yaml", "smoke.yaml")
    change(config)
    with pytest.raises(ConfigError) as err:
        Plan.from_config(config)
    assert str(err.value) == message


# --- every run's memory against its job's -------------------------------------------

def _estimate_bytes(scene: dict, first_period: int = 0) -> int:
    from granpipe.resources import estimate_memory
    from granpipe.scene import Scene

    return estimate_memory(Scene.from_dict(scene), first_period).total_bytes


def _mem_mb_for(nbytes: int) -> int:
    """The least mem_mb whose share a run may plan to use holds nbytes."""
    from granpipe.resources import AVAILABLE_FRACTION, MB

    return math.ceil(nbytes / AVAILABLE_FRACTION / MB)


def test_a_study_is_held_to_its_largest_run_with_what_its_shared_points_record():
    """Fig. 2's Gamma = 20 is also Fig. 4's, whose episodes and fine trajectory it
    records: that run sizes the study, and the bound is half the job's mem_mb."""
    config = merged_config("config.yaml", "smoke.yaml")
    plan = Plan.from_config(config)
    shared = _estimate_bytes(plan.scenes[Point(20, 0.5, 5, 50)])
    assert shared > 10 * _estimate_bytes(plan.scenes[Point(15, 0.5, 5, 50)])
    config["resources"]["simulate"]["mem_mb"] = _mem_mb_for(shared)
    Plan.from_config(config)
    config["resources"]["simulate"]["mem_mb"] = _mem_mb_for(shared) - 1
    with pytest.raises(ConfigError, match=rf"^studies.fig2_positions: a run \(Gamma = 20, phi = 0.5, N = 5, f = 50\) "
                                          rf"needs about .* MB of memory \(largest parts: trajectory .*\), more than "
                                          rf"0.5 of resources.simulate.mem_mb = {_mem_mb_for(shared) - 1} .* at least "
                                          rf"{_mem_mb_for(shared)}$"):
        Plan.from_config(config)


def _sweep_config(directions: list[str], seeds: bool, periods_per_step: int, periods: int = 40) -> dict:
    """The smoke config with one continuation scan (N = 2 at Gamma 16, 20, 24,
    whose scenes record the same) and one impact a period, so that the
    per-period records weigh."""
    config = merged_config("config.yaml", "smoke.yaml")
    config["scene"]["observables"]["impacts_per_period"] = 1
    config["scene"]["integration"]["periods"] = periods
    for name in ("periods", "transient_periods", "analysis"):   # its replicas at the scene's length
        config["studies"]["coexistence"].pop(name)
    config["resources"]["simulate"]["mem_mb"] = 10**6
    config["studies"]["coexistence"]["grid"]["N"] = [2]
    config["studies"]["coexistence"]["continuation"].update(directions=directions, seeds=seeds,
                                                            periods_per_step=periods_per_step)
    return config


@pytest.mark.parametrize("directions, last", [(["up"], 24), (["down"], 16), (["up", "down"], 16)])
def test_a_sweep_is_held_to_its_last_step_which_spans_the_steps_before_it(directions, last):
    """A step alone fits, but the branch's last step also holds the per-period
    rows of the two steps it continues (at the sweep's far end)."""
    from granpipe.workflow.plan import step_scene
    from granpipe.scene import Scene

    config = _sweep_config(directions, seeds=False, periods_per_step=1_000_000)
    plan = Plan.from_config(config)
    step = step_scene(Scene.from_dict(plan.scenes[Point(last, 0.5, 2, 50)]),
                      config["studies"]["coexistence"]["continuation"]).to_dict()
    alone, continued = _estimate_bytes(step), _estimate_bytes(step, 2_000_000)
    # the kernel's per-period rows [float64 x NPA] of the steps before, and the start state
    assert 0 < continued - alone - 2_000_000 * 8 * 8 < 1000
    config["resources"]["continuation"]["mem_mb"] = _mem_mb_for(continued)
    Plan.from_config(config)
    config["resources"]["continuation"]["mem_mb"] = _mem_mb_for(alone) + 1
    with pytest.raises(ConfigError, match=rf"^studies.coexistence.continuation: a sweep's run \(Gamma = {last}, "
                                          rf"phi = 0.5, N = 2, f = 50: step 2 of the branch along the scan's 3 Gamma "
                                          rf"values, continued after 2 x periods_per_step = 1000000 periods\) needs "
                                          rf".*more than 0.5 of resources.continuation.mem_mb = {_mem_mb_for(alone) + 1} "):
        Plan.from_config(config)


def test_a_seeded_run_spans_the_replica_run_it_continues():
    """Short steps seeded from long replica runs: the seeded runs' per-period
    arrays span the replicas' periods; without seeds the same sweep fits."""
    config = _sweep_config(["up", "down"], seeds=True, periods_per_step=30, periods=2_000_000)
    config["resources"]["continuation"]["mem_mb"] = 200
    with pytest.raises(ConfigError, match=r"^studies.coexistence.continuation: a sweep's run \(Gamma = 16, .*: a seeded "
                                          r"run, continued after a replica run of integration.periods = 2000000 at the "
                                          r"previous Gamma\) needs about 128.* MB"):
        Plan.from_config(config)
    config["studies"]["coexistence"]["continuation"]["seeds"] = False
    Plan.from_config(config)


def test_a_trajectory_beyond_its_buffer_is_refused_at_parse_time_naming_the_study():
    config = merged_config("config.yaml", "smoke.yaml")
    config["studies"]["fig2_positions"]["observables"]["trajectory_interval_s"] = 1e-8
    with pytest.raises(ConfigError, match=r"^scene.observables.trajectory_interval_s = 1e-08: the windows need "
                                          r"\d+ samples, more than observables.trajectory_capacity = 2000000 "
                                          r"\(at Gamma = 15, phi = 0.5, N = 5, f = 50 of studies fig2_positions\)$"):
        Plan.from_config(config)


# --- schema --------------------------------------------------------------------

def test_the_configs_pass_the_schema():
    validate_schema(merged_config("config.yaml"), SCHEMA)
    validate_schema(merged_config("config.yaml", "smoke.yaml"), SCHEMA)
    validate_schema(merged_config("config.yaml", "fig7_long.yaml"), SCHEMA)


@pytest.mark.parametrize("change, message", [
    (lambda c: c["studies"]["fig3_phase"].update(colour="red"),
     "studies.fig3_phase: Additional properties are not allowed ('colour' was unexpected)"),
    (lambda c: c["studies"]["fig5_energy"]["grid"]["Gamma"][0].update(step=0),
     "studies.fig5_energy.grid.Gamma[0].step: 0 is less than or equal to the minimum of 0"),
    (lambda c: c["accuracy"]["steady_state"].pop("periods"),
     "accuracy.steady_state: 'periods' is a required property"),
    (lambda c: c["studies"]["occupation"].pop("transient_periods"),
     "studies.occupation: 'transient_periods' is a dependency of 'periods'"),
    (lambda c: c["occupation"].update(block_periods=0),
     "occupation.block_periods: 0 is less than the minimum of 1"),
    (lambda c: c["studies"]["occupation"].update(occupation="yes"),
     "studies.occupation.occupation: 'yes' is not of type 'boolean'"),
    (lambda c: c["studies"].update(fig7_occupaton=c["studies"]["occupation"]),
     "studies: Additional properties are not allowed ('fig7_occupaton' was unexpected)"),
    (lambda c: c.update(limits={"points_per_study": 0}),
     "limits.points_per_study: 0 is less than the minimum of 1"),
])
def test_the_schema_names_the_offending_key(change, message):
    config = merged_config("config.yaml")
    change(config)
    with pytest.raises(ConfigError) as err:
        validate_schema(config, SCHEMA)
    assert str(err.value) == message


def test_the_schema_allows_the_sweep_directions_the_plan_and_the_states_tables_know():
    """YAML cannot import DIRECTIONS: the schema's enum is checked against it instead."""
    schema = yaml.safe_load(SCHEMA.read_text())
    found = [node["directions"]["items"]["enum"] for node in _mappings(schema) if "directions" in node]
    assert found and all(tuple(enum) == DIRECTIONS for enum in found), found


def _mappings(node):
    if isinstance(node, dict):
        yield node
        node = list(node.values())
    if isinstance(node, list):
        for item in node:
            yield from _mappings(item)


def test_parse_time_imports_nothing_heavy():
    """The parse step runs on every snakemake call and in every cluster job."""
    code = ("import sys, yaml; from granpipe.workflow import Plan, validate_schema, stage_hashes\n"
            "from granpipe.tempfiles import remove_stale_temporaries\n"
            f"c = yaml.safe_load(open({str(REPO / 'config' / 'config.yaml')!r}))\n"
            f"validate_schema(c, {str(SCHEMA)!r}); Plan.from_config(c); stage_hashes()\n"
            "print([m for m in ('xarray', 'numba', 'netCDF4', 'matplotlib', 'numpy') if m in sys.modules])")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"


# --- source hashes --------------------------------------------------------------

def test_source_hash_follows_content_and_names_not_mtimes(tmp_path):
    (tmp_path / "kernels").mkdir()
    kernel = tmp_path / "kernels" / "a.py"
    kernel.write_text("x = 1\n")
    first = source_hash("kernels/*.py", package=tmp_path)
    os.utime(kernel, (0, 0))
    assert source_hash("kernels/*.py", package=tmp_path) == first
    kernel.write_text("x = 2\n")
    assert source_hash("kernels/*.py", package=tmp_path) != first
    kernel.write_text("x = 1\n")
    kernel.rename(tmp_path / "kernels" / "b.py")
    assert source_hash("kernels/*.py", package=tmp_path) != first


# --- integrity ------------------------------------------------------------------

def _netcdf(path: Path) -> Path:
    with netCDF4.Dataset(path, "w") as ds:
        ds.createDimension("t", 1000)
        ds.createVariable("x", "f8", ("t",))[:] = range(1000)
    return path


def test_a_whole_netcdf_passes_and_a_cut_one_does_not(tmp_path):
    whole = _netcdf(tmp_path / "a.nc")
    assert damage(whole) is None
    data = whole.read_bytes()
    cut = tmp_path / "cut.nc"
    cut.write_bytes(data[:-100])
    assert damage(cut) == f"truncated: {len(data) - 100} of {len(data)} bytes"
    with pytest.raises(OSError):  # what the check stands in for: netCDF4 refuses it too
        netCDF4.Dataset(cut).close()
    (tmp_path / "empty.nc").write_bytes(b"")
    assert damage(tmp_path / "empty.nc") == "empty"
    (tmp_path / "text.nc").write_text("not a netCDF")
    assert damage(tmp_path / "text.nc") == "not an HDF5 (netCDF4) file"
    (tmp_path / "head.nc").write_bytes(b"\x89HDF\r\n\x1a\n" + b"\0" * 64)
    assert "superblock" in damage(tmp_path / "head.nc")


def test_a_version_0_superblock_is_read_at_its_own_offsets(tmp_path):
    """Older HDF5 writers use superblock version 0: end-of-file address at 24 + 2 * 8."""
    def v0(end: int) -> bytes:
        head = bytearray(b"\x89HDF\r\n\x1a\n" + bytes(8) + bytes(8) + bytes(32))
        head[13] = head[14] = 8  # size of offsets and of lengths
        head[40:48] = end.to_bytes(8, "little")
        return bytes(head) + bytes(200)
    (tmp_path / "ok.nc").write_bytes(v0(200))
    (tmp_path / "short.nc").write_bytes(v0(10_000))
    assert damage(tmp_path / "ok.nc") is None
    assert damage(tmp_path / "short.nc") == "truncated: 256 of 10000 bytes"


def test_damaged_files_of_a_batch_folder(tmp_path):
    _netcdf(tmp_path / "G20.nc")
    (tmp_path / "G24.nc").write_bytes(b"")
    (tmp_path / "notes.txt").write_text("")
    assert damaged_files(tmp_path) == {tmp_path / "G24.nc": "empty"}
    assert damaged_files(tmp_path / "G20.nc") == {}
    assert damaged_files(tmp_path / "missing") == {}


# --- temporary files ------------------------------------------------------------

def test_a_temporary_name_says_who_writes_it(tmp_path, monkeypatch):
    monkeypatch.setattr("socket.gethostname", lambda: "node07.cluster.example")
    tmp = tempfiles.temporary_path(tmp_path / "G15.7.nc")
    assert tmp.parent == tmp_path and tmp.match(tempfiles.TEMPORARY_GLOB)
    assert tempfiles.writer_of(tmp) == ("node07-cluster-example", os.getpid())
    assert tempfiles.writer_of(tmp_path / ".G20.nc.0123456789abcdef0123456789abcdef.tmp") is None  # the old names


def _dead_pid() -> int:
    proc = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True)
    return int(proc.stdout)


def test_the_rule_for_removing_a_temporary_file(tmp_path):
    host = tempfiles.host_name()

    def leftover(name: str, age_s: float = 0.0) -> Path:
        path = tmp_path / name
        path.write_bytes(b"")
        os.utime(path, (time.time() - age_s,) * 2)
        return path

    day = tempfiles.FOREIGN_MAX_AGE_S
    mine_dead = leftover(f".a.nc.{host}.{_dead_pid()}.ab12.tmp")
    mine_alive = leftover(f".b.nc.{host}.{os.getpid()}.ab12.tmp", age_s=10 * day)
    foreign_young = leftover(".c.nc.node-elsewhere.4242.ab12.tmp", age_s=day / 2)
    foreign_old = leftover(".d.nc.node-elsewhere.4242.ab12.tmp", age_s=2 * day)
    unnamed_old = leftover(".e.nc.0123456789abcdef0123456789abcdef.tmp", age_s=2 * day)
    assert tempfiles.is_stale(mine_dead) and not tempfiles.is_stale(mine_alive)
    assert not tempfiles.is_stale(foreign_young) and tempfiles.is_stale(foreign_old)
    assert tempfiles.is_stale(unnamed_old)
    assert tempfiles.remove_stale_temporaries(tmp_path) == sorted([mine_dead, foreign_old, unnamed_old])
    assert sorted(tmp_path.iterdir()) == sorted([mine_alive, foreign_young])


# --- the conda environment of the rules ------------------------------------------

def test_the_conda_environment_lists_every_runtime_dependency():
    """workflow/envs/granpipe.yaml once lacked ruptures, and its post-deploy
    step installs granpipe with --no-deps: every dependency of pyproject.toml
    but Snakemake must be in it, with the same bounds."""
    import re
    import tomllib

    conda_names = {"matplotlib": "matplotlib-base", "netcdf4": "netcdf4"}

    def parse(spec: str) -> tuple[str, str]:
        name, bounds = re.match(r"^([A-Za-z0-9_.-]+)(?:\[[^]]*\])?\s*(.*)$", spec.strip()).groups()
        return name.lower(), bounds.replace(" ", "")

    project = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]
    wanted = {conda_names.get(n, n): b for n, b in map(parse, project["dependencies"]) if n != "snakemake"}
    env = yaml.safe_load((REPO / "workflow" / "envs" / "granpipe.yaml").read_text())
    listed = dict(parse(spec) for spec in env["dependencies"] if isinstance(spec, str))
    assert {name: listed.get(name) for name in wanted} == wanted
    assert listed["python"] == project["requires-python"]


def test_the_slurm_profiles_group_every_rule_that_runs_more_than_once():
    """A rule left out of ``groups`` is a cluster job per job: the occupation study's
    batches of runs alone (simulate_runs) were 12 ungrouped cluster jobs."""
    import re

    texts = [path.read_text() for path in (REPO / "workflow" / "rules").glob("*.smk")]
    local = {name for text in texts for block in re.findall(r"^localrules:\n((?:    \w+,\n)+)", text, flags=re.M)
             for name in re.findall(r"\w+", block)}
    rules = {name for text in texts for name in re.findall(r"^rule (\w+):", text, flags=re.M)} - local
    assert local == {"mark_damaged"}
    for profile in ("slurm", "slurm-ci"):
        settings = yaml.safe_load((REPO / "profiles" / profile / "config.yaml").read_text())
        grouped = {entry.split("=")[0] for entry in settings["groups"]}
        # accuracy is one job of its own in every config
        assert rules - grouped == {"accuracy"}, profile
