"""The Snakemake workflow: lint, schema, and which jobs a change reruns.

Each test copies the workflow (Snakefile, workflow/, matplotlibrc) and the
package sources into tmp_path with a tiny config, marks every output as made
(``--touch`` records the provenance a real run would), changes one thing and
reads the jobs that ``snakemake -n`` plans. The tests of real runs
(clean-up, rebuilding a damaged file, concurrent runs, killed jobs) simulate
a few tiny batches; the slow end-to-end smoke run simulates its config.
Running against a copy of src/granpipe (first on PYTHONPATH) lets a test
edit a kernel or a figure module safely.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
import time
from collections import Counter
from pathlib import Path

import netCDF4
import pytest
import yaml

from config_files import config_file, merged_config
from granpipe.batchfile import open_run
from granpipe.datasets import open_dataset
from granpipe.kernels.compiled import cache_root

REPO = Path(__file__).resolve().parents[1]

TINY = {
    "scene": {
        "integration": {"integrator": "verlet", "dt_s": 2.0e-7, "periods": 4, "transient_periods": 2},
        "observables": {"energy": True, "impacts": True, "episodes": True},
    },
    "analysis": {"window": [2, 4], "energy_window": [3, 4]},
    "replicas": {"seed": 7, "velocity_scale": 1.0},
    "states": {"min_state_periods": 1},
    # one Gamma per batch, so that a test sees exactly the points that changed
    "batching": {"Gamma_bin_width": 1.0},
    "studies": {
        "fig2_positions": {"grid": {"Gamma": [20], "phi": [0.5], "N": [5], "f": [50]},
                           "observables": {"trajectory_windows": [[3, 4]], "trajectory_interval_s": 1.0e-4}},
        "fig4_collisions": {"grid": {"Gamma": [20], "phi": [0.5], "N": [5], "f": [50]},
                            "observables": {"trajectory_windows": [[3, 4]], "trajectory_interval_s": 1.0e-6}},
        "fig3_phase": {"grid": {"Gamma": [16, 20], "phi": [0.5], "N": [5], "f": [50]}},
        "fig5_energy": {"grid": {"Gamma": [20], "phi": [0.5], "N": [2, 5], "f": [50]}},
        "fig6_phase_diagram_phi": {"grid": {"Gamma": [20], "phi": [0.4, 0.5], "N": [5], "f": [50]}},
        "fig7_phase_diagram_N": {"grid": {"Gamma": [20, 24], "phi": [0.5], "N": [1, 2], "f": [25, 50]}},
        "coexistence": {"grid": {"Gamma": [20, 22], "phi": [0.5], "N": [2], "f": [50]}, "replicas": 2,
                        "continuation": {"directions": ["up", "down"], "periods_per_step": 4, "window": [2, 4],
                                         "energy_window": [3, 4], "seeds": True}},
        # long runs of their own length: 8 periods, read as blocks of 2 after 2 skipped
        "occupation": {"grid": {"Gamma": [20], "phi": [0.5], "N": [2], "f": [50]}, "replicas": 2,
                       "periods": 8, "transient_periods": 0, "occupation": True},
    },
    "occupation": {"block_periods": 2, "skip_periods": 2, "bootstrap_draws": 20, "seed": 3},
    # the CI smoke ladder (a few seconds), as config/smoke.yaml has it
    "accuracy": config_file("smoke.yaml")["accuracy"],
    "figures": {"fig2_positions": {"periods": [3, 4]}, "fig3_phase": {},
                "fig4_collisions": {"closeup_periods": 0.01}, "fig5_energy": {},
                "fig6_phase_diagram_phi": {}, "fig7_phase_diagram_N": {}, "fig8_accuracy_cost": {},
                "fig9_hysteresis": {}, "fig10_occupation": {}, "fig11_residence": {}},
    "resources": {"simulate": {"runtime_per_run": 1, "mem_mb": 500},
                  "continuation": {"runtime_per_step": 1, "mem_mb": 500},
                  **{name: {"runtime": 1, "mem_mb": 500} for name in ("aggregate", "accuracy", "figure")}},
}


class Workflow:
    """A copy of the workflow and the package in a scratch folder."""

    def __init__(self, root: Path):
        self.root = root

    @classmethod
    def create(cls, root: Path, config: dict) -> "Workflow":
        for name in ("Snakefile", "matplotlibrc"):
            shutil.copy(REPO / name, root / name)
        shutil.copytree(REPO / "workflow", root / "workflow")
        shutil.copytree(REPO / "profiles" / "default", root / "profiles" / "default")
        shutil.copytree(REPO / "src" / "granpipe", root / "src" / "granpipe",
                        ignore=shutil.ignore_patterns("__pycache__"))
        (root / "config").mkdir()
        work = cls(root)
        work.write_config(config)
        return work

    def copy(self, root: Path) -> "Workflow":
        """The same workflow, outputs and provenance (mtimes kept) elsewhere."""
        shutil.copytree(self.root, root, dirs_exist_ok=True)
        return Workflow(root)

    def env(self) -> dict:
        # the tests' own kernel cache, not the copy's results/.numba: the kernels of
        # every copy of the sources share it (granpipe.kernels.compiled), so a copy compiles nothing
        return dict(os.environ, PYTHONPATH=str(self.root / "src"), NUMBA_CACHE_DIR=str(cache_root()))

    def write_config(self, config: dict) -> None:
        (self.root / "config" / "config.yaml").write_text(yaml.safe_dump(config))

    def snakemake(self, *args: str, cores: int = 1, check: bool = True) -> subprocess.CompletedProcess:
        proc = subprocess.run([sys.executable, "-m", "snakemake", "--cores", str(cores), *args], cwd=self.root,
                              env=self.env(), capture_output=True, text=True)
        if check and proc.returncode != 0:
            raise AssertionError(f"snakemake {' '.join(args)} failed:\n{proc.stdout}\n{proc.stderr}")
        return proc

    def dry_run(self, *targets: str) -> str:
        proc = self.snakemake("--dry-run", *targets)
        return proc.stdout + proc.stderr  # Snakemake logs the plan to stderr

    def planned(self) -> Counter:
        """(rule, wildcards) of each job a dry run plans."""
        out = self.dry_run()
        jobs = Counter()
        for block in re.split(r"\n(?=(?:local)?rule \w+:)", out):
            head = re.match(r"(?:local)?rule (\w+):", block)
            if not head or head.group(1) == "all":
                continue
            where = re.search(r"^\s+wildcards: (.*)$", block, re.M)
            jobs[(head.group(1), where.group(1) if where else "")] += 1
        return jobs

    def mark_done(self) -> None:
        """Create every planned output and record provenance as a run would."""
        out = self.dry_run()
        assert "Nothing to be done" not in out
        for line in re.findall(r"^\s+output: (.*)$", out, re.M):
            # an update() output is listed as "path (update)"
            for path in (self.root / p.strip().removesuffix(" (update)") for p in line.split(",")):
                if path.suffix == ".nc":
                    # a readable (empty) netCDF: the workflow removes unreadable ones
                    path.parent.mkdir(parents=True, exist_ok=True)
                    netCDF4.Dataset(path, "w").close()
                elif path.suffix:
                    path.parent.mkdir(parents=True, exist_ok=True)
                    path.touch()
                else:
                    path.mkdir(parents=True, exist_ok=True)
        # --forceall: outputs that are already up to date by mtime would be
        # skipped, and their provenance (params, sources) never recorded
        self.snakemake("--touch", "--forceall")
        assert not self.planned(), "a freshly touched workflow should be up to date"


@pytest.fixture(scope="module")
def done_template(tmp_path_factory):
    """The tiny workflow with every output marked as made, built once per module."""
    work = Workflow.create(tmp_path_factory.mktemp("template"), TINY)
    work.mark_done()
    return work


# Two batches simulated and summarised for real (verlet, 4 periods: seconds).
REAL_TARGETS = ("results/summaries/f50_N5_phi0.5/b016.nc", "results/summaries/f50_N5_phi0.5/b020.nc")
RUN = "G20_r0"  # replica 0 of the point Gamma = 20 in its batch file


@pytest.fixture(scope="module")
def ran_template(tmp_path_factory):
    work = Workflow.create(tmp_path_factory.mktemp("ran"), TINY)
    work.snakemake(*REAL_TARGETS, cores=2)
    return work


@pytest.fixture
def ran(ran_template):
    """A fresh copy of the ran template."""
    root = ran_template.root.parent / "ran-copy"
    shutil.rmtree(root, ignore_errors=True)
    return ran_template.copy(root)


@pytest.fixture
def tiny(tmp_path):
    return Workflow.create(tmp_path, TINY)


@pytest.fixture
def done(done_template, tmp_path):
    return done_template.copy(tmp_path)


def with_change(config: dict, change) -> dict:
    config = yaml.safe_load(yaml.safe_dump(config))
    change(config)
    return config


def batch(scan: str, gamma: int) -> str:
    return f"scan={scan}, bin=b{gamma:03d}"


def figure_job(figure: str) -> tuple[str, str]:
    """(rule, wildcards) of a figure's job: one rule draws them all."""
    return ("figure", f"figure={figure}")


def test_lint_is_clean():
    proc = subprocess.run([sys.executable, "-m", "snakemake", "--lint"], cwd=REPO,
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "Lints for" not in proc.stdout + proc.stderr


def test_snakefmt_is_clean():
    files = [REPO / "Snakefile", *sorted((REPO / "workflow" / "rules").glob("*.smk"))]
    proc = subprocess.run([sys.executable, "-m", "snakefmt", "--check", *map(str, files)],
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stdout + proc.stderr


def test_unknown_config_key_is_rejected_by_name(tiny):
    tiny.write_config(with_change(TINY, lambda c: c["studies"]["fig3_phase"].update(colour="red")))
    proc = tiny.snakemake("--dry-run", check=False)
    assert proc.returncode != 0
    assert "colour" in proc.stdout + proc.stderr


def test_unknown_scene_key_is_rejected_by_name(tiny):
    tiny.write_config(with_change(TINY, lambda c: c["scene"]["integration"].update(dt=1e-8)))
    proc = tiny.snakemake("--dry-run", check=False)
    assert proc.returncode != 0
    assert "integration.dt" in proc.stdout + proc.stderr


@pytest.mark.parametrize("change, message", [
    (lambda c: c["studies"]["fig3_phase"]["grid"].update(Gamma=[{"from": 24, "to": 16, "step": 4}]),
     "studies.fig3_phase.grid.Gamma[0] = {from: 24, to: 16, step: 4}: the range runs backwards"),
    # 1e8 points: refused from one division; listing them would take minutes (the subprocess would time out)
    (lambda c: c["studies"]["fig5_energy"]["grid"].update(Gamma=[{"from": 1, "to": 100000, "step": 0.001}]),
     "studies.fig5_energy.grid.Gamma: 99999001 values, more than limits.points_per_study = 100000"),
    (lambda c: c["studies"]["fig6_phase_diagram_phi"]["grid"].update(phi=[]),
     "studies.fig6_phase_diagram_phi.grid.phi: [] should be non-empty"),
    (lambda c: c["studies"]["fig3_phase"]["grid"]["Gamma"].append({"from": 1, "to": 2, "step": -1}),
     "studies.fig3_phase.grid.Gamma[2].step: -1 is less than or equal to the minimum of 0"),
])
def test_a_bad_grid_is_one_clean_config_error_naming_study_and_axis(tiny, change, message):
    tiny.write_config(with_change(TINY, change))
    proc = subprocess.run([sys.executable, "-m", "snakemake", "--cores", "1", "--dry-run"], cwd=tiny.root,
                          env=tiny.env(), capture_output=True, text=True, timeout=60)
    out = proc.stdout + proc.stderr
    assert proc.returncode == 1, out
    assert f"Error in the workflow config: {message}" in out
    assert "Traceback" not in out and 'File "' not in out, out


def test_changing_one_gamma_reruns_its_point_and_dependants(done):
    done.write_config(with_change(TINY, lambda c: c["studies"]["fig3_phase"]["grid"].update(Gamma=[17, 20])))
    assert done.planned() == Counter({
        ("simulate", batch("f50_N5_phi0.5", 17)): 1,
        ("aggregate", "study=fig3_phase"): 1,
        ("fit_phase", ""): 1,
        ("caption", "figure=fig3_phase"): 1,
        figure_job("fig3_phase"): 1,
    })


def test_adding_one_n_reruns_only_its_points(done):
    done.write_config(with_change(TINY, lambda c: c["studies"]["fig7_phase_diagram_N"]["grid"].update(N=[1, 2, 3])))
    new = [f"f{f}_N3_phi0.5" for f in (25, 50)]
    expected = Counter({("simulate", batch(scan, g)): 1 for scan in new for g in (20, 24)})
    expected.update({("aggregate_states", "study=fig7_phase_diagram_N"): 1, figure_job("fig7_phase_diagram_N"): 1,
                     ("caption", "figure=fig7_phase_diagram_N"): 1})
    assert done.planned() == expected


def test_more_replicas_rerun_the_study_s_batches_and_states_only(done):
    done.write_config(with_change(TINY, lambda c: c["studies"]["fig6_phase_diagram_phi"].update(replicas=3)))
    expected = Counter({("simulate", batch(f"f50_N5_phi{phi}", 20)): 1 for phi in (0.4, 0.5)})
    expected.update({("aggregate_states", "study=fig6_phase_diagram_phi"): 1, figure_job("fig6_phase_diagram_phi"): 1})
    # the shared point (Gamma 20, phi 0.5) now holds 3 replicas: the studies reading its batch follow
    expected.update({("aggregate", "study=fig3_phase"): 1, ("fit_phase", ""): 1, figure_job("fig3_phase"): 1,
                     ("aggregate", "study=fig5_energy"): 1, figure_job("fig5_energy"): 1,
                     figure_job("fig2_positions"): 1, figure_job("fig4_collisions"): 1})
    # and each of those figures' caption numbers (workflow/rules/report.smk)
    expected.update({("caption", f"figure={figure}"): 1 for figure in (
        "fig2_positions", "fig3_phase", "fig4_collisions", "fig5_energy", "fig6_phase_diagram_phi")})
    assert done.planned() == expected


def test_a_longer_continuation_step_reruns_the_sweeps_only(done):
    done.write_config(with_change(TINY, lambda c: c["studies"]["coexistence"]["continuation"].update(
        periods_per_step=5)))
    expected = Counter({("continuation", f"study=coexistence, scan=f50_N2_phi0.5, direction={d}"): 1
                        for d in ("up", "down")})
    expected.update({("aggregate_states", "study=coexistence"): 1, figure_job("fig5_energy"): 1,
                     figure_job("fig9_hysteresis"): 1, ("caption", "figure=fig5_energy"): 1,
                     ("caption", "figure=fig9_hysteresis"): 1})
    # the step is occupation.nc's continuation_dwell_periods, Fig. 11's dashed line: not its runs
    expected.update({("aggregate_occupation", "study=occupation"): 1, figure_job("fig10_occupation"): 1,
                     figure_job("fig11_residence"): 1, ("caption", "figure=fig10_occupation"): 1,
                     ("caption", "figure=fig11_residence"): 1})
    assert done.planned() == expected


OCCUPATION_SCAN = "f50_N2_phi0.5_p8t0"  # the occupation study's runs: a scan of their own length
OCCUPATION_CAPTIONS = ("fig5_energy", "fig9_hysteresis", "fig10_occupation", "fig11_residence")
"""The captions that quote occupation.nc (workflow/rules/report.smk)."""


def test_the_occupation_study_is_batches_of_its_own_aggregate_and_two_figures(done):
    """More replicas of the occupation study rerun its own batch (not the coexistence
    study's batch of the same N and Gamma), occupation.nc, Figs. 10-11 and the captions that
    quote it (those of Figs. 5 and 9 set their points and steps against the long runs)."""
    done.write_config(with_change(TINY, lambda c: c["studies"]["occupation"].update(replicas=3)))
    assert done.planned() == Counter({
        ("simulate_runs", batch(OCCUPATION_SCAN, 20)): 1, ("aggregate_occupation", "study=occupation"): 1,
        **{figure_job(figure): 1 for figure in OCCUPATION_CAPTIONS},   # a figure includes its caption's numbers
        **{("caption", f"figure={figure}"): 1 for figure in OCCUPATION_CAPTIONS}})


def test_the_smoke_config_plans_the_occupation_study(tmp_path):
    """CI's smoke run makes occupation.nc from one batch of long runs, and Figs. 10-11."""
    work = Workflow.create(tmp_path, merged_config("config.yaml", "smoke.yaml"))
    planned = work.planned()
    assert planned[("simulate_runs", "scan=f50_N3_phi0.5_p600t0, bin=b001")] == 1
    for job in (("aggregate_occupation", "study=occupation"), figure_job("fig10_occupation"),
                figure_job("fig11_residence"), ("caption", "figure=fig10_occupation"),
                ("caption", "figure=fig11_residence")):
        assert planned[job] == 1, job


def test_occupation_block_settings_rerun_only_the_occupation_analysis(done):
    done.write_config(with_change(TINY, lambda c: c["occupation"].update(block_periods=3)))
    assert set(done.planned()) == {("aggregate_occupation", "study=occupation"),
                                   *(figure_job(figure) for figure in OCCUPATION_CAPTIONS),
                                   *(("caption", f"figure={figure}") for figure in OCCUPATION_CAPTIONS)}


def test_occupation_runs_too_short_for_a_block_are_one_clean_error(tiny):
    tiny.write_config(with_change(TINY, lambda c: c["studies"]["occupation"].update(periods=3)))
    proc = tiny.snakemake("--dry-run", check=False)
    assert proc.returncode != 0 and "Traceback" not in proc.stderr
    assert ("Error in the workflow config: studies.occupation.periods = 3: needs at least "
            "occupation.skip_periods + occupation.block_periods = 4") in proc.stderr


FIG7_LONG_SCANS = ("f25_N1_phi0.5_p8t0", "f50_N1_phi0.5_p8t0")
TINY_FIG7_LONG = with_change(TINY, lambda c: c["studies"].update(fig7_occupation={
    "grid": {"Gamma": [20], "phi": [0.5], "N": [1], "f": [25, 50]}, "replicas": 2, "periods": 8,
    "transient_periods": 0, "occupation": True}))
"""TINY with long runs on part of Fig. 7's grid, read for occupation (as config/fig7_long.yaml)."""


def test_long_runs_on_fig7_s_grid_are_a_dataset_of_their_own_that_fig7_draws(tmp_path):
    """A real run of Fig. 7 with the fig7_occupation study: its 4 runs (N = 1 at both
    frequencies, 2 replicas) read as levels into results/sweeps/fig7_occupation.nc, not
    into occupation.nc; Fig. 7 drawn with the long-run panels beside the replicas' (the
    figure wider) and its caption quoting them; without the study, Fig. 7 is the replicas' alone."""
    work = Workflow.create(tmp_path, TINY_FIG7_LONG)
    work.snakemake("results/figures/fig7_phase_diagram_N.png", cores=2)
    occ = open_dataset(work.root / "results" / "sweeps" / "fig7_occupation.nc")
    assert {d: occ.sizes[d] for d in ("Gamma", "phi", "N", "f", "level")} == {
        "Gamma": 1, "phi": 1, "N": 1, "f": 2, "level": 2}
    assert occ["runs"].values.ravel().tolist() == [2, 2] and occ.attrs["block_periods"] == 2
    assert (occ["analysed_periods"].values == 2 * (8 - 2)).all()
    assert not (work.root / "results" / "sweeps" / "occupation.nc").exists()
    assert (work.root / "results" / "logs" / "aggregate_occupation" / "fig7_occupation.log").exists()
    for scan in FIG7_LONG_SCANS:
        assert list(open_dataset(work.root / "results" / "runs" / scan / "b020.nc")["run"].values) == [
            "G20_r0", "G20_r1"]
    caption = (work.root / "results" / "captions" / "fig7_phase_diagram_N.rst").read_text()
    assert "The long runs beside them" in caption and "f = 25 Hz, 1 point, 2 runs of 8 periods a point" in caption
    with_runs = png_width(work.root / "results" / "figures" / "fig7_phase_diagram_N.png")
    work.write_config(TINY)
    work.snakemake("results/figures/fig7_phase_diagram_N.png", cores=2)
    # twice the panels, though not twice the pixels: the figure is cut to its contents,
    # and the replicas' view alone is as wide as its title
    assert png_width(work.root / "results" / "figures" / "fig7_phase_diagram_N.png") < 0.9 * with_runs
    assert "The long runs" not in (work.root / "results" / "captions" / "fig7_phase_diagram_N.rst").read_text()


def png_width(path: Path) -> int:
    """Pixels across, from the PNG's header (IHDR)."""
    return int.from_bytes(path.read_bytes()[16:20], "big")


def test_adding_long_runs_on_fig7_s_grid_reruns_only_fig7_s_parts(done):
    """The overlay on a finished study: its own batches, their dataset, Fig. 7 and its caption."""
    done.write_config(TINY_FIG7_LONG)
    assert done.planned() == Counter({
        **{("simulate_runs", batch(scan, 20)): 1 for scan in FIG7_LONG_SCANS},   # read as levels: no summaries
        ("aggregate_occupation", "study=fig7_occupation"): 1, figure_job("fig7_phase_diagram_N"): 1,
        ("caption", "figure=fig7_phase_diagram_N"): 1})


def test_with_long_runs_on_fig7_s_grid_restyling_fig7_reruns_only_fig7(tmp_path):
    work = Workflow.create(tmp_path, TINY_FIG7_LONG)
    planned = work.planned()
    assert planned[("aggregate_occupation", "study=fig7_occupation")] == 1
    assert planned[("aggregate_occupation", "study=occupation")] == 1
    assert all(planned[("simulate_runs", batch(scan, 20))] == 1 for scan in FIG7_LONG_SCANS)
    work.mark_done()
    module = work.root / "src" / "granpipe" / "figures" / "fig7_phase_diagram_N.py"
    module.write_text(module.read_text() + "\nMARKER_SIZE = 3\n")
    assert work.planned() == Counter({figure_job("fig7_phase_diagram_N"): 1})


def test_restyling_a_figure_reruns_only_that_figure(done):
    module = done.root / "src" / "granpipe" / "figures" / "fig5_energy.py"
    module.write_text(module.read_text() + "\nMARKER_SIZE = 3\n")
    assert done.planned() == Counter({figure_job("fig5_energy"): 1})
    done.snakemake("--touch")
    done.write_config(with_change(TINY, lambda c: c["figures"]["fig4_collisions"].update(closeup_periods=0.02)))
    assert done.planned() == Counter({figure_job("fig4_collisions"): 1})


def test_editing_one_figure_s_script_reruns_only_that_figure(done):
    """One rule draws every figure, each job with the script of its own figure
    (``script:`` takes the wildcard): Snakemake compares a job's outputs with
    that script's time, so an edit reruns its figure and no other."""
    script = done.root / "workflow" / "scripts" / "fig9_hysteresis.py"
    script.write_text(script.read_text() + "\n# an edit\n")
    assert done.planned() == Counter({figure_job("fig9_hysteresis"): 1})


def test_editing_a_kernel_reruns_every_simulation(done):
    kernel = done.root / "src" / "granpipe" / "kernels" / "verlet.py"
    kernel.write_text(kernel.read_text() + "\n# an edit\n")
    planned = done.planned()
    simulated = {where for rule, where in planned if rule in ("simulate", "simulate_runs")}
    assert len(simulated) == len(list((done.root / "results" / "runs").glob("*/*")))
    assert sum(rule == "continuation" for rule, _ in planned) == 2


def test_editing_the_analysis_resummarises_every_batch_but_not_the_runs_alone(done):
    """The occupation study's batches hold no summaries (read as levels, plan.check_occupation_studies):
    an edit of the analysis reruns every other batch, never theirs."""
    module = done.root / "src" / "granpipe" / "analysis" / "modes.py"
    module.write_text(module.read_text() + "\n# an edit\n")
    planned = done.planned()
    assert not (done.root / "results" / "summaries" / OCCUPATION_SCAN).exists()
    assert not any(rule == "simulate_runs" for rule, _ in planned)
    summarised = {where for rule, where in planned if rule == "simulate"}
    assert len(summarised) == len(list((done.root / "results" / "summaries").glob("*/*")))


def _reversed_keys(value):
    if isinstance(value, dict):
        return {name: _reversed_keys(value[name]) for name in reversed(list(value))}
    if isinstance(value, list):
        return [_reversed_keys(item) for item in value]
    return value


def test_reordered_and_reformatted_config_reruns_nothing(tmp_path):
    """The full config, done, then written again with every mapping's keys in
    reverse order, in flow style and with a comment: the same content, so
    nothing reruns (Snakemake compares dict params as text, in key order)."""
    full = config_file("config.yaml")
    work = Workflow.create(tmp_path, full)
    work.mark_done()
    text = yaml.safe_dump(_reversed_keys(full), sort_keys=False, default_flow_style=True)
    assert text != (tmp_path / "config" / "config.yaml").read_text()
    (tmp_path / "config" / "config.yaml").write_text("# the same study, reformatted\n" + text)
    assert not work.planned()


@pytest.mark.slow
def test_smoke_config_runs_end_to_end(tmp_path):
    """The CI smoke workflow, for real: every rule runs and every figure appears."""
    work = Workflow.create(tmp_path, merged_config("config.yaml", "smoke.yaml"))
    work.snakemake(cores=2)
    for name in ("fig2_positions", "fig3_phase", "fig4_collisions", "fig5_energy",
                 "fig6_phase_diagram_phi", "fig7_phase_diagram_N", "fig8_accuracy_cost", "fig9_hysteresis",
                 "fig10_occupation", "fig11_residence"):
        for ext in ("pdf", "png"):
            assert (tmp_path / "results" / "figures" / f"{name}.{ext}").stat().st_size > 0
    occ = open_dataset(tmp_path / "results" / "sweeps" / "occupation.nc")
    assert (occ.sizes["Gamma"], occ.sizes["N"], occ.sizes["level"]) == (2, 1, 4)  # N = 3: levels 0..3
    assert (occ["runs"].values == 2).all() and (occ["run_periods"].values == 600).all()
    # Gamma = 20 serves Figs. 2 to 6: one run, recording what Figs. 2 and 4 both asked for
    shared = tmp_path / "results" / "runs" / "f50_N5_phi0.5" / "b002.nc"  # bins of width 10
    observables = json.loads(open_dataset(f"{shared}::{RUN}").attrs["scene"])["observables"]
    assert observables["trajectory_windows"] == [[38.0, 40.0], [39.0, 40.0]]
    assert observables["trajectory_interval_s"] == 1.0e-6


def test_damaged_run_file_is_planned_and_a_dry_run_deletes_nothing(done):
    """A truncated point file makes its batch a job again (and what reads it);
    the dry run that says so leaves the file as it is; a sound batch stays done."""
    runs = sorted((done.root / "results" / "runs").glob("*/*.nc"))
    damaged, sound = runs[0], runs[1]
    damaged.write_bytes(b"\x89HDF\r\n\x1a\n" + b"\0" * 64)  # cut-off HDF5
    out = done.dry_run()
    jobs = done.planned()
    assert jobs[("simulate", f"scan={damaged.parent.name}, bin={damaged.stem}")] == 1
    assert f"{damaged.relative_to(done.root)} is damaged" in out
    assert damaged.read_bytes() == b"\x89HDF\r\n\x1a\n" + b"\0" * 64
    assert ("simulate", f"scan={sound.parent.name}, bin={sound.stem}") not in jobs
    # through a marker that the job making it waits for (no private Snakemake API)
    marks = [job for job in jobs if job[0] == "mark_damaged"]
    assert len(marks) == 1 and marks[0][1].startswith(f"path={damaged.relative_to(done.root)}, stamp=")
    assert not (done.root / "results" / ".damaged").exists()
    for flags in (["--lint"], ["--summary"], ["--detailed-summary"]):
        done.snakemake(*flags)
        assert damaged.exists(), flags


def _leftover(folder: Path, target: str, pid: int, host: str | None = None) -> Path:
    """A temporary file as granpipe.tempfiles names it, of writer (host, pid)."""
    from granpipe.tempfiles import host_name

    path = folder / f".{target}.{host or host_name()}.{pid}.0123456789ab.tmp"
    path.write_bytes(b"\x89HDF\r\n\x1a\n")
    return path


def _dead_pid() -> int:
    proc = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True)
    return int(proc.stdout)


def test_only_a_real_run_removes_temporary_files_and_only_those_of_gone_writers(ran):
    """A killed write leaves .<name>.nc.<host>.<pid>.<hex>.tmp. Dry runs, --lint,
    --summary leave every such file; a real run (its onstart) removes the ones
    whose writer is gone: this host's with a dead pid, another host's a day
    old. A live writer's file, and a young one of another host, stay."""
    runs = ran.root / "results" / "runs" / "f50_N5_phi0.5"
    dead = _leftover(runs, "b020.nc", _dead_pid())
    alive = _leftover(runs, "b021.nc", os.getpid())
    foreign_young = _leftover(runs, "b022.nc", 12345, host="node-elsewhere")
    foreign_old = _leftover(runs, "b023.nc", 12345, host="node-gone")
    old = time.time() - 2 * 24 * 3600
    os.utime(foreign_old, (old, old))
    for flags in (["--dry-run"], ["--lint", "text"], ["--summary"], ["--list-changes", "params"]):
        ran.snakemake(*flags, *REAL_TARGETS)
        assert all(p.exists() for p in (dead, alive, foreign_young, foreign_old)), flags
    assert "Nothing to be done" in ran.dry_run(*REAL_TARGETS)  # a temporary file is nobody's output
    proc = ran.snakemake(REAL_TARGETS[0], "--forcerun", "simulate")  # a real run, one job
    assert f"removed {dead.relative_to(ran.root)}" in proc.stderr, proc.stderr
    assert not dead.exists() and not foreign_old.exists()
    assert alive.exists() and foreign_young.exists()
    assert {p.name for p in runs.glob("*.nc")} == {"b016.nc", "b020.nc"}  # the finished files stay


_PAUSED_WRITER = """
import os, sys, time
from pathlib import Path
import numpy as np
from granpipe.datasets import write_netcdf
from granpipe.variables import make_dataset

ready, go, target = map(Path, sys.argv[1:])
rename = os.replace

def paused(temporary, path):  # the temporary file is complete: wait before the rename
    ready.write_text(str(temporary))
    while not go.exists():
        time.sleep(0.05)
    rename(temporary, path)

os.replace = paused  # granpipe.tempfiles.atomic's rename, however the file itself is written
write_netcdf(make_dataset({}, {"grain": np.arange(3)}, {"title": "a write in progress"}), target)
"""


@pytest.mark.slow  # about a minute: two workflow runs and a writer, at once (CI runs it)
def test_concurrent_runs_and_a_write_in_progress_lose_nothing(ran, tmp_path):
    """Two workflow invocations at once in one project, while a third process
    (a cluster job, say) is inside a write: each invocation's clean-up leaves
    the write alone, every rename succeeds and no file is lost."""
    ready, go = tmp_path / "ready", tmp_path / "go"
    target = ran.root / "results" / "sweeps" / "in_progress.nc"
    writer = subprocess.Popen([sys.executable, "-c", _PAUSED_WRITER, str(ready), str(go), str(target)],
                              env=ran.env(), stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 60
    while not ready.exists() and writer.poll() is None and time.monotonic() < deadline:
        time.sleep(0.05)
    assert ready.exists(), (f"the writer ended (status {writer.returncode}) without pausing before its rename: "
                            + writer.stderr.read() if writer.poll() is not None else "writer never got ready")
    temporary = Path(ready.read_text())
    runs = [subprocess.Popen([sys.executable, "-m", "snakemake", "--cores", "1", target_, "--forcerun", "simulate"],
                             cwd=ran.root, env=ran.env(), stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
            for target_ in REAL_TARGETS]
    outputs = [proc.communicate(timeout=300)[0] for proc in runs]
    assert [proc.returncode for proc in runs] == [0, 0], "\n".join(outputs)
    assert all("1 of 1 steps (100%) done" in out for out in outputs), "\n".join(outputs)
    assert temporary.exists(), "a workflow run removed the temporary file of a write in progress"
    go.touch()
    assert writer.wait(timeout=60) == 0, writer.stderr.read()
    assert open_dataset(target).attrs["title"] == "a write in progress"
    for stage in ("runs", "summaries"):  # every batch file is there, whole, and nothing else
        folder = ran.root / "results" / stage / "f50_N5_phi0.5"
        assert sorted(p.name for p in folder.iterdir()) == ["b016.nc", "b020.nc"]
        for batch, point in (("b016", "G16_r0"), ("b020", RUN)):
            open_dataset(f"{folder / batch}.nc::{point}")
    assert not list((ran.root / "results").glob("**/*.tmp"))


def test_damaged_output_is_rebuilt_in_the_same_run(ran):
    """A real run finds a truncated run file, reruns its batch before the
    summary reads it, and leaves the other batch alone: one run suffices,
    through public Snakemake alone (a marker input, rule mark_damaged)."""
    damaged = ran.root / "results" / "runs" / "f50_N5_phi0.5" / "b020.nc"
    summary = ran.root / "results" / "summaries" / "f50_N5_phi0.5" / "b020.nc"
    sound = ran.root / "results" / "runs" / "f50_N5_phi0.5" / "b016.nc"
    sound_made = sound.stat().st_mtime_ns
    whole = damaged.read_bytes()
    damaged.write_bytes(whole[: len(whole) // 2])
    proc = ran.snakemake(*REAL_TARGETS)
    assert "is damaged (truncated" in proc.stderr, proc.stderr
    assert open_dataset(damaged).sizes == open_dataset_from_bytes(whole).sizes
    assert open_dataset(f"{summary}::{RUN}").attrs["scene"] == open_dataset(f"{damaged}::{RUN}").attrs["scene"]
    assert sound.stat().st_mtime_ns == sound_made
    # its marker stays, an input of the job as before, so that the next call plans nothing
    assert len(list((ran.root / "results").glob(".damaged/**/b020.nc.*.mark"))) == 1
    assert "Nothing to be done" in ran.dry_run(*REAL_TARGETS)
    # a later damage of the same file has a marker of its own, and is rebuilt as well
    damaged.write_bytes(whole[: len(whole) // 3])
    assert "is damaged (truncated" in ran.snakemake(*REAL_TARGETS).stderr
    assert open_dataset(damaged).sizes == open_dataset_from_bytes(whole).sizes
    assert len(list((ran.root / "results").glob(".damaged/**/b020.nc.*.mark"))) == 2
    assert "Nothing to be done" in ran.dry_run(*REAL_TARGETS)


def test_a_new_point_in_a_batch_simulates_only_that_point(ran):
    """Adding Gamma = 16.5 to Fig. 3 reruns the batch b016 (its params changed),
    and the job takes Gamma = 16 from the batch's previous file: one run simulated, not two."""
    ran.write_config(with_change(TINY, lambda c: c["studies"]["fig3_phase"]["grid"].update(Gamma=[16, 16.5, 20])))
    ran.snakemake(REAL_TARGETS[0])
    log = (ran.root / "results" / "logs" / "simulate" / "f50_N5_phi0.5" / "b016.log").read_text()
    assert "G16.5_r0: simulated" in log and "G16_r0: reused" in log, log
    assert "1 simulated, 1 reused" in log, log
    summaries = open_dataset(ran.root / "results" / "summaries" / "f50_N5_phi0.5" / "b016.nc")
    assert list(summaries["run"].values) == ["G16_r0", "G16.5_r0"]


def test_occupation_of_a_real_run_is_one_dataset_of_the_study_s_runs(ran):
    """The occupation study simulated (2 runs of 8 periods, impacts from period 0)
    and read as levels: occupation.nc on (Gamma, phi, N, f, level) with the
    continuation dwell of the coexistence study in its attributes."""
    ran.snakemake("results/sweeps/occupation.nc", cores=2)
    assert not (ran.root / "results" / "summaries" / OCCUPATION_SCAN).exists()   # nothing reads them
    runs = open_dataset(ran.root / "results" / "runs" / OCCUPATION_SCAN / "b020.nc")
    assert list(runs["run"].values) == ["G20_r0", "G20_r1"]
    assert runs["kinetic_energy"].sizes["period"] == 8  # the study's length, not the scene's 4
    occ = open_dataset(ran.root / "results" / "sweeps" / "occupation.nc")
    assert {d: occ.sizes[d] for d in ("Gamma", "phi", "N", "f", "level")} == {
        "Gamma": 1, "phi": 1, "N": 1, "f": 1, "level": 3}
    assert occ.attrs["continuation_dwell_periods"] == 4 and occ.attrs["block_periods"] == 2
    assert occ.attrs["skip_periods"] == 2 and occ.attrs["bootstrap_draws"] == 20
    point = occ.isel(Gamma=0, phi=0, N=0, f=0)
    assert int(point["runs"]) == 2 and int(point["analysed_periods"]) == 2 * (8 - 2)
    # the shares of the levels and the unresolved time cover the analysed time
    assert float(point["occupation"].sum() + point["unresolved_time_fraction"]) == pytest.approx(1.0)
    for name in ("residence_time", "switch_rate", "transition_count", "snapshot_fraction"):
        assert name in occ


def open_dataset_from_bytes(data: bytes):
    import tempfile

    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "copy.nc"
        path.write_bytes(data)
        return open_dataset(path)


def _job_pids(root: Path, script: str) -> list[int]:
    """PIDs of the processes running a Snakemake job script of the workflow in
    root (from /proc; another workflow on this machine may run the same script)."""
    pids = []
    for cmdline in Path("/proc").glob("[0-9]*/cmdline"):
        try:
            args = cmdline.read_bytes().split(b"\0")
        except OSError:
            continue
        if any(arg.startswith(str(root).encode()) and arg.endswith(script.encode()) for arg in args):
            pids.append(int(cmdline.parent.name))
    return pids


@pytest.mark.parametrize("how", ["SIGINT to snakemake", "SIGTERM to the job"])
def test_killed_job_leaves_no_output_and_only_it_reruns(how, tmp_path):
    """A simulation job interrupted (Ctrl-C on snakemake, or SIGTERM to the job
    itself; a SIGTERM to snakemake lets running jobs finish): nothing
    half-written is left, and the next dry run plans that job again (that no
    other job reruns is test_damaged_run_file_is_removed_and_rebuilt_never_read's
    and the incremental tests' business)."""
    import signal

    # a batch that runs for seconds (verlet, 100 periods), so that it can be hit
    slow = {**TINY["scene"]["integration"], "dt_s": 1.0e-8, "periods": 100}
    work = Workflow.create(tmp_path, {**TINY, "scene": {**TINY["scene"], "integration": slow}})
    target = "results/runs/f50_N5_phi0.5/b020.nc"
    proc = subprocess.Popen([sys.executable, "-m", "snakemake", "--cores", "1", target], cwd=work.root, env=work.env(),
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    log = work.root / "results" / "logs" / "simulate" / "f50_N5_phi0.5" / "b020.log"
    deadline = time.monotonic() + 120
    while not log.exists() and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.05)
    assert proc.poll() is None, "the job ended before it could be killed"
    if how == "SIGINT to snakemake":
        proc.send_signal(signal.SIGINT)
    else:
        (pid,) = _job_pids(work.root, "simulate.py") or [None]
        assert pid, "no job process found"
        os.kill(pid, signal.SIGTERM)
    proc.wait(timeout=120)
    output = proc.stdout.read().decode()
    # Nothing half-written: no temporary file, and a batch file only if whole
    # (the job may have finished its run before the signal reached it).
    if (work.root / target).exists():
        open_dataset(work.root / target)
    assert not list((work.root / "results").glob("**/.*.tmp")), output
    replan = work.snakemake("--dry-run", target)
    assert "simulate" in replan.stdout + replan.stderr, output
    assert "Nothing to be done" not in replan.stdout + replan.stderr


def test_a_job_killed_mid_batch_keeps_its_finished_runs_and_damages_nothing(tmp_path):
    """SIGKILL to a simulate job once it has finished a run of its batch of
    three (issue 21, 5a): no batch file, no temporary file is left, the
    finished runs wait in the job's checkpoint folder, and the next
    snakemake simulates only the unfinished runs, then removes the folder."""
    import signal

    # three replicas of about a second each (verlet, 100 periods at 2e-7 s)
    config = with_change(TINY, lambda c: (c["scene"]["integration"].update(periods=100),
                                          c["studies"]["fig3_phase"].update(replicas=3)))
    work = Workflow.create(tmp_path, config)
    target = "results/runs/f50_N5_phi0.5/b020.nc"
    checkpoints = work.root / "results" / "checkpoints" / "runs" / "f50_N5_phi0.5" / "b020"
    proc = subprocess.Popen([sys.executable, "-m", "snakemake", "--cores", "1", target], cwd=work.root, env=work.env(),
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    deadline = time.monotonic() + 300
    while not list(checkpoints.glob("*.ckpt")) and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.02)
    (pid,) = _job_pids(work.root, "simulate.py") or [None]
    assert pid and proc.poll() is None, "the job ended before it could be killed"
    os.kill(pid, signal.SIGKILL)
    proc.wait(timeout=120)
    output = proc.stdout.read().decode()
    finished = len(list(checkpoints.glob("*.ckpt")))
    assert 1 <= finished < 3, output
    assert not (work.root / target).exists(), output
    assert not list((work.root / "results").glob("**/.*.tmp")), output
    work.snakemake(target, check=True)
    log = (work.root / "results" / "logs" / "simulate" / "f50_N5_phi0.5" / "b020.log").read_text()
    assert f"{3 - finished} simulated, {finished} reused" in log, log
    assert list(open_dataset(work.root / target)["run"].values) == ["G20_r0", "G20_r1", "G20_r2"]
    assert not checkpoints.exists()


def _file_size_limited(limit_bytes: int):
    """For subprocess.run's preexec_fn: writes past limit_bytes fail with EFBIG
    (SIGXFSZ ignored, as a full file system fails them with ENOSPC)."""
    import resource
    import signal

    def limit():
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit_bytes, resource.RLIM_INFINITY))

    return limit


def test_a_write_past_a_file_size_limit_names_the_file_leaves_nothing_and_the_next_run_completes(ran):
    """Batch b020 again (Fig. 4's point, a 1e-6 s trajectory: its run file is
    ~0.5 MB) under a 200 kB file-size limit: the job fails naming the file it
    could not write, no partial or temporary file is left under results/, and
    the next run with room makes the batch."""
    target = REAL_TARGETS[1].replace("summaries", "runs")
    outputs = [ran.root / output for output in (target, REAL_TARGETS[1])]

    def make_anew():
        # the batch's files are update() outputs: the job would reuse their runs, and
        # Snakemake copies them aside before it (a copy that would meet the limit first)
        for output in outputs:
            output.unlink()

    # once with room and simulating, so that numba's cache in this copy holds the
    # kernels (its own save would fail first: a traceback of numba's, left alone here)
    make_anew()
    ran.snakemake("--forcerun", target, "--", target)
    made = open_run(ran.root / target, RUN)
    make_anew()
    command = [sys.executable, "-m", "snakemake", "--cores", "1", "--forcerun", target, "--", target]
    proc = subprocess.run(command, cwd=ran.root, env=ran.env(), capture_output=True, text=True,
                          preexec_fn=_file_size_limited(200_000), timeout=600)
    log_path = ran.root / "results" / "logs" / "simulate" / "f50_N5_phi0.5" / "b020.log"
    assert proc.returncode != 0 and log_path.exists(), (proc.stdout + proc.stderr)[-3000:]
    log = log_path.read_text()
    # the first file that meets the limit: the run's checkpoint, or a batch file
    assert re.search(r"results/\S+\.(ckpt|nc): cannot be written", log) and "ulimit -f" in log, log[-3000:]
    results = ran.root / "results"
    assert not list(results.glob("**/.*.tmp")), list(results.glob("**/.*.tmp"))
    for path in results.glob("**/*.nc"):   # every file that is there is whole
        open_dataset(path)
    ran.snakemake(target)
    again = open_run(ran.root / target, RUN)
    assert again.sizes["time"] > 10_000 and again["x"].equals(made["x"])
