"""The shipped config overlays: config/deep.yaml (the cluster's occupation study),
config/steel.yaml (the occupation study at 200 GPa) and config/fig7_long.yaml
(long runs on Fig. 7's grid) plan cleanly, without running them, and say what
their headers say.

Each overlay is read as Snakemake reads it (config/config.yaml, then the
overlay merged over it key by key), planned by granpipe.workflow in this
process, and dry-run by the real `snakemake -n` in a copy of the workflow
(test_bad_input's helpers).
"""

from __future__ import annotations

import functools
import re
from pathlib import Path

import pytest
import yaml

from granpipe import physics
from granpipe.scene import Scene
from granpipe.workflow import FIGURES
from test_bad_input import _dry_run, _workflow_copy, _workflow_fixture_guard

ROOT = Path(__file__).resolve().parent.parent


def merged(overlay: str) -> dict:
    """config/config.yaml with config/<overlay> merged over it, as `snakemake --configfile` does."""
    from snakemake.utils import update_config

    config = yaml.safe_load((ROOT / "config" / "config.yaml").read_text())
    update_config(config, yaml.safe_load((ROOT / "config" / overlay).read_text()))
    return config


@functools.cache
def plan_of(overlay: str):
    """The workflow's plan of the merged config (made once per overlay: the tests only read it)."""
    from granpipe.workflow import Plan
    from granpipe.workflow.canonical import canonicalise

    config = merged(overlay)
    canonicalise(config)
    return Plan.from_config(config)


def job_counts(output: str) -> dict[str, int]:
    """{rule: jobs} from the 'Job stats' table of a dry run."""
    table = output[output.index("Job stats:"):]
    return {m[1]: int(m[2]) for m in re.finditer(r"^(\w+)\s+(\d+)$", table, re.MULTILINE)}


def planned_batches(output: str, scan: str) -> set[str]:
    return set(re.findall(rf"results/runs/{re.escape(scan)}/(b\d+)\.nc", output))


# --- deep.yaml ----------------------------------------------------------------

DEEP_SCAN = "f50_N5_phi0.5_p100000t0"


def test_deep_occupation_study_is_the_one_its_header_prices():
    """N = 5, Gamma 10-40 in steps of 0.25 (121 points), 8 runs of 10^5 periods a
    point: 968 runs in 61 batches of Gamma width 0.5, at most 16 runs each."""
    plan = plan_of("deep.yaml")
    points = plan.study_points["occupation"]
    gammas = sorted(p.Gamma for p in points)
    assert len(points) == 121 and gammas[0] == 10.0 and gammas[-1] == 40.0
    assert {round(b - a, 9) for a, b in zip(gammas, gammas[1:])} == {0.25}
    assert {(p.N, p.phi, p.f) for p in points} == {(5, 0.5, 50.0)}
    assert len(plan.study_replica_files("runs", "occupation")) == 121 * 8
    scenes = [Scene.from_dict(plan.scenes[p]) for p in points]
    assert {(s.integration.periods, s.integration.transient_periods) for s in scenes} == {(100_000, 0)}
    assert all(s.observables.energy and s.observables.impacts and not s.observables.episodes for s in scenes)
    batches = {plan.batch_of(p) for p in points}
    assert {scan for scan, _ in batches} == {DEEP_SCAN} and len(batches) == 61
    assert max(len(plan.batch_runs(*b)) for b in batches) == 16


def test_deep_plans_cleanly(tmp_path):
    """The real `snakemake -n` with deep.yaml over the default config: exit 0,
    the occupation study's 61 batches planned, its dataset and Figs. 10-11."""
    _workflow_fixture_guard()
    proc = _dry_run(_workflow_copy(tmp_path / "w"), (ROOT / "config" / "deep.yaml").read_text())
    out = proc.stdout + proc.stderr
    assert proc.returncode == 0, out[-3000:]
    assert len(planned_batches(out, DEEP_SCAN)) == 61
    jobs = job_counts(out)
    assert jobs["aggregate_occupation"] == 1 and jobs["figure"] == len(FIGURES)
    assert "figure=fig10_occupation" in out and "figure=fig11_residence" in out
    assert "results/sweeps/occupation.nc" in out


# --- steel.yaml ---------------------------------------------------------------

PAPER_DURATION_RATIO = 3.3
"""Issue 22: contacts at the paper's 10 GPa last 3.3 times the paper's quoted
durations, and 200 GPa reproduces them; the E^(-2/5) law gives 20^(2/5) = 3.314."""
SPEC_DURATION_T = 1e-3
"""SPEC section 2: collisions last ~1e-3 T."""


def _contact_durations_T(scene: Scene) -> tuple[float, float]:
    """Closed-form grain-wall and grain-grain contact durations [T] at the free-flight speed v_g."""
    d = physics.derive(scene)
    v, eta = d.free_flight_speed_m_s, scene.contact.eta_sep
    return (physics.contact_duration_s(d.k_wall, d.mass_kg, v, eta) / d.period_s,
            physics.contact_duration_s(d.k_grain, d.mass_kg / 2.0, v, eta) / d.period_s)


def _fig4_point_scene(overlay: str) -> Scene:
    """The occupation study's scene at Fig. 4's point (N = 5, Gamma = 20), as the workflow makes it."""
    plan = plan_of(overlay)
    point = next(p for p in plan.study_points["occupation"] if p.N == 5 and p.Gamma == 20.0)
    return Scene.from_dict(plan.scenes[point])


def test_steel_contacts_last_the_papers_durations():
    """At 200 GPa a contact at Fig. 4's point lasts 7.3e-4 T at a wall and 6.4e-4 T
    between grains (the header's numbers), ~1e-3 T as SPEC quotes; at 10 GPa they
    last 3.3 times longer, outside it."""
    steel = _fig4_point_scene("steel.yaml")
    default = _fig4_point_scene("deep.yaml")   # any overlay that keeps the material: 10 GPa
    assert steel.grains.youngs_modulus_Pa == 2.0e11 and default.grains.youngs_modulus_Pa == 1.0e10
    wall, grain = _contact_durations_T(steel)
    assert wall == pytest.approx(7.3e-4, rel=0.01) and grain == pytest.approx(6.35e-4, rel=0.01)
    assert SPEC_DURATION_T / 2 < grain < wall < SPEC_DURATION_T
    wall_10, grain_10 = _contact_durations_T(default)
    assert wall_10 / wall == pytest.approx(PAPER_DURATION_RATIO, abs=0.02)
    assert grain_10 / grain == pytest.approx(PAPER_DURATION_RATIO, abs=0.02)
    assert wall_10 > 2 * SPEC_DURATION_T


def test_steel_changes_only_the_material():
    """Every point of every study at 200 GPa, and nothing else of the scene changed."""
    steel, default = plan_of("steel.yaml"), plan_of("deep.yaml")
    assert {Scene.from_dict(s).grains.youngs_modulus_Pa for s in steel.scenes.values()} == {2.0e11}
    point = next(iter(steel.study_points["fig2_positions"]))
    a, b = dict(steel.scenes[point]), dict(default.scenes[point])
    assert a["grains"].pop("youngs_modulus_Pa") == 2.0e11 and b["grains"].pop("youngs_modulus_Pa") == 1.0e10
    assert a == b
    assert steel.study_points["occupation"] == plan_of("config.yaml").study_points["occupation"]


def test_steel_plans_cleanly(tmp_path):
    """The real `snakemake -n` with steel.yaml: exit 0, the occupation study's 12
    batches (N = 2-5, 3 Gamma bins) and its dataset and figures planned."""
    _workflow_fixture_guard()
    proc = _dry_run(_workflow_copy(tmp_path / "w"), (ROOT / "config" / "steel.yaml").read_text())
    out = proc.stdout + proc.stderr
    assert proc.returncode == 0, out[-3000:]
    assert {n: len(planned_batches(out, f"f50_N{n}_phi0.5_p20000t0")) for n in (2, 3, 4, 5)} == \
        {2: 3, 3: 3, 4: 3, 5: 3}
    jobs = job_counts(out)
    assert jobs["aggregate_occupation"] == 1 and jobs["figure"] == len(FIGURES)
    assert "figure=fig10_occupation" in out and "figure=fig11_residence" in out


# --- fig7_long.yaml -----------------------------------------------------------

FIG7_LONG_SCANS = {f"f{f}_N{n}_phi0.5_p5000t0" for f in (25, 50) for n in range(1, 11)}


def test_fig7_long_is_long_runs_on_fig7_s_grid_and_changes_nothing_else():
    """Fig. 7's 600 points (N = 1-10; 25 Hz: Gamma 1-30, 50 Hz: Gamma 2-60), 2 runs of
    5000 periods each, read for occupation; every other study planned as the default config plans it."""
    plan, default = plan_of("fig7_long.yaml"), plan_of("config.yaml")
    points = plan.study_points["fig7_occupation"]
    assert len(points) == 600
    assert {p._replace(length=()) for p in points} == set(default.study_points["fig7_phase_diagram_N"])
    assert {p.length for p in points} == {(5000, 0)} and plan.study_replicas("fig7_occupation") == 2
    assert set(plan.occupation_studies) == {"occupation", "fig7_occupation"}
    assert default.occupation_studies == ("occupation",)
    assert {name: pts for name, pts in plan.study_points.items() if name != "fig7_occupation"} == default.study_points
    assert all(plan.scenes[p] == default.scenes[p] for p in default.scenes)
    batches = {plan.batch_of(p) for p in points}
    assert {scan for scan, _ in batches} == FIG7_LONG_SCANS and len(batches) == 60
    assert max(len(plan.batch_runs(*b)) for b in batches) == 38


def test_fig7_long_plans_cleanly(tmp_path):
    """The real `snakemake -n` with fig7_long.yaml: exit 0, the long runs' 60 batches,
    both occupation datasets, and Fig. 7 reading results/sweeps/fig7_occupation.nc."""
    _workflow_fixture_guard()
    proc = _dry_run(_workflow_copy(tmp_path / "w"), (ROOT / "config" / "fig7_long.yaml").read_text())
    out = proc.stdout + proc.stderr
    assert proc.returncode == 0, out[-3000:]
    assert sum(len(planned_batches(out, scan)) for scan in FIG7_LONG_SCANS) == 60
    jobs = job_counts(out)
    assert jobs["aggregate_occupation"] == 2 and jobs["figure"] == len(FIGURES)
    assert "output: results/sweeps/fig7_occupation.nc" in out
    fig7 = next(block for block in out.split("\n\n") if "wildcards: figure=fig7_phase_diagram_N" in block
                and "output: results/figures/" in block)
    assert "results/sweeps/fig7_occupation.nc" in fig7
