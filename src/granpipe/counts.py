"""Limits on the counts a user types, checked before any work, and cheap to import.

The workflow checks them at parse time, which imports nothing heavy (no numpy,
numba or xarray: tests/test_workflow_module.py), and so do the functions that
run them (granpipe.accuracy, granpipe.animation) before they start: counts are
multiplied, never listed. Each refusal is a SceneError naming the key
(``steady_state.bootstrap = ...``), to which the workflow adds its section.
"""

from __future__ import annotations

from typing import Mapping

from granpipe.collide import collision_scene
from granpipe.scene import Scene, SceneError, integer
from granpipe.workflow.config import RUNS_PER_STUDY_LIMIT

BOOTSTRAP_MAX = 100_000
"""The most bootstrap resamples: each one evaluates every setting's errors
again in Python; a 95 % interval needs thousands (the study takes 500)."""


MAX_FRAMES = 1_000_000
"""The most frames of a clip: each is drawn and encoded on its own (milliseconds
apiece), so a million is hours of work and most likely a speed typed wrong."""


def frame_count(first: float, last: float, speed: float, fps: float) -> int:
    """Frames of a clip of periods [first, last] at ``speed`` periods per second of video."""
    return round((last - first) / speed * fps)


def _scene_of(where: str, value: object, make) -> Scene:
    """make(), or a SceneError naming ``where`` (a ladder's key) and its value."""
    try:
        return make()
    except SceneError as err:
        raise SceneError(f"{where} = {value!r}: its scene is refused: {err}") from None


def steady_state_scenes(steady_state: Mapping[str, object]) -> dict[str, Scene]:
    """{the ladder key that makes it: scene} of every steady-state run (replica 0's
    start; the other replicas differ only in where they start)."""
    ss = steady_state
    base = _scene_of("steady_state", {k: ss[k] for k in ("Gamma", "N", "phi", "frequency_Hz")},
                     lambda: Scene.from_dict({"grains": {"N": ss["N"]}, "tube": {"phi": ss["phi"]},
                                              "drive": {"Gamma": ss["Gamma"], "frequency_Hz": ss["frequency_Hz"]},
                                              "observables": {"episodes": False}}))
    event = {"periods": ss["periods"], "transient_periods": ss["transient_periods"]}
    verlet = {"periods": ss["verlet_periods"], "transient_periods": ss["verlet_transient_periods"]}
    runs = {"steady_state.periods": ({"integrator": "event"}, event, ss["periods"]),
            "steady_state.verlet_periods": ({"integrator": "verlet"}, verlet, ss["verlet_periods"]),
            "steady_state.reference_contact_steps": (
                {"integrator": "event", "contact_steps": ss["reference_contact_steps"]}, event,
                ss["reference_contact_steps"])}
    for i, k in enumerate(ss["contact_steps"]):
        runs[f"steady_state.contact_steps[{i}]"] = ({"integrator": "event", "contact_steps": k}, event, k)
    for i, dt in enumerate(ss["dt_s"]):
        runs[f"steady_state.dt_s[{i}]"] = ({"integrator": "verlet", "dt_s": dt}, verlet, dt)
    return {where: _scene_of(where, value, lambda: base.replace(integration={**integ, **periods}))
            for where, (integ, periods, value) in runs.items()}


def check_collision_ladder(collisions: Mapping[str, object]) -> None:
    """Refuse (SceneError naming the key: ``collisions.dt_s[1] = ...``) a setting
    whose collision scene granpipe.scene refuses."""
    for i, dt in enumerate(collisions["dt_s"]):
        _scene_of(f"collisions.dt_s[{i}]", dt,
                  lambda: collision_scene("wall", 1.0, integration={"integrator": "verlet", "dt_s": dt}))
    for i, k in enumerate(collisions["contact_steps"]):
        _scene_of(f"collisions.contact_steps[{i}]", k,
                  lambda: collision_scene("wall", 1.0, integration={"integrator": "event", "contact_steps": k}))


def steady_state_runs(steady_state: Mapping[str, object], runs_limit: int = RUNS_PER_STUDY_LIMIT) -> int:
    """Runs of the steady-state ladder, counted; more than ``runs_limit`` runs or
    more than BOOTSTRAP_MAX resamples are refused (SceneError naming the key)."""
    ss = steady_state
    replicas = integer(1, runs_limit).check("steady_state.replicas", ss["replicas"])
    verlet_replicas = integer(1, runs_limit).check("steady_state.verlet_replicas", ss["verlet_replicas"])
    integer(1, BOOTSTRAP_MAX).check("steady_state.bootstrap", ss["bootstrap"])
    runs = replicas * (len(ss["contact_steps"]) + 1) + verlet_replicas * len(ss["dt_s"])
    if runs > runs_limit:
        raise SceneError(
            f"steady_state.replicas = {replicas}: with verlet_replicas = {verlet_replicas}, "
            f"{len(ss['contact_steps'])} contact_steps and the reference and {len(ss['dt_s'])} dt_s, the "
            f"ladder makes {runs} runs, more than limits.runs_per_study = {runs_limit}")
    return runs


def check_ladders(collisions: Mapping[str, object], steady_state: Mapping[str, object],
                  runs_limit: int = RUNS_PER_STUDY_LIMIT) -> dict[str, Scene]:
    """Both ladders checked before any run: every setting's scene, the counts, and
    at most ``runs_limit`` runs in all (counted, not listed). Returns the
    steady-state scenes (:func:`steady_state_scenes`)."""
    check_collision_ladder(collisions)
    scenes = steady_state_scenes(steady_state)
    runs = (len(collisions["dt_s"]) + len(collisions["contact_steps"])) * len(collisions["cases"]) \
        + steady_state_runs(steady_state, runs_limit)
    if runs > runs_limit:
        raise SceneError(
            f"steady_state.replicas = {steady_state['replicas']}: with verlet_replicas = "
            f"{steady_state['verlet_replicas']} and the collisions, the ladders make {runs} runs, "
            f"more than limits.runs_per_study = {runs_limit}")
    return scenes
