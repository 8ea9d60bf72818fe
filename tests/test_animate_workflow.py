"""The workflow's clips: choosing the switch (granpipe.clips), the clip's
window, the re-simulation against its original, the config checks
(granpipe.workflow.animations), and the rules that render them."""

import copy
import json

import numpy as np
import pytest

from granpipe import clips
from granpipe.analysis.summary import scene_of
from granpipe.scene import Scene
from granpipe.simulate import simulate
from granpipe.starts import replica_scene
from granpipe.workflow import FIGURES, ConfigError, Plan
from granpipe.workflow.animations import check_animations, clip_names, state_clips, targets
from test_analysis_states import LATE_SWITCH, LOCKED2, LOCKED3, summary_of
from test_analysis_synthetic import synthetic_scene
from test_workflow import TINY, Workflow

ANIMATIONS = {"states": {"study": "fig2_positions", "periods": [3, 4]},
              "switch": {"study": "coexistence", "periods_before": 1, "periods_after": 1,
                         "trajectory_interval_s": 2.0e-4},
              "speed": 1.0, "fps": 8, "size": [320, 180]}


def summaries(*plans):
    scene = synthetic_scene(N=3)
    return [(f"run{k}.nc", f"summary{k}.nc", summary_of(scene, blocks, seed=k, replica=k))
            for k, blocks in enumerate(plans)]


def test_the_first_switch_of_the_first_switching_run_is_chosen():
    choice = clips.find_switch(summaries(LOCKED2, LATE_SWITCH, [("locked", 3, 300), ("locked", 2, 300)]))
    assert (choice.run, choice.kind) == ("run1.nc", clips.SWITCH)
    assert 555 <= choice.period <= 565                  # LATE_SWITCH: n = 2 for 560 periods, then 3
    assert choice.from_state.startswith("n = 2") and choice.to_state.startswith("n = 3")


def test_without_a_switch_the_clip_falls_back_and_says_so():
    # steady from the first period: nothing settles either
    choice = clips.find_switch(summaries(LOCKED2, LOCKED3))
    assert (choice.run, choice.kind, choice.period) == ("run0.nc", clips.NO_SWITCH, 0)
    # a disordered start that locks: the transient's end, in the run where it ends last
    choice = clips.find_switch(summaries(LOCKED2, [("disordered", 100), ("locked", 2, 500)]))
    assert choice.kind in (clips.SWITCH, clips.TRANSIENT_END) and choice.run == "run1.nc"
    assert 90 <= choice.period <= 110
    with pytest.raises(clips.ClipError, match="no runs"):
        clips.find_switch([])


@pytest.mark.parametrize("period, expected", [(10, (9.0, 12.0)), (20, (20.0, 23.0)), (39, (37.0, 40.0))])
def test_the_clip_window_lies_around_the_switch_inside_the_recorded_periods(period, expected):
    assert clips.clip_window(period, 1, 2, 0 if period == 10 else 20, 40) == expected


def test_a_clip_window_of_no_length_is_refused():
    with pytest.raises(clips.ClipError, match="periods_before"):
        clips.clip_window(10, 0, 0, 0, 40)


@pytest.fixture(scope="module")
def replica_run():
    """A replica run from a random start, as the workflow simulates it (no trajectory)."""
    scene = Scene.from_dict({"grains": {"N": 3}, "tube": {"phi": 0.5}, "drive": {"Gamma": 20.0, "frequency_Hz": 50.0},
                             "integration": {"periods": 12, "transient_periods": 2, "contact_steps": 16}})
    run = simulate(replica_scene(scene, seed=5, replica=2), progress=False)
    run.attrs["replica"] = 2
    return run


def test_the_re_simulation_is_the_run_itself(replica_run):
    again = clips.resimulate(replica_run, (8.0, 10.0), 2.0e-4)
    assert "x" in again and again.attrs["replica"] == 2
    comparison = clips.compare_runs(replica_run, again, (8.0, 10.0))
    assert comparison.first_differing_period is None and comparison.identical_before == 12
    for name in comparison.variables:
        np.testing.assert_array_equal(replica_run[name].values, again[name].values, err_msg=name)
    assert comparison.clip_energy_max_relative_deviation == 0.0
    assert comparison.clip_impact_counts_equal
    for name in replica_run.data_vars:
        if name.startswith("final_"):
            np.testing.assert_array_equal(replica_run[name].values, again[name].values, err_msg=name)
    # the same scene without a trajectory is the run itself, bit for bit
    assert clips.compare_runs(replica_run, simulate(scene_of(replica_run), progress=False),
                              (8.0, 10.0)).first_differing_period is None


def test_the_comparison_finds_a_changed_period(replica_run):
    changed = replica_run.copy(deep=True)
    changed["kinetic_energy"].values[5] *= 1 + 1e-12
    comparison = clips.compare_runs(replica_run, changed, (4.0, 6.0))
    assert comparison.first_differing_period == 5 and comparison.identical_before == 5
    assert comparison.clip_energy_max_relative_deviation == pytest.approx(1e-12, rel=1e-3)


def tiny_config(animations=ANIMATIONS):
    config = copy.deepcopy(TINY)
    config["animations"] = copy.deepcopy(animations)
    return config


def test_the_clips_of_a_config():
    config = tiny_config()
    plan = Plan.from_config(config)
    assert list(state_clips(plan, config["animations"])) == ["fig2_positions_G20"]
    assert clip_names(plan, config["animations"]) == ["fig2_positions_G20", "switch"]
    assert "results/animations/switch.html" in targets(plan, config["animations"])
    assert clip_names(plan, None) == [] and targets(plan, None) == []


@pytest.mark.parametrize("change, message", [
    (lambda a: a["states"].update(study="nonesuch"), r"animations.states.study = 'nonesuch': not a study"),
    (lambda a: a["switch"].update(study="fig9"), r"animations.switch.study = 'fig9'"),
    (lambda a: a["states"].update(periods=[2, 4]), r"animations.states.periods = \[2, 4\]: must lie inside"),
])
def test_a_bad_animations_section_is_refused_by_name(change, message):
    config = tiny_config()
    change(config["animations"])
    with pytest.raises(ConfigError, match=message):
        check_animations(config, Plan.from_config(config))


def test_the_workflow_plans_a_clip_per_state_a_switch_and_a_caption_per_figure(tmp_path):
    work = Workflow.create(tmp_path, tiny_config())
    jobs = work.planned()
    assert jobs[("animate_state", "clip=fig2_positions_G20")] == 1
    assert jobs[("animate_switch", "")] == 1
    assert sum(rule == "caption" for rule, _ in jobs) == len(FIGURES)
    # without the section, no clips
    work.write_config(copy.deepcopy(TINY))
    assert not any(rule.startswith("animate") for rule, _ in work.planned())


@pytest.mark.slow
def test_the_clip_rules_render_what_the_report_shows(tmp_path):
    """For real, on the tiny config: a GIF, its page and its numbers for each clip."""
    work = Workflow.create(tmp_path, tiny_config())
    work.snakemake("results/animations/fig2_positions_G20.html", "results/animations/switch.html")
    folder = tmp_path / "results" / "animations"
    for clip in ("fig2_positions_G20", "switch"):
        gif = (folder / f"{clip}.gif").read_bytes()
        assert gif[:6] == b"GIF89a" and len(gif) < 1_000_000
        assert "data:image/gif;base64," in (folder / f"{clip}.html").read_text()
        assert (folder / f"{clip}.rst").read_text().strip()
    chosen = json.loads((folder / "switch.json").read_text())
    assert chosen["comparison"]["first_differing_period"] is None
    assert "watching a run never changes it" in (folder / "switch.rst").read_text()
