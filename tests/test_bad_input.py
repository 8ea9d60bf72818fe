"""Bad input gets a clear error (issue 6): one table of invalid inputs, each
tried from the Python API (Scene.from_dict / from_yaml), the CLI
(granpipe.cli.main, in process) and the Snakemake config (`snakemake -n` in a
copy of the workflow); every error must name the parameter and its allowed
range.

Each row: the scene (sections of granpipe.scene) that is wrong, the CLI flags
that say the same (None where no flag exists: the CLI then gets the scene as
a --scene file only), where the value sits in a workflow config (None where
the workflow has no such input), the parameter the error must name, and a
fragment of the allowed range it must state.
"""

from __future__ import annotations

import copy
import shutil
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest
import yaml

from granpipe import cli
from granpipe.scene import Scene, SceneError

ROOT = Path(__file__).resolve().parents[1]


@dataclass(frozen=True)
class Bad:
    scene: dict
    flags: tuple[str, ...] | None
    param: str
    allowed: str
    workflow: tuple | None = None   # (path of keys in the config, value)


TABLE: dict[str, Bad] = {
    "N=0": Bad({"grains": {"N": 0}}, ("--n", "0"), "grains.N", "integer >= 1",
               (("studies", "fig5_energy", "grid", "N"), [0])),
    "N<0": Bad({"grains": {"N": -3}}, ("--n", "-3"), "grains.N", "integer >= 1",
               (("studies", "fig5_energy", "grid", "N"), [-3])),
    "N not integer": Bad({"grains": {"N": 2.5}}, ("--n", "2.5"), "grains.N", "integer >= 1",
                         (("studies", "fig5_energy", "grid", "N"), [2.5])),
    "N wrong type": Bad({"grains": {"N": "five"}}, ("--n", "five"), "grains.N", "integer >= 1"),
    "phi=0": Bad({"tube": {"phi": 0.0}}, ("--phi", "0"), "tube.phi", "(0, 1)",
                 (("studies", "fig5_energy", "grid", "phi"), [0.0])),
    "phi<0": Bad({"tube": {"phi": -0.2}}, ("--phi", "-0.2"), "tube.phi", "(0, 1)",
                 (("studies", "fig5_energy", "grid", "phi"), [-0.2])),
    "phi=1": Bad({"tube": {"phi": 1.0}}, ("--phi", "1"), "tube.phi", "(0, 1)",
                 (("studies", "fig5_energy", "grid", "phi"), [1.0])),
    "phi>1": Bad({"tube": {"phi": 1.5}}, ("--phi", "1.5"), "tube.phi", "(0, 1)",
                 (("studies", "fig5_energy", "grid", "phi"), [1.5])),
    "phi wrong type": Bad({"tube": {"phi": "half"}}, ("--phi", "half"), "tube.phi", "(0, 1)"),
    "Gamma<0": Bad({"drive": {"Gamma": -1.0}}, ("--gamma", "-1"), "drive.Gamma", ">= 0",
                   (("studies", "fig5_energy", "grid", "Gamma"), [-1.0])),
    "Gamma nan": Bad({"drive": {"Gamma": float("nan")}}, ("--gamma", "nan"), "drive.Gamma", ">= 0"),
    "f<0": Bad({"drive": {"frequency_Hz": -50.0}}, ("--f", "-50"), "drive.frequency_Hz", "> 0",
               (("studies", "fig5_energy", "grid", "f"), [-50.0])),
    "f=0": Bad({"drive": {"frequency_Hz": 0.0}}, ("--f", "0"), "drive.frequency_Hz", "> 0",
               (("studies", "fig5_energy", "grid", "f"), [0.0])),
    # the step guard is the fixed-step reference's; the event integrator ignores dt_s
    "dt too large": Bad({"integration": {"integrator": "verlet", "dt_s": 1.0e-5}},
                        ("--integrator", "verlet", "--dt", "1e-5"), "integration.dt_s", "must be <="),
    "contact_steps too few": Bad({"integration": {"contact_steps": 4}}, ("--contact-steps", "4"),
                                 "integration.contact_steps", "integer >= 8",
                                 (("scene", "integration", "contact_steps"), 4)),
    "dt<0": Bad({"integration": {"dt_s": -1.0e-8}}, ("--dt=-1e-8",), "integration.dt_s", "> 0",
                (("scene", "integration", "dt_s"), -1.0e-8)),
    "unknown integrator": Bad({"integration": {"integrator": "rk4"}}, ("--integrator", "rk4"),
                              "integration.integrator", "verlet, event",
                              (("scene", "integration", "integrator"), "rk4")),
    "eta_sep=0": Bad({"contact": {"eta_sep": 0.0}}, ("--eta-sep", "0"), "contact.eta_sep", "(0, 1]",
                     (("scene", "contact", "eta_sep"), 0.0)),
    "eta_sep>1": Bad({"contact": {"eta_sep": 1.2}}, ("--eta-sep", "1.2"), "contact.eta_sep", "(0, 1]",
                     (("scene", "contact", "eta_sep"), 1.2)),
    "periods=0": Bad({"integration": {"periods": 0}}, ("--periods", "0"), "integration.periods",
                     "integer >= 1", (("scene", "integration", "periods"), 0)),
    "transient>=periods": Bad({"integration": {"periods": 3, "transient_periods": 3}},
                              ("--periods", "3", "--transient", "3"), "integration.transient_periods",
                              "< integration.periods", (("scene", "integration", "transient_periods"), 100_000)),
    "unknown key": Bad({"grains": {"colour": "red"}}, None, "grains.colour", "allowed:",
                       (("scene", "grains", "colour"), "red")),
    "unknown section": Bad({"gravity": {"on": True}}, None, "scene", "allowed:"),
    "wrong type (flag)": Bad({"effects": {"dissipation": "yes"}}, None, "effects.dissipation", "true or false",
                             (("scene", "effects", "dissipation"), "yes")),
    "window beyond run": Bad({"integration": {"periods": 10}, "observables": {"trajectory_windows": [[995, 1000]]}},
                             ("--periods", "10", "--trajectory", "995:1000"), "observables.trajectory_windows[0]",
                             "within the run", (("studies", "fig2_positions", "observables", "trajectory_windows"),
                                                [[995, 1000]])),
    "analysis window beyond run": Bad({}, None, "analysis.window", "integration.periods",
                                      (("analysis", "window"), [6, 50])),
}
TABLE_IDS = list(TABLE)


def _expect(message: str, bad: Bad) -> None:
    assert f"{bad.param} = " in message, f"error does not name {bad.param}: {message}"
    assert bad.allowed in message, f"error does not state the range {bad.allowed!r}: {message}"


# --- Python API -----------------------------------------------------------------

@pytest.mark.parametrize("case", [c for c in TABLE_IDS if TABLE[c].scene])
def test_api_rejects(case):
    bad = TABLE[case]
    with pytest.raises(SceneError) as err:
        Scene.from_dict(bad.scene)
    _expect(str(err.value), bad)


def test_api_rejects_non_yaml_and_non_mapping(tmp_path):
    path = tmp_path / "scene.yaml"
    path.write_text("grains: {N: 5\n  tube: [")
    with pytest.raises(SceneError, match="not valid YAML"):
        Scene.from_yaml(path)
    path.write_text("- 1\n- 2\n")
    with pytest.raises(SceneError, match=r"scene = \[1, 2\]: must be a mapping"):
        Scene.from_yaml(path)


# --- CLI ------------------------------------------------------------------------

def _run_cli(argv, capsys) -> tuple[int, str]:
    try:
        code = cli.main(argv)
    except SystemExit as exc:  # argparse
        code = exc.code
    return code, capsys.readouterr().err


@pytest.mark.parametrize("how", ["flags", "scene file"])
@pytest.mark.parametrize("case", [c for c in TABLE_IDS if TABLE[c].scene])
def test_cli_rejects(case, how, tmp_path, capsys):
    bad = TABLE[case]
    out = tmp_path / "run.nc"
    # two periods unless the case is about periods: a validation gap then costs
    # a fraction of a second instead of a 1000-period run
    short = [] if "periods" in bad.scene.get("integration", {}) else ["--periods", "2"]
    if how == "flags":
        if bad.flags is None:
            pytest.skip("no command-line flag for this parameter; covered by the scene file")
        argv = ["simulate", *bad.flags, *short, "-o", str(out)]
    else:
        scene = tmp_path / "scene.yaml"
        scene.write_text(yaml.safe_dump(bad.scene))
        argv = ["simulate", "--scene", str(scene), *short, "-o", str(out)]
    code, err = _run_cli(argv, capsys)
    assert code == 2
    assert err.startswith("granpipe: error: "), err
    _expect(err, bad)
    assert not out.exists()


def test_cli_rejects_non_yaml_scene(tmp_path, capsys):
    scene = tmp_path / "scene.yaml"
    scene.write_text("grains: {N: 5\n  tube: [")
    code, err = _run_cli(["simulate", "--scene", str(scene), "-o", str(tmp_path / "x.nc")], capsys)
    assert code == 2 and err.startswith("granpipe: error: scene file") and "not valid YAML" in err


def test_cli_rejects_bad_trajectory_text(tmp_path, capsys):
    code, err = _run_cli(["simulate", "--trajectory", "a-b", "-o", str(tmp_path / "x.nc")], capsys)
    assert code == 2 and err.startswith("granpipe: error: --trajectory = 'a-b': must be FIRST:LAST"), err


def test_cli_entry_point_exit_status(tmp_path):
    """The installed command, not just main(): status 2 and the message on stderr."""
    proc = subprocess.run([sys.executable, "-m", "granpipe.cli", "simulate", "--phi", "1.5",
                           "-o", str(tmp_path / "x.nc")], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    _expect(proc.stderr, TABLE["phi>1"])


# --- Snakemake config -------------------------------------------------------------

WORKFLOW_FILES = ("Snakefile", "config", "workflow")
HAS_WORKFLOW = all((ROOT / p).exists() for p in WORKFLOW_FILES) and \
    (ROOT / "workflow" / "schemas" / "config.schema.yaml").exists() and \
    (ROOT / "config" / "smoke.yaml").exists()
SNAKEMAKE = shutil.which("snakemake") or str(Path(sys.executable).with_name("snakemake"))


@pytest.fixture(scope="module")
def workflow_copy(tmp_path_factory):
    if not HAS_WORKFLOW or not Path(SNAKEMAKE).exists():
        pytest.skip("the Snakemake workflow (Snakefile, config/, workflow/schemas/) does not exist yet")
    dest = tmp_path_factory.mktemp("workflow")
    for p in WORKFLOW_FILES:
        src = ROOT / p
        (shutil.copytree if src.is_dir() else shutil.copy)(src, dest / p)
    if (ROOT / "matplotlibrc").exists():
        shutil.copy(ROOT / "matplotlibrc", dest / "matplotlibrc")
    return dest


def _dry_run(workdir: Path, config: dict | str) -> subprocess.CompletedProcess:
    path = workdir / "bad.yaml"
    path.write_text(config if isinstance(config, str) else yaml.safe_dump(config))
    return subprocess.run([SNAKEMAKE, "-n", "-j1", "--configfile", str(path)], cwd=workdir,
                          capture_output=True, text=True, timeout=120)


def _smoke_config(workdir: Path) -> dict:
    return yaml.safe_load((workdir / "config" / "smoke.yaml").read_text())


def test_workflow_accepts_smoke_config(workflow_copy):
    """Control: the unmodified smoke config passes the dry run."""
    proc = _dry_run(workflow_copy, _smoke_config(workflow_copy))
    assert proc.returncode == 0, proc.stderr[-2000:]


WORKFLOW_GAPS: dict[str, str] = {}  # cases the workflow does not catch yet, as strict xfails


@pytest.mark.parametrize("case", [
    pytest.param(c, marks=pytest.mark.xfail(strict=True, reason=WORKFLOW_GAPS[c])) if c in WORKFLOW_GAPS else c
    for c in TABLE_IDS if TABLE[c].workflow])
def test_workflow_rejects(case, workflow_copy):
    bad = TABLE[case]
    keys, value = bad.workflow
    config = copy.deepcopy(_smoke_config(workflow_copy))
    node = config
    for key in keys[:-1]:
        node = node.setdefault(key, {})
    node[keys[-1]] = value
    proc = _dry_run(workflow_copy, config)
    assert proc.returncode != 0, f"snakemake accepted {case}"
    _expect(proc.stdout + proc.stderr, bad)


def test_workflow_rejects_unknown_top_level_key(workflow_copy):
    config = _smoke_config(workflow_copy)
    config["colour"] = "red"
    proc = _dry_run(workflow_copy, config)
    assert proc.returncode != 0
    assert "colour" in proc.stdout + proc.stderr


def test_workflow_rejects_non_yaml_config(workflow_copy):
    proc = _dry_run(workflow_copy, "scene: {grains: [\n  : :")
    assert proc.returncode != 0
    # snakemake's own message; it does not name the file
    assert "not valid JSON or YAML" in proc.stdout + proc.stderr
