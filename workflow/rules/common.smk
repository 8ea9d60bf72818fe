# Helpers of the workflow, and only helpers: from the studies of the config to
# the simulated points, their batches and the files each rule reads.
#
# A point is one simulation, (Gamma, phi, N, f) on top of config["scene"]. A
# point that several studies share is simulated once, recording what every one
# of them needs. Points are simulated in batches, one job per batch: the points
# of one scan (same f, N, phi) whose Gamma falls in the same bin of width
# batching.Gamma_bin_width. Bins are fixed intervals of Gamma, not chunks of a
# list, so adding or moving one Gamma value changes only its own bin's jobs.
import hashlib
import math
import os
import shutil
import sys
from collections import namedtuple
from pathlib import Path

import netCDF4

import granpipe
from granpipe.tempfiles import TEMPORARY_GLOB
from granpipe.scene import Scene

PACKAGE = Path(granpipe.__file__).parent

# Compiled numba kernels are cached under the project and shared by all jobs,
# so that only the first job of a fresh checkout pays for compilation.
os.environ.setdefault("NUMBA_CACHE_DIR", str(Path("results/.numba").resolve()))

Point = namedtuple("Point", ["Gamma", "phi", "N", "f"])

SWEEP_STUDIES = [
    "fig3_phase",
    "fig5_energy",
    "fig6_phase_diagram_phi",
    "fig7_phase_diagram_N",
]
FIGURES = [
    "fig2_positions",
    "fig3_phase",
    "fig4_collisions",
    "fig5_energy",
    "fig6_phase_diagram_phi",
    "fig7_phase_diagram_N",
    "fig8_accuracy_cost",
]


def axis_values(items):
    """Numbers and {from, to, step} ranges (both ends included), sorted, unique.

    Values are rounded to 1e-6 so that a range and a listed number that mean
    the same Gamma name the same point.
    """
    values = set()
    for item in items:
        if isinstance(item, dict):
            count = round((item["to"] - item["from"]) / item["step"])
            values.update(
                round(item["from"] + i * item["step"], 6) for i in range(count + 1)
            )
        else:
            values.add(round(item, 6))
    return sorted(values)


def grid_points(grid):
    """The points of a grid (the product of its axes) or of a list of grids."""
    if isinstance(grid, list):
        return sorted({point for part in grid for point in grid_points(part)})
    return [
        Point(Gamma, phi, N, f)
        for f in axis_values(grid["f"])
        for N in axis_values(grid["N"])
        for phi in axis_values(grid["phi"])
        for Gamma in axis_values(grid["Gamma"])
    ]


def merge_observables(requests):
    """What a point records: the union of what its studies ask for.

    Flags are or-ed, trajectory windows joined, and the finest sampling
    interval wins, so every study finds at least what it asked for.
    """
    merged = {}
    for request in requests:
        for key, value in request.items():
            if key in ("energy", "impacts", "episodes"):
                merged[key] = merged.get(key, False) or value
            elif key == "trajectory_windows":
                windows = merged.setdefault(key, [])
                windows.extend(w for w in value if w not in windows)
            elif key == "trajectory_interval_s":
                merged[key] = min(merged.get(key, math.inf), value)
    return merged


def point_scene(point, requests):
    """The scene of a point as a plain dict, validated by granpipe.scene."""
    base = config["scene"]
    data = {section: dict(base.get(section) or {}) for section in base}
    data.setdefault("grains", {})["N"] = point.N
    data["tube"] = {"phi": point.phi}
    data.setdefault("drive", {}).update(Gamma=point.Gamma, frequency_Hz=point.f)
    data.setdefault("observables", {}).update(merge_observables(requests))
    return Scene.from_dict(data).to_dict()


def scan_id(point):
    return f"f{point.f:g}_N{point.N}_phi{point.phi:g}"


def bin_id(point):
    # 1e-9: a Gamma on a bin edge (0.3 / 0.1 = 2.999...) joins the bin it starts
    return (
        f"b{math.floor(point.Gamma / config['batching']['Gamma_bin_width'] + 1e-9):03d}"
    )


def point_file(point):
    """Path of a point's file inside its batch folder, relative to the stage folder."""
    return f"{scan_id(point)}/{bin_id(point)}/G{point.Gamma:g}.nc"


STUDY_POINTS = {
    name: grid_points(study["grid"]) for name, study in config["studies"].items()
}


def _point_scenes():
    requests = {}
    for name, points in STUDY_POINTS.items():
        observables = config["studies"][name].get("observables", {})
        for point in points:
            requests.setdefault(point, []).append(observables)
    return {point: point_scene(point, reqs) for point, reqs in requests.items()}


POINT_SCENES = _point_scenes()


def remove_damaged_outputs(results="results"):
    """Remove outputs holding an unreadable netCDF (truncated by a crash, or
    corrupt) before the DAG is built, so Snakemake rebuilds them and no rule
    ever reads them. A damaged point file takes its whole batch folder with it
    (the folder is the job's output). Opening a header costs ~1 ms a file.
    Also removes the temporary files of writes that were killed mid-way."""
    root = Path(results)
    damaged = []
    for pattern, remove in (
        ("runs/*/*/*.nc", "folder"),
        ("summaries/*/*/*.nc", "folder"),
        ("sweeps/*.nc", "file"),
        ("accuracy/*.nc", "file"),
    ):
        for path in sorted(root.glob(pattern)):
            try:
                netCDF4.Dataset(path).close()
            except OSError:
                damaged.append((path, path.parent if remove == "folder" else path))
    # Temporary files of granpipe.datasets.write_netcdf that a killed job
    # (SIGKILL, power loss) never renamed: no rule reads them, remove them.
    for tmp in sorted(root.glob(f"**/{TEMPORARY_GLOB}")):
        tmp.unlink(missing_ok=True)
        print(f"granpipe: removed {tmp}, left by an interrupted write", file=sys.stderr)
    for path, output in damaged:
        if output.is_dir():
            shutil.rmtree(output, ignore_errors=True)
        else:
            output.unlink(missing_ok=True)
        print(
            f"granpipe: {path} is not a readable netCDF: removed {output}, "
            "it will be rebuilt",
            file=sys.stderr,
        )


remove_damaged_outputs()


def check_analysis_windows(scenes):
    """Refuse, at parse time, analysis windows that leave the simulated run."""
    for point, scene in scenes.items():
        periods = scene["integration"]["periods"]
        transient = scene["integration"]["transient_periods"]
        for key in ("window", "energy_window"):
            start, end = config["analysis"][key]
            if not transient <= start < end <= periods:
                raise ValueError(
                    f"analysis.{key} = {[start, end]}: needs scene.integration."
                    f"transient_periods = {transient} <= start < end <= "
                    f"scene.integration.periods = {periods} (point {point})"
                )


check_analysis_windows(POINT_SCENES)

BATCHES = {}
for _point in sorted(POINT_SCENES):
    BATCHES.setdefault((scan_id(_point), bin_id(_point)), []).append(_point)


def batch_points(wildcards):
    return BATCHES[(wildcards.scan, wildcards.bin)]


def batch_scenes(wildcards):
    """{file name in the batch folder: scene}; a changed scene reruns the batch."""
    return {Path(point_file(p)).name: POINT_SCENES[p] for p in batch_points(wildcards)}


def study_batches(stage, study):
    """The batch folders of a stage (runs, summaries) that hold a study's points."""
    batches = sorted({(scan_id(p), bin_id(p)) for p in STUDY_POINTS[study]})
    return [f"results/{stage}/{scan}/{bin}" for scan, bin in batches]


def study_files(stage, study):
    return [f"results/{stage}/{point_file(p)}" for p in STUDY_POINTS[study]]


def source_hash(*names):
    """SHA-256 of package sources, relative to src/granpipe.

    Snakemake tracks a rule's own script but not the modules it imports; a
    hash of those modules as params makes an edit rerun the rule (params are
    a rerun trigger) while a mere touch, or a checkout that leaves them
    unchanged, does not.
    """
    digest = hashlib.sha256()
    for name in names:
        for path in sorted(PACKAGE.glob(name)):
            digest.update(path.relative_to(PACKAGE).as_posix().encode())
            digest.update(path.read_bytes())
    return digest.hexdigest()


# What each stage computes with, beyond its own script. Not scene.py (a changed
# default changes the scenes, which are params already) nor datasets.py (its
# registry holds names and units, not numbers): editing them reruns nothing.
SIMULATION_SOURCES = source_hash("kernels/*.py", "simulate.py", "physics.py")
ANALYSIS_SOURCES = source_hash("analysis/*.py", "physics.py")
ACCURACY_SOURCES = source_hash("accuracy.py", "collide.py") + SIMULATION_SOURCES


def figure_sources(figure):
    return source_hash("figures/__init__.py", f"figures/{figure}.py")


def rule_resources(name):
    return config["resources"][name]


def simulate_runtime(wildcards):
    """Minutes for a batch: its points times the per-point estimate."""
    per_point = rule_resources("simulate")["runtime_per_point"]
    return math.ceil(per_point * len(batch_points(wildcards)))


def all_targets():
    """Every figure, and every run and summary: they are results too, so a
    missing or removed one (see remove_damaged_outputs) is rebuilt."""
    figures = [
        f"results/figures/{figure}.{ext}"
        for figure in FIGURES
        for ext in ("pdf", "png")
    ]
    batches = [
        f"results/{stage}/{scan}/{bin}"
        for stage in ("runs", "summaries")
        for scan, bin in sorted(BATCHES)
    ]
    return figures + batches
