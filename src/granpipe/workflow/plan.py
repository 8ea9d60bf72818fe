"""From the studies of the config to points, scenes, batches and file names.

A point is one simulation, (Gamma, phi, N, f) on top of ``config["scene"]``.
A point that several studies share is simulated once, recording what every
one of them needs (:func:`merge_observables`). Points are simulated in
batches, one job per batch: the points of one scan (same f, N, phi) whose
Gamma falls in the same bin of width ``batching.Gamma_bin_width``. Bins are
fixed intervals of Gamma, not chunks of a list, so adding or moving one Gamma
value changes only its own bin's jobs.

A point holds the most replicas any of its studies asks for (``replicas``,
default 1): replica 0 starts from the paper's start and is the paper's
protocol, replicas r > 0 from seeded random starts (granpipe.starts). A study
that sets ``periods`` and ``transient_periods`` (the occupation study's long
runs, the coexistence study's replicas) has points of its own length
(:attr:`Point.length`), simulated apart from the same (Gamma, phi, N, f) of
other studies, in scans named ``..._p<periods>t<transient>``; it may also read
them over analysis windows of its own (``analysis``, :func:`length_analysis`).
Such a study marked ``occupation: true`` has
its runs read as levels (granpipe.analysis.occupation) into
results/sweeps/<study>.nc (:func:`check_occupation_studies`). A study
with a ``continuation`` also sweeps each of its scans along Gamma, one job per
scan and direction (:class:`Sweep`): each step continues from the previous
one's final state, and with ``seeds`` every state that the replicas found at
the previous Gamma is continued as well.

Files, relative to the project (the workflow's output layout, README): a
batch is one dataset along ``run`` (granpipe.batchfile), a run inside it is
referred to as ``file::name`` (:func:`run_name`, e.g. ``G20_r3``).

===================================================  =========================
results/runs/<scan>/<bin>.nc                         a batch's runs (scan
                                                     f50_N5_phi0.5, bin b004)
results/summaries/<scan>/<bin>.nc                    their summaries (none
                                                     for a scan that only
                                                     occupation studies hold)
results/continuation/<study>/<scan>/<direction>/     a sweep's runs.nc and
                                                     summaries.nc
results/checkpoints/...                              a running job's finished
                                                     runs (removed at its end)
results/sweeps/<study>.nc                            replica 0 of a study's
                                                     points on the grid
results/sweeps/<study>_states.nc                     the states of a study's
                                                     replicas and sweeps
results/sweeps/<study>.nc                            a study read for occupation:
                                                     levels, residence times
results/figures/<figure>.pdf, .png                   the figures
===================================================  =========================
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property
from typing import Any, Mapping, NamedTuple, Sequence

from granpipe.scene import Scene, SceneError
from granpipe.workflow.config import (ConfigError, as_counts, axis_values, check_analysis_windows,
                                      check_step_windows, key, points_per_study_limit)
from granpipe.workflow.figures import FIGURES

SWEEP_STUDIES = ("fig3_phase", "fig5_energy")
"""Studies aggregated into a sweep of the paper's protocol (results/sweeps/<study>.nc)."""
STATES_STUDIES = ("coexistence", "fig6_phase_diagram_phi", "fig7_phase_diagram_N")
"""Studies whose states are tabulated (results/sweeps/<study>_states.nc)."""
STAGES = ("runs", "summaries")
"""The per-batch stages: one file per batch, its runs along ``run``."""
REFERENCE_SEPARATOR = "::"
"""``file::name``: a run inside a batch file (granpipe.batchfile)."""
DIRECTIONS = ("up", "down")
"""Continuation sweeps: Gamma rising from the lowest value, falling from the highest
(the order of the ``direction`` axis of the states tables, granpipe.analysis.states)."""


class Point(NamedTuple):
    Gamma: float
    phi: float
    N: int
    f: float
    length: tuple[int, ...] = ()
    """(periods, transient_periods) of a study that sets its runs' length (the
    occupation study's long runs), () for the scene's: a point of another
    length is another simulation, in batches of its own (:func:`scan_id`)."""


AXES = ("Gamma", "phi", "N", "f")
"""A grid's axes: the fields of :class:`Point` that a study's grid spans."""


def grid_points(grid: Mapping | Sequence[Mapping], where: str, limit: int,
                length: tuple[int, ...] = ()) -> list[Point]:
    """The points of a grid (the product of its axes) or of a list of grids,
    sorted; a grid of more than ``limit`` points is refused before any is made.
    ``length``: the points' :attr:`Point.length`."""
    if not isinstance(grid, Mapping):
        if not grid:
            raise ConfigError(f"{where}: the list of grids is empty")
        points = sorted({p for i, part in enumerate(grid)
                         for p in grid_points(part, key(where, i), limit, length)})
        if len(points) > limit:
            raise ConfigError(f"{where}: {len(points)} points, more than limits.points_per_study = {limit}")
        return points
    axes = {name: axis_values(grid[name], key(where, name), limit) for name in AXES}
    axes["N"] = as_counts(axes["N"])
    count = math.prod(len(values) for values in axes.values())
    if count > limit:
        sizes = " x ".join(f"{len(axes[name])} {name}" for name in AXES)
        raise ConfigError(f"{where}: {count} points ({sizes}), more than "
                          f"limits.points_per_study = {limit}; raise the limit if you mean it")
    return [Point(Gamma, phi, N, f, length) for f in axes["f"] for N in axes["N"]
            for phi in axes["phi"] for Gamma in axes["Gamma"]]


def study_length(study: Mapping[str, Any]) -> tuple[int, ...]:
    """(periods, transient_periods) of a study that sets its runs' length, else ()."""
    if "periods" not in study:
        return ()
    return int(study["periods"]), int(study["transient_periods"])


def length_analysis(config: Mapping, scenes: Mapping[Point, Mapping]) -> dict[tuple[int, ...], dict[str, list]]:
    """Run length (:attr:`Point.length`) -> the analysis windows that its runs'
    summaries take (summarize_run's ``window`` and ``energy_window``): a study's
    own ``analysis`` for the points of its own length, the config's ``analysis``
    for every other. Checked against each length; refused where a study sets
    windows without a length of its own (its points would be other studies'
    too), or where two studies of one length ask for different windows (their
    runs are simulated, and summarised, once)."""
    chosen = {(): ("analysis", config["analysis"])}
    for name, study in config["studies"].items():
        where, length = key("studies", name, "analysis"), study_length(study)
        if "analysis" in study and not length:
            raise ConfigError(f"{where}: a study's own analysis windows need a run length of its own "
                              f"({key('studies', name)}.periods and transient_periods), so that its points "
                              "are simulations apart from the other studies' points")
        if not length:
            continue
        windows = study.get("analysis", config["analysis"])
        source = where if "analysis" in study else f"analysis (for {key('studies', name)})"
        if length in chosen and _windows(chosen[length][1]) != _windows(windows):
            raise ConfigError(f"{source} = {_windows(windows)}, but {chosen[length][0]} = "
                              f"{_windows(chosen[length][1])}: both read the same runs ({length[0]} periods, "
                              f"{length[1]} transient, simulated and summarised once); give them the same windows")
        chosen.setdefault(length, (source, windows))
    lengths = {point.length: scene["integration"] for point, scene in scenes.items()}
    for length, integration in lengths.items():
        where, windows = chosen[length]
        check_analysis_windows(windows, integration["periods"], integration["transient_periods"], where,
                               _length_owner(config, length) if length else "scene.integration")
    return {length: _windows(chosen[length][1]) for length in lengths}


def _windows(analysis: Mapping[str, Sequence[float]]) -> dict[str, list]:
    return {name: list(analysis[name]) for name in ("window", "energy_window")}


def _length_owner(config: Mapping, length: tuple[int, ...]) -> str:
    """The first study that sets a run length, for messages: ``studies.<name>``."""
    return next(key("studies", name) for name, study in config["studies"].items() if study_length(study) == length)


def study_points(studies: Mapping[str, Mapping], limit: int) -> dict[str, list[Point]]:
    return {name: grid_points(study["grid"], key("studies", name, "grid"), limit, study_length(study))
            for name, study in studies.items()}


def merge_observables(requests: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """What a point records: the union of what its studies ask for.

    Flags are or-ed, trajectory windows joined, and the finest sampling
    interval wins, so every study finds at least what it asked for.
    """
    merged: dict[str, Any] = {}
    for request in requests:
        for name, value in request.items():
            if name in ("energy", "impacts", "episodes"):
                merged[name] = merged.get(name, False) or value
            elif name == "trajectory_windows":
                windows = merged.setdefault(name, [])
                windows.extend(w for w in value if w not in windows)
            elif name == "trajectory_interval_s":
                merged[name] = min(merged.get(name, math.inf), value)
    return merged


def point_scene(base: Mapping[str, Mapping], point: Point, requests: Sequence[Mapping]) -> dict:
    """The scene of a point as a plain dict, validated by granpipe.scene."""
    return make_point_scene(base, point, requests).to_dict()


def make_point_scene(base: Mapping[str, Mapping], point: Point, requests: Sequence[Mapping]) -> Scene:
    """The scene of a point (:func:`point_scene`, as a Scene)."""
    data = {section: dict(base.get(section) or {}) for section in base}
    data.setdefault("grains", {})["N"] = point.N
    data["tube"] = {"phi": point.phi}
    data.setdefault("drive", {}).update(Gamma=point.Gamma, frequency_Hz=point.f)
    data.setdefault("observables", {}).update(merge_observables(requests))
    if point.length:
        data.setdefault("integration", {}).update(zip(("periods", "transient_periods"), point.length))
    return Scene.from_dict(data)


def point_scenes(config: Mapping, points_of: Mapping[str, Sequence[Point]]) -> dict[Point, Scene]:
    """Every point's scene; a point no scene can be made of is refused, naming
    its studies and the scene key."""
    requests: dict[Point, list] = {}
    studies: dict[Point, list[str]] = {}
    for name, points in points_of.items():
        observables = config["studies"][name].get("observables", {})
        for point in points:
            requests.setdefault(point, []).append(observables)
            studies.setdefault(point, []).append(name)
    scenes = {}
    for point, asked in requests.items():
        try:
            scenes[point] = make_point_scene(config["scene"], point, asked)
        except SceneError as err:
            raise ConfigError(f"scene.{err} (at {point_label(point)} of studies "
                              f"{', '.join(studies[point])})") from None
    return scenes


def point_label(point: Point) -> str:
    label = ", ".join(f"{name} = {getattr(point, name):g}" for name in AXES)
    return label + (f", {point.length[0]} periods" if point.length else "")


def scan_id(point: Point) -> str:
    """f50_N5_phi0.5; a study's own run length adds _p<periods>t<transient periods>."""
    length = f"_p{point.length[0]}t{point.length[1]}" if point.length else ""
    return f"f{point.f:g}_N{point.N}_phi{point.phi:g}{length}"


def bin_id(point: Point, bin_width: float) -> str:
    # 1e-9: a Gamma on a bin edge (0.3 / 0.1 = 2.999...) joins the bin it starts
    return f"b{math.floor(point.Gamma / bin_width + 1e-9):03d}"


def run_name(point: Point, replica: int) -> str:
    """A run's name inside its batch file."""
    return f"G{point.Gamma:g}_r{replica}"


def batch_file(stage: str, scan: str, bin: str) -> str:
    return f"results/{stage}/{scan}/{bin}.nc"


def occupation_file(study: str) -> str:
    """A study's runs read as levels (the aggregate_occupation rule)."""
    return f"results/sweeps/{study}.nc"


def checkpoint_folder(output: str) -> str:
    """Where the job making ``output`` (a results/ file) keeps its finished runs."""
    return "results/checkpoints/" + output.removeprefix("results/").removesuffix(".nc")


def other_roles() -> dict[str, str]:
    """Study -> what the workflow already makes of it: such a study is not read for occupation."""
    roles = {name: f"is aggregated as a sweep (results/sweeps/{name}.nc)" for name in SWEEP_STUDIES}
    roles.update({name: f"has its states tabulated (results/sweeps/{name}_states.nc)" for name in STATES_STUDIES})
    roles.update({name: "is read run by run by its figure" for name, figure in FIGURES.items() if figure.run_stages})
    return roles


def occupation_readers(studies: Sequence[str]) -> dict[str, list[str]]:
    """Study -> the figures whose plot or caption reads its occupation dataset."""
    readers: dict[str, list[str]] = {}
    for figure, table in FIGURES.items():
        files = {*table.datasets.values(), *table.caption}
        for study in studies:
            if occupation_file(study) in files or study in table.occupation.values():
                readers.setdefault(study, []).append(figure)
    return readers


def check_occupation_studies(config: Mapping) -> tuple[str, ...]:
    """The studies read for occupation (``occupation: true``), each into
    results/sweeps/<study>.nc; refused unless each has a run length of its own
    that holds a block after the skipped start-up and no other role, and unless
    every study that a figure reads as levels is one (the occupation study among them)."""
    studies = config["studies"]
    names = tuple(name for name, study in studies.items() if study.get("occupation", False))
    roles = other_roles()
    for study, figures in occupation_readers([s for s in studies if s not in roles]).items():
        if study not in names:
            raise ConfigError(f"studies.{study}.occupation: must be true: {', '.join(figures)} "
                              f"{'read' if len(figures) > 1 else 'reads'} its runs as levels "
                              f"({occupation_file(study)})")
    settings = config["occupation"]
    needed = settings["skip_periods"] + settings["block_periods"]
    for name in names:
        where = key("studies", name)
        if name in roles:
            raise ConfigError(f"{where}.occupation: {name} {roles[name]}; read long runs for occupation in a "
                              "study of their own")
        if "periods" not in studies[name]:
            raise ConfigError(f"{where}.occupation: a study read for occupation needs a run length of its own "
                              f"({where}.periods and transient_periods), so that its long runs are simulations "
                              "apart from the other studies' points")
        if studies[name]["periods"] < needed:
            raise ConfigError(f"{where}.periods = {studies[name]['periods']}: needs at least "
                              f"occupation.skip_periods + occupation.block_periods = {needed}, "
                              "so that a run holds one block to read")
    return names


def step_scene(scene: Scene, continuation: Mapping[str, object]) -> Scene:
    """A continuation step's scene: the point's ``scene``, run for ``periods_per_step``
    with impacts recorded from the step's analysis window on, no trajectory
    (granpipe.batch.continuation_sweep runs it; granpipe.workflow.memory sizes it)."""
    return scene.replace(
        integration={"periods": int(continuation["periods_per_step"]),
                     "transient_periods": int(continuation["window"][0]), "duration_s": None},
        observables={"trajectory_windows": []},
        initial={"positions_m": None, "velocities_m_s": None})


@dataclass(frozen=True)
class Sweep:
    """One continuation sweep: a study's scan, in one direction."""

    study: str
    scan: str
    direction: str
    points: tuple[Point, ...]        # in sweep order

    def file(self, stage: str) -> str:
        """The sweep's runs or summaries (``stage``), one dataset along ``run``."""
        return f"results/continuation/{self.study}/{self.scan}/{self.direction}/{stage}.nc"


@dataclass(frozen=True)
class Plan:
    """Everything the rules need to know about the points of a config."""

    study_points: dict[str, list[Point]]
    scenes: dict[Point, dict]
    bin_width: float
    replicas: dict[Point, int]       # point -> the most replicas any of its studies asks for
    study_replica_counts: dict[str, int]
    continuations: dict[str, dict]   # study -> its continuation settings
    occupation_studies: tuple[str, ...]   # the studies read as levels, each into results/sweeps/<study>.nc
    analysis: dict[tuple[int, ...], dict[str, list]]   # run length -> its summaries' windows (length_analysis)

    @classmethod
    def from_config(cls, config: Mapping) -> "Plan":
        """All parse-time checks (after the schema's): ranges, grids, limits,
        every point's scene, the analysis windows and every run's memory
        against its job's; ConfigError otherwise."""
        points_of = study_points(config["studies"], points_per_study_limit(config))
        scene_objects = point_scenes(config, points_of)
        scenes = {point: scene.to_dict() for point, scene in scene_objects.items()}
        occupation_studies = check_occupation_studies(config)
        analysis = length_analysis(config, scenes)
        counts = {name: study.get("replicas", 1) for name, study in config["studies"].items()}
        replicas: dict[Point, int] = {}
        for name, points in points_of.items():
            for point in points:
                replicas[point] = max(replicas.get(point, 1), counts[name])
        continuations = {name: study["continuation"] for name, study in config["studies"].items()
                         if "continuation" in study}
        for name, settings in continuations.items():
            if name not in STATES_STUDIES:
                raise ConfigError(f"studies.{name}.continuation: only the studies whose states are "
                                  f"tabulated have sweeps ({', '.join(STATES_STUDIES)})")
            check_step_windows(settings, key("studies", name, "continuation"))
        from granpipe.workflow.limits import check_counts
        from granpipe.workflow.memory import check_memory

        check_counts(config, points_of)
        check_memory(config, points_of, scene_objects)
        return cls(points_of, scenes, config["batching"]["Gamma_bin_width"], replicas, counts, continuations,
                   occupation_studies, analysis)

    @cached_property
    def unsummarised_scans(self) -> frozenset[str]:
        """Scans whose points only the studies read as levels (``occupation_studies``) hold:
        granpipe.analysis.occupation reads their runs alone, as blocks, never their
        summaries, so their batches are simulated without them (rule simulate_runs)."""
        summarised = {scan_id(p) for study, points in self.study_points.items()
                      if study not in self.occupation_studies for p in points}
        return frozenset(scan_id(p) for p in self.scenes) - summarised

    @cached_property
    def scan_lengths(self) -> dict[str, tuple[int, ...]]:
        """Scan -> the run length of its points (:attr:`Point.length`)."""
        return {scan_id(p): p.length for p in self.scenes}

    def scan_analysis(self, scan: str) -> dict[str, list]:
        """The analysis windows of a scan's summaries (:func:`length_analysis`)."""
        return self.analysis[self.scan_lengths[scan]]

    def batch_stages(self, scan: str) -> tuple[str, ...]:
        """The stages a batch of ``scan`` has files for: runs, and summaries unless unsummarised."""
        return ("runs",) if scan in self.unsummarised_scans else STAGES

    def batch_of(self, point: Point) -> tuple[str, str]:
        return scan_id(point), bin_id(point, self.bin_width)

    @cached_property
    def batches(self) -> dict[tuple[str, str], list[Point]]:
        """(scan, bin) -> its points, sorted."""
        out: dict[tuple[str, str], list[Point]] = {}
        for point in sorted(self.scenes):
            out.setdefault(self.batch_of(point), []).append(point)
        return out

    def batch_runs(self, scan: str, bin: str) -> dict[str, dict]:
        """{run name in the batch: {"scene", "replica"}}; a changed run reruns the batch."""
        return {run_name(p, r): {"scene": self.scenes[p], "replica": r}
                for p in self.batches[(scan, bin)] for r in range(self.replicas[p])}

    def run_file(self, stage: str, point: Point, replica: int = 0) -> str:
        """The run (or summary) of a point's replica: ``batch file::name``."""
        return batch_file(stage, *self.batch_of(point)) + REFERENCE_SEPARATOR + run_name(point, replica)

    def study_batches(self, stage: str, study: str) -> list[str]:
        """The batch files of a stage (runs, summaries) that hold a study's points."""
        return self.batch_files(stage, self.study_points[study])

    def batch_files(self, stage: str, points) -> list[str]:
        return [batch_file(stage, scan, bin) for scan, bin in sorted({self.batch_of(p) for p in points})]

    def study_files(self, stage: str, study: str) -> list[str]:
        """The paper's protocol (replica 0) of each of a study's points."""
        return [self.run_file(stage, p) for p in self.study_points[study]]

    def study_replica_files(self, stage: str, study: str) -> list[str]:
        """Every replica of a study's points: as many as the study asks for."""
        return [self.run_file(stage, p, r) for p in self.study_points[study]
                for r in range(self.study_replicas(study))]

    def figure_inputs(self, figure: str) -> dict[str, str | list[str]]:
        """A figure job's named inputs (granpipe.workflow.figures): its datasets, those of
        the occupation studies it reads where the config has them, and the batch files of
        each stage of its study that it reads run by run."""
        table = FIGURES[figure]
        return {**table.datasets, **self.figure_occupation(figure),
                **{stage: self.study_batches(stage, figure) for stage in table.run_stages}}

    def figure_occupation(self, figure: str) -> dict[str, str]:
        """Input name -> results/sweeps/<study>.nc of each occupation study that a figure
        reads and the config has; none for most."""
        return {name: occupation_file(study) for name, study in FIGURES[figure].occupation.items()
                if study in self.occupation_studies}

    def figure_runs(self, figure: str, stage: str) -> list[str]:
        """The runs of a stage (``file::name``) that a figure reads one by one; none for most."""
        return self.study_files(stage, figure) if stage in FIGURES[figure].run_stages else []

    def caption_inputs(self, figure: str) -> list[str]:
        """The files a caption job reads: its datasets, or the batch files holding its runs,
        and the occupation datasets of its figure (:meth:`figure_occupation`)."""
        return [path for entry in FIGURES[figure].caption
                for path in (self.study_batches(entry, figure) if entry in STAGES else [entry])
                ] + list(self.figure_occupation(figure).values())

    def caption_datasets(self, figure: str) -> list[str]:
        """What a caption's numbers take (granpipe.report), in order: datasets, runs as
        ``file::name``, then the occupation datasets of its figure."""
        return [path for entry in FIGURES[figure].caption
                for path in (self.study_files(entry, figure) if entry in STAGES else [entry])
                ] + list(self.figure_occupation(figure).values())

    def study_replicas(self, study: str) -> int:
        return self.study_replica_counts[study]

    @cached_property
    def sweeps(self) -> dict[tuple[str, str, str], Sweep]:
        """(study, scan, direction) -> the sweep, for every study with a continuation."""
        out = {}
        for study, settings in self.continuations.items():
            scans: dict[str, list[Point]] = {}
            for point in self.study_points[study]:
                scans.setdefault(scan_id(point), []).append(point)
            for scan, points in scans.items():
                for direction in settings["directions"]:
                    ordered = sorted(points, reverse=direction == "down")
                    out[(study, scan, direction)] = Sweep(study, scan, direction, tuple(ordered))
        return out

    def study_sweeps(self, study: str) -> list[Sweep]:
        return [sweep for (name, _, _), sweep in sorted(self.sweeps.items()) if name == study]

    def sweep_steps(self, study: str, scan: str, direction: str) -> list[dict]:
        """The steps of a sweep, in order: Gamma, the point's scene, the replica files
        of the previous point of the sweep that the step is seeded from."""
        sweep = self.sweeps[(study, scan, direction)]
        replicas = self.study_replicas(study)
        steps = []
        for i, point in enumerate(sweep.points):
            previous = sweep.points[i - 1] if i else None
            seeds = [] if previous is None or not self.continuations[study]["seeds"] else [
                {"run": self.run_file("runs", previous, r), "summary": self.run_file("summaries", previous, r)}
                for r in range(replicas)]
            steps.append({"Gamma": point.Gamma, "scene": self.scenes[point], "seeds": seeds})
        return steps

    def targets(self) -> list[str]:
        """Every figure, every study's occupation dataset, and every run and summary:
        they are results too, so a missing or damaged one is rebuilt."""
        figures = [f"results/figures/{figure}.{ext}" for figure in FIGURES for ext in ("pdf", "png")]
        occupation = [occupation_file(study) for study in self.occupation_studies]
        batches = [batch_file(stage, scan, bin) for stage in STAGES for scan, bin in sorted(self.batches)
                   if stage in self.batch_stages(scan)]
        sweeps = [sweep.file(stage) for _, sweep in sorted(self.sweeps.items()) for stage in STAGES]
        return figures + occupation + batches + sweeps
