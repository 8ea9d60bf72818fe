"""Bad input gets a clear error (issues 6 and 14): one table of invalid inputs,
each tried through every interface that can express it:

- the Python API (``Scene.from_dict``);
- the CLI's flags (``granpipe.cli.main``, in process);
- a scene file (``granpipe simulate --scene``);
- the workflow config (a dry run in a copy of the workflow: the config
  reaches ``Scene.from_dict`` at parse time). Every cell runs through
  Snakemake's API, all in one process (tests/snakemake_dry_runs.py: ~0.3 s a
  cell against ~3 s for `snakemake -n`); the slow test runs every cell again
  through the real `snakemake -n`.

Every error must name the parameter and its allowed range. A second table
holds inputs that must be accepted, in their canonical form (an integral
float is that integer, -0.0 is 0.0), through the same interfaces. Then
CLI-only inputs (scene files that are not scenes, output paths that cannot
be written, memory limits, the collision command), and fuzzing: random
mappings into the API, random flag values and random YAML into the CLI,
none of which may produce anything but a scene or a clear error.

Each row of TABLE: the scene (sections of granpipe.scene) that is wrong
(None where only the CLI can say it), the CLI flags that say the same (None
where no flag exists: the CLI then gets the scene as a --scene file only),
where the value sits in a workflow config (None where the workflow has no
such input), the parameter the error must name and a fragment of the allowed
range it must state; ``workflow_expect`` replaces the last two where the
workflow's schema refuses the value before the scene sees it.
"""

from __future__ import annotations

import contextlib
import copy
import io
import json
import math
import shutil
import subprocess
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from granpipe import cli
from granpipe.scene import SECTIONS, Scene, SceneError

ROOT = Path(__file__).resolve().parents[1]
GRID = ("studies", "fig5_energy", "grid")
# A memory limit of one byte: a scene that passes validation is refused by the
# memory check, before any simulation, so a validation gap costs no run.
NO_RUN = ("--memory-limit-mb", "1e-6")


@dataclass(frozen=True)
class Bad:
    scene: dict | None
    flags: tuple[str, ...] | None
    param: str
    allowed: str
    workflow: tuple | None = None          # (path of keys in the config, value)
    workflow_expect: tuple[str, str] | None = None


TABLE: dict[str, Bad] = {
    # --- out of range (issue 6) ---------------------------------------------------
    "N=0": Bad({"grains": {"N": 0}}, ("--n", "0"), "grains.N", "integer in [1, 100000]",
               (GRID + ("N",), [0])),
    "N<0": Bad({"grains": {"N": -3}}, ("--n", "-3"), "grains.N", "integer in [1, 100000]",
               (GRID + ("N",), [-3])),
    "phi=0": Bad({"tube": {"phi": 0.0}}, ("--phi", "0"), "tube.phi", "[1e-06, 0.999]",
                 (GRID + ("phi",), [0.0])),
    "phi<0": Bad({"tube": {"phi": -0.2}}, ("--phi", "-0.2"), "tube.phi", "[1e-06, 0.999]",
                 (GRID + ("phi",), [-0.2])),
    "phi=1": Bad({"tube": {"phi": 1.0}}, ("--phi", "1"), "tube.phi", "[1e-06, 0.999]",
                 (GRID + ("phi",), [1.0])),
    "phi>1": Bad({"tube": {"phi": 1.5}}, ("--phi", "1.5"), "tube.phi", "[1e-06, 0.999]",
                 (GRID + ("phi",), [1.5])),
    "phi wrong type": Bad({"tube": {"phi": "half"}}, ("--phi", "half"), "tube.phi", "[1e-06, 0.999]",
                          (GRID + ("phi",), ["half"]), ("phi", "is not valid under any")),
    "Gamma<0": Bad({"drive": {"Gamma": -1.0}}, ("--gamma", "-1"), "drive.Gamma", "[0, 1e+06]",
                   (GRID + ("Gamma",), [-1.0])),
    "Gamma nan": Bad({"drive": {"Gamma": math.nan}}, ("--gamma", "nan"), "drive.Gamma", "[0, 1e+06]",
                     (GRID + ("Gamma",), [math.nan]), ("grid.Gamma", "not a finite number")),
    "f<0": Bad({"drive": {"frequency_Hz": -50.0}}, ("--f", "-50"), "drive.frequency_Hz", "[0.001, 1e+06]",
               (GRID + ("f",), [-50.0])),
    "f=0": Bad({"drive": {"frequency_Hz": 0.0}}, ("--f", "0"), "drive.frequency_Hz", "[0.001, 1e+06]",
               (GRID + ("f",), [0.0])),
    # the step guard is the fixed-step reference's; the event integrator ignores dt_s
    "dt too large": Bad({"integration": {"integrator": "verlet", "dt_s": 1.0e-5}},
                        ("--integrator", "verlet", "--dt", "1e-5"), "integration.dt_s", "must be <=",
                        (("scene", "integration"), {"integrator": "verlet", "dt_s": 1.0e-5})),
    "contact_steps too few": Bad({"integration": {"contact_steps": 4}}, ("--contact-steps", "4"),
                                 "integration.contact_steps", "integer in [8, 1000000]",
                                 (("scene", "integration", "contact_steps"), 4)),
    "dt<0": Bad({"integration": {"dt_s": -1.0e-8}}, ("--dt=-1e-8",), "integration.dt_s", "[1e-15, 1]",
                (("scene", "integration", "dt_s"), -1.0e-8)),
    "unknown integrator": Bad({"integration": {"integrator": "rk4"}}, ("--integrator", "rk4"),
                              "integration.integrator", "verlet, event",
                              (("scene", "integration", "integrator"), "rk4")),
    "eta_sep=0": Bad({"contact": {"eta_sep": 0.0}}, ("--eta-sep", "0"), "contact.eta_sep", "[0.001, 1]",
                     (("scene", "contact", "eta_sep"), 0.0)),
    "eta_sep>1": Bad({"contact": {"eta_sep": 1.2}}, ("--eta-sep", "1.2"), "contact.eta_sep", "[0.001, 1]",
                     (("scene", "contact", "eta_sep"), 1.2)),
    "periods=0": Bad({"integration": {"periods": 0}}, ("--periods", "0"), "integration.periods",
                     "integer in [1, 10000000]", (("scene", "integration", "periods"), 0)),
    "transient>=periods": Bad({"integration": {"periods": 3, "transient_periods": 3}},
                              ("--periods", "3", "--transient", "3"), "integration.transient_periods",
                              "< integration.periods", (("scene", "integration", "transient_periods"), 100_000)),
    "unknown key": Bad({"grains": {"colour": "red"}}, None, "grains.colour", "allowed:",
                       (("scene", "grains", "colour"), "red")),
    "unknown section": Bad({"gravity": {"on": True}}, None, "scene", "allowed:",
                           (("scene", "gravity"), {"on": True}), ("gravity", "Additional properties")),
    "wrong type (flag)": Bad({"effects": {"dissipation": "yes"}}, None, "effects.dissipation", "true or false",
                             (("scene", "effects", "dissipation"), "yes")),
    "window beyond run": Bad({"integration": {"periods": 10}, "observables": {"trajectory_windows": [[995, 1000]]}},
                             ("--periods", "10", "--trajectory", "995:1000"), "observables.trajectory_windows[0]",
                             "within the run", (("studies", "fig2_positions", "observables", "trajectory_windows"),
                                                [[995, 1000]])),
    "analysis window beyond run": Bad(None, None, "analysis.window", "integration.periods",
                                      (("analysis", "window"), [6, 50])),
    # --- integral parameters (issue 14): an integral float is accepted, see GOOD ----
    "N=2.5": Bad({"grains": {"N": 2.5}}, ("--n", "2.5"), "grains.N", "integer in [1, 100000]",
                 (GRID + ("N",), [2.5])),
    "N text": Bad({"grains": {"N": "5"}}, ("--n", "five"), "grains.N", "integer in [1, 100000]",
                  (GRID + ("N",), ["5"]), ("N", "is not valid under any")),
    "N true": Bad({"grains": {"N": True}}, ("--n", "true"), "grains.N", "integer in [1, 100000]",
                  (GRID + ("N",), [True]), ("N", "is not valid under any")),
    "periods=2.5": Bad({"integration": {"periods": 2.5}}, ("--periods", "2.5"), "integration.periods",
                       "integer in [1, 10000000]", (("scene", "integration", "periods"), 2.5)),
    "periods text": Bad({"integration": {"periods": "40"}}, ("--periods", "4O"), "integration.periods",
                        "integer in [1, 10000000]", (("scene", "integration", "periods"), "40")),
    "contact_steps=32.5": Bad({"integration": {"contact_steps": 32.5}}, ("--contact-steps", "32.5"),
                              "integration.contact_steps", "integer in [8, 1000000]",
                              (("scene", "integration", "contact_steps"), 32.5)),
    "episodes_per_period true": Bad({"observables": {"episodes_per_period": True}}, None,
                                    "observables.episodes_per_period", "integer in [1, 1000000]",
                                    (("scene", "observables", "episodes_per_period"), True)),
    # --- magnitudes that overflow or make a derived quantity absurd ------------------
    "N=1e8": Bad({"grains": {"N": 100_000_000}}, ("--n", "100000000"), "grains.N", "integer in [1, 100000]",
                 (GRID + ("N",), [100_000_000])),
    "periods=1e12": Bad({"integration": {"periods": 1.0e12}}, ("--periods", "1e12"), "integration.periods",
                        "integer in [1, 10000000]", (("scene", "integration", "periods"), 1.0e12)),
    "Gamma=1e300": Bad({"drive": {"Gamma": 1.0e300}}, ("--gamma", "1e300"), "drive.Gamma", "[0, 1e+06]",
                       (GRID + ("Gamma",), [1.0e300])),
    "Gamma=10^400": Bad({"drive": {"Gamma": 10**400}}, ("--gamma", "1" + "0" * 400), "drive.Gamma",
                        "[0, 1e+06]", (GRID + ("Gamma",), [10**400]), ("grid.Gamma", "not a finite number")),
    "Gamma=inf": Bad({"drive": {"Gamma": math.inf}}, ("--gamma", "inf"), "drive.Gamma", "[0, 1e+06]",
                     (GRID + ("Gamma",), [math.inf]), ("grid.Gamma", "not a finite number")),
    "Gamma=1e400 (text inf)": Bad(None, ("--gamma", "1e400"), "drive.Gamma", "[0, 1e+06]"),
    "amplitude from Gamma too large": Bad({"drive": {"Gamma": 1.0e6, "frequency_Hz": 1.0e-3}},
                                          ("--gamma", "1e6", "--f", "1e-3"), "drive.Gamma",
                                          "gives amplitude_m", (GRID, {"Gamma": [1.0e6], "phi": [0.5],
                                                                       "N": [5], "f": [1.0e-3]})),
    "Gamma from amplitude too large": Bad({"drive": {"amplitude_m": 10.0, "frequency_Hz": 1.0e6}}, None,
                                          "drive.amplitude_m", "gives Gamma"),
    "amplitude=1e300": Bad({"drive": {"amplitude_m": 1.0e300}}, None, "drive.amplitude_m", "[0, 100]"),
    "f=1e-300": Bad({"drive": {"frequency_Hz": 1.0e-300}}, ("--f", "1e-300"), "drive.frequency_Hz",
                    "[0.001, 1e+06]", (GRID + ("f",), [1.0e-300])),
    "f=1e300": Bad({"drive": {"frequency_Hz": 1.0e300}}, ("--f", "1e300"), "drive.frequency_Hz",
                   "[0.001, 1e+06]", (GRID + ("f",), [1.0e300])),
    "phi=1e-300": Bad({"tube": {"phi": 1.0e-300}}, ("--phi", "1e-300"), "tube.phi", "[1e-06, 0.999]",
                      (GRID + ("phi",), [1.0e-300])),
    "phi 1 - 1e-16": Bad({"tube": {"phi": 0.9999999999999999}}, ("--phi", "0.9999999999999999"), "tube.phi",
                         "[1e-06, 0.999]", (GRID + ("phi",), [0.9999999999999999])),
    "tube longer than allowed": Bad({"grains": {"N": 100_000}, "tube": {"phi": 1.0e-3}},
                                    ("--n", "100000", "--phi", "1e-3"), "tube.phi", "gives length_m",
                                    (GRID, {"Gamma": [20], "phi": [1.0e-3], "N": [100_000], "f": [50]})),
    "tube shorter than N d": Bad({"tube": {"length_m": 0.02}}, None, "tube.length_m", "gives phi"),
    "d=1e300": Bad({"grains": {"diameter_m": 1.0e300}}, None, "grains.diameter_m", "[1e-09, 10]",
                   (("scene", "grains", "diameter_m"), 1.0e300)),
    "d=1e-300": Bad({"grains": {"diameter_m": 1.0e-300}}, None, "grains.diameter_m", "[1e-09, 10]",
                    (("scene", "grains", "diameter_m"), 1.0e-300)),
    "density=1e300": Bad({"grains": {"density_kg_m3": 1.0e300}}, None, "grains.density_kg_m3", "[1, 100000]",
                         (("scene", "grains", "density_kg_m3"), 1.0e300)),
    "E=1e300": Bad({"grains": {"youngs_modulus_Pa": 1.0e300}}, None, "grains.youngs_modulus_Pa",
                   "[1000, 1e+13]", (("scene", "grains", "youngs_modulus_Pa"), 1.0e300)),
    "E=0": Bad({"grains": {"youngs_modulus_Pa": 0}}, None, "grains.youngs_modulus_Pa", "[1000, 1e+13]",
               (("scene", "grains", "youngs_modulus_Pa"), 0)),
    "nu=-1": Bad({"grains": {"poisson_ratio": -1.0}}, None, "grains.poisson_ratio", "(-1, 0.5)",
                 (("scene", "grains", "poisson_ratio"), -1.0)),
    "eta_sep=1e-300": Bad({"contact": {"eta_sep": 1.0e-300}}, ("--eta-sep", "1e-300"), "contact.eta_sep",
                          "[0.001, 1]", (("scene", "contact", "eta_sep"), 1.0e-300)),
    "dt=1e-300": Bad({"integration": {"dt_s": 1.0e-300}}, ("--dt", "1e-300"), "integration.dt_s", "[1e-15, 1]",
                     (("scene", "integration", "dt_s"), 1.0e-300)),
    "gravity=1e300": Bad({"effects": {"gravity_m_s2": 1.0e300}}, None, "effects.gravity_m_s2",
                         "[-10000, 10000]", (("scene", "effects", "gravity_m_s2"), 1.0e300)),
    "initial speed 1e300": Bad({"grains": {"N": 1}, "initial": {"velocities_m_s": [1.0e300]}}, None,
                               "initial.velocities_m_s[0]", "[-1000, 1000]"),
    "interval=1e-300": Bad({"observables": {"trajectory_interval_s": 1.0e-300}}, None,
                           "observables.trajectory_interval_s", "[1e-12, 1e+06]",
                           (("studies", "fig2_positions", "observables", "trajectory_interval_s"), 1.0e-300)),
    "window end 1e300": Bad({"observables": {"trajectory_windows": [[0, 1.0e300]]}},
                            ("--trajectory", "0:1e300"), "observables.trajectory_windows[0]", "[0, 1e+07]",
                            (("studies", "fig2_positions", "observables", "trajectory_windows"), [[0, 1.0e300]])),
    "episodes_per_period=1e12": Bad({"observables": {"episodes_per_period": 10**12}}, None,
                                    "observables.episodes_per_period", "integer in [1, 1000000]",
                                    (("scene", "observables", "episodes_per_period"), 10**12)),
    "duration inf": Bad({"integration": {"duration_s": math.inf}}, None, "integration.duration_s",
                        "(0, 1e+10]", (("scene", "integration", "duration_s"), math.inf)),
    # --- empty strings, lists where scalars belong, unicode, sections that are not mappings
    "N empty": Bad({"grains": {"N": ""}}, ("--n", ""), "grains.N", "integer in [1, 100000]"),
    "integrator empty": Bad({"integration": {"integrator": ""}}, ("--integrator", ""), "integration.integrator",
                            "verlet, event", (("scene", "integration", "integrator"), "")),
    "eta_sep a list": Bad({"contact": {"eta_sep": [0.9]}}, None, "contact.eta_sep", "[0.001, 1]",
                          (("scene", "contact", "eta_sep"), [0.9])),
    "periods a mapping": Bad({"integration": {"periods": {"n": 5}}}, None, "integration.periods",
                             "integer in [1, 10000000]", (("scene", "integration", "periods"), {"n": 5})),
    "windows a scalar": Bad({"observables": {"trajectory_windows": 5}}, None, "observables.trajectory_windows",
                            "list of [first, last)",
                            (("studies", "fig2_positions", "observables", "trajectory_windows"), 5),
                            ("trajectory_windows", "is not of type 'array'")),
    "positions a string": Bad({"initial": {"positions_m": "left"}}, None, "initial.positions_m",
                              "list of numbers", (("scene", "initial", "positions_m"), "left")),
    "N unicode digit": Bad({"grains": {"N": "５"}}, ("--n", "５"), "grains.N", "integer in [1, 100000]"),
    "N unicode digits": Bad(None, ("--n", "١٢"), "grains.N", "integer in [1, 100000]"),
    "N with underscore": Bad(None, ("--n", "1_000"), "grains.N", "integer in [1, 100000]"),
    "unicode key": Bad({"grains": {"Ñ": 5}}, None, "grains.Ñ", "allowed:", (("scene", "grains", "Ñ"), 5)),
    "unicode integrator": Bad({"integration": {"integrator": "événement"}}, ("--integrator", "événement"),
                              "integration.integrator", "verlet, event",
                              (("scene", "integration", "integrator"), "événement")),
    "section a number": Bad({"grains": 5}, None, "grains", "must be a mapping",
                            (("scene", "contact"), 5), ("contact", "is not of type 'object'")),
    "section zero": Bad({"grains": 0}, None, "grains", "must be a mapping"),
    "section empty string": Bad({"contact": ""}, None, "contact", "must be a mapping"),
    "section a list": Bad({"effects": [True]}, None, "effects", "must be a mapping"),
    "section false": Bad({"integration": False}, None, "integration", "must be a mapping"),
    "non-string key": Bad({"grains": {1: 2, "N": 3}}, None, "grains.1", "allowed:"),
    "either-or both null": Bad({"tube": {"phi": None}}, None, "tube", "exactly one of phi and length_m"),
    # --- counts, bounded at parse time by granpipe.resources and the config's limits (issue 21) ---
    "replicas beyond the runs limit": Bad(None, None, "studies.coexistence.replicas", "replicas in [1, 55554]",
                                          (("studies", "coexistence", "replicas"), 100_000)),
    "runs limit below one replica": Bad(None, None, "studies.coexistence.replicas", "not even one replica fits",
                                        (("limits",), {"runs_per_study": 10})),
    "periods_per_step=1e12": Bad(None, None, "studies.coexistence.continuation.periods_per_step",
                                 "integer in [2, 10000000]",
                                 (("studies", "coexistence", "continuation", "periods_per_step"), 10**12)),
    "ladder bootstrap=1e9": Bad(None, None, "accuracy.steady_state.bootstrap", "integer in [1, 100000]",
                                (("accuracy", "steady_state", "bootstrap"), 10**9)),
    "ladder replicas=1e9": Bad(None, None, "accuracy.steady_state.replicas", "integer in [1, 1000000]",
                               (("accuracy", "steady_state", "replicas"), 10**9)),
    "ladder replicas beyond the runs limit": Bad(None, None, "accuracy.steady_state.replicas",
                                                 "more than limits.runs_per_study = 1000000",
                                                 (("accuracy", "steady_state", "replicas"), 500_000)),
    "ladder periods=1e12": Bad(None, None, "accuracy.steady_state.periods", "integer in [1, 10000000]",
                               (("accuracy", "steady_state", "periods"), 10**12)),
    "ladder verlet periods=1e8": Bad(None, None, "accuracy.steady_state.verlet_periods",
                                     "integer in [1, 10000000]",
                                     (("accuracy", "steady_state", "verlet_periods"), 10**8)),
    "ladder dt=1e-300": Bad(None, None, "accuracy.collisions.dt_s[0]", "[1e-15, 1]",
                            (("accuracy", "collisions", "dt_s"), [1.0e-300])),
    "ladder dt beyond the step guard": Bad(None, None, "accuracy.steady_state.dt_s[0]", "to resolve the shortest",
                                           (("accuracy", "steady_state", "dt_s"), [1.0e-5])),
    "ladder contact_steps=4": Bad(None, None, "accuracy.collisions.contact_steps[0]", "integer in [8, 1000000]",
                                  (("accuracy", "collisions", "contact_steps"), [4])),
    "ladder reference=1e7": Bad(None, None, "accuracy.steady_state.reference_contact_steps",
                                "integer in [8, 1000000]",
                                (("accuracy", "steady_state", "reference_contact_steps"), 10**7)),
    "switch samples beyond capacity": Bad(None, None, "animations.switch.trajectory_interval_s",
                                          "observables.trajectory_capacity = 2000000",
                                          (("animations", "switch", "trajectory_interval_s"), 1.0e-9)),
    "trajectory samples beyond capacity": Bad(None, None, "observables.trajectory_interval_s",
                                              "observables.trajectory_capacity = 2000000",
                                              (("studies", "fig2_positions", "observables",
                                                "trajectory_interval_s"), 1.0e-8)),
    # --- every run's memory estimate against its job's mem_mb, at parse time (issue 21)
    "a study's runs beyond the job's memory": Bad(None, None, "", "", (("studies", "occupation", "periods"), 10**7),
                                                  ("studies.occupation: a run (",
                                                   "more than 0.5 of resources.simulate.mem_mb = 1000")),
    "a sweep's runs beyond the job's memory": Bad(
        None, None, "", "", (("studies", "coexistence", "continuation", "periods_per_step"), 3_000_000),
        ("studies.coexistence.continuation: a sweep's run (",
         "more than 0.5 of resources.continuation.mem_mb = 1000")),
    # --- a study read for occupation needs long runs of its own (issue 22) ------------
    "a study read for occupation without a run length": Bad(None, None, "", "", (("studies", "fig7_occupation"), {
        "grid": {"Gamma": [16], "phi": [0.5], "N": [2], "f": [50]}, "occupation": True}),
        ("studies.fig7_occupation.occupation", "needs a run length of its own")),
    # --- a study's own analysis windows (the coexistence study read at period 2000) -----
    "a study's own windows without a run length": Bad(None, None, "", "", (("studies", "fig5_energy", "analysis"), {
        "window": [20, 40], "energy_window": [30, 40]}), ("studies.fig5_energy.analysis", "need a run length of its own")),
    "a study's own window beyond its runs": Bad(None, None, "", "", (("studies", "coexistence", "analysis", "window"),
                                                                     [40, 61]),
                                               ("studies.coexistence.analysis.window = [40, 61]",
                                                "<= start < end <= studies.coexistence.periods = 60")),
    "clip frames beyond the limit": Bad(None, None, "", "", (("animations",), {
        "states": {"study": "fig2_positions", "periods": [38, 40]},
        "switch": {"study": "coexistence", "periods_before": 20, "periods_after": 20,
                   "trajectory_interval_s": 2.0e-4},
        "speed": 1.0e-3, "fps": 50, "size": [320, 180]}),
        ("animations.switch.periods_before + periods_after", "more than 1000000")),
}
TABLE_IDS = list(TABLE)


def _expect(message: str, bad: Bad, workflow: bool = False) -> None:
    param, allowed = (bad.workflow_expect if workflow and bad.workflow_expect else (bad.param, bad.allowed))
    name = param if workflow and bad.workflow_expect else f"{param} = "
    assert name in message, f"error does not name {param}: {message[-2000:]}"
    assert allowed in message, f"error does not state the range {allowed!r}: {message[-2000:]}"


# --- inputs that must be accepted, in canonical form ------------------------------

@dataclass(frozen=True)
class Good:
    scene: dict
    flags: tuple[str, ...] | None
    path: str                          # section.key
    value: object                      # its canonical value (type included)
    workflow: tuple | None = None


GOOD: dict[str, Good] = {
    "N=5.0": Good({"grains": {"N": 5.0}}, ("--n", "5.0"), "grains.N", 5, (GRID + ("N",), [5.0])),
    "N=2e0": Good({"grains": {"N": 2e0}}, ("--n", "2e0"), "grains.N", 2),
    "N numpy": Good({"grains": {"N": np.int64(3)}}, None, "grains.N", 3),
    "periods=3.0": Good({"integration": {"periods": 3.0}}, ("--periods", "3.0"), "integration.periods", 3,
                        (("scene", "integration", "periods"), 40.0)),
    "contact_steps=64.0": Good({"integration": {"contact_steps": 64.0}}, ("--contact-steps", "64.0"),
                               "integration.contact_steps", 64, (("scene", "integration", "contact_steps"), 64.0)),
    "Gamma=-0.0": Good({"drive": {"Gamma": -0.0}}, ("--gamma=-0.0",), "drive.Gamma", 0.0,
                       (GRID + ("Gamma",), [-0.0, 24])),
    "Gamma numpy float32": Good({"drive": {"Gamma": np.float32(20.5)}}, None, "drive.Gamma", 20.5),
    "Gamma integer": Good({"drive": {"Gamma": 20}}, ("--gamma", "20"), "drive.Gamma", 20.0),
}
GOOD_IDS = list(GOOD)


def _value(scene: Scene, path: str):
    section, key = path.split(".")
    return getattr(getattr(scene, section), key)


def _assert_canonical(value, good: Good) -> None:
    assert value == good.value and type(value) is type(good.value), (value, good.value)
    if isinstance(value, float):
        assert math.copysign(1.0, value) == 1.0 or good.value < 0


# --- Python API -----------------------------------------------------------------

@pytest.mark.parametrize("case", [c for c in TABLE_IDS if TABLE[c].scene is not None])
def test_api_rejects(case):
    bad = TABLE[case]
    with pytest.raises(SceneError) as err:
        Scene.from_dict(bad.scene)
    _expect(str(err.value), bad)


@pytest.mark.parametrize("case", [c for c in TABLE_IDS if TABLE[c].scene is not None])
def test_replace_rejects(case):
    """Scene.replace takes the same mappings and refuses them the same way."""
    bad = TABLE[case]
    if set(bad.scene) - set(SECTIONS):
        pytest.skip("an unknown section is refused by name before any key (test_replace_refuses_non_mappings)")
    with pytest.raises(SceneError) as err:
        Scene().replace(**bad.scene)
    _expect(str(err.value), bad)


@pytest.mark.parametrize("case", GOOD_IDS)
def test_api_accepts_canonical(case):
    good = GOOD[case]
    scene = Scene.from_dict(good.scene)
    _assert_canonical(_value(scene, good.path), good)
    assert Scene.from_dict(scene.to_dict()) == scene
    assert Scene().replace(**good.scene) == scene
    scene.to_json()   # numpy scalars became Python numbers


def test_constructor_refuses_mappings_for_sections():
    with pytest.raises(SceneError, match=r"grains = \{'N': 3\}: must be a granpipe.scene.Grains"):
        Scene(grains={"N": 3})


def test_section_constructors_validate_and_canonicalise():
    from granpipe.scene import Grains, Integration

    assert Grains(N=5.0).N == 5 and type(Grains(N=5.0).N) is int
    with pytest.raises(SceneError, match=r"integration.periods = 1000000000000.0: must be an integer"):
        Integration(periods=1e12)


def test_replace_refuses_non_mappings():
    with pytest.raises(SceneError, match="tube = 5: must be a mapping"):
        Scene().replace(tube=5)
    with pytest.raises(SceneError, match="scene = 'gravity': unknown section"):
        Scene().replace(gravity={"on": True})


def test_api_rejects_non_yaml_and_non_mapping(tmp_path):
    path = tmp_path / "scene.yaml"
    path.write_text("grains: {N: 5\n  tube: [")
    with pytest.raises(SceneError, match="not valid YAML"):
        Scene.from_yaml(path)
    path.write_text("- 1\n- 2\n")
    with pytest.raises(SceneError, match=r"scene = \[1, 2\]: must be a mapping"):
        Scene.from_yaml(path)


def test_text_that_yaml_reads_as_text_gets_a_hint():
    """PyYAML (YAML 1.1) reads 1e-8 as the text '1e-8': the error says how to write it."""
    scene = yaml.safe_load("integration: {dt_s: 1e-8}")
    with pytest.raises(SceneError, match=r"dt_s = '1e-8'.*write 1.0e-8"):
        Scene.from_dict(scene)


def test_derived_quantities_checked_in_one_place(monkeypatch):
    """The last line of defence: a derived quantity that is not finite is
    refused, whatever the ranges let through (none of the table's rows reaches it)."""
    from granpipe import physics

    real = physics.derive
    monkeypatch.setattr(physics, "derive",
                        lambda scene: dataclass_replace(real(scene), shortest_contact_s=math.inf))
    with pytest.raises(SceneError, match="derived quantities not finite.*shortest_contact_s"):
        Scene()

    def overflow(scene):
        raise OverflowError("(34, 'Numerical result out of range')")

    monkeypatch.setattr(physics, "derive", overflow)
    with pytest.raises(SceneError, match="derived quantities not finite"):
        Scene()


def dataclass_replace(obj, **changes):
    import dataclasses

    return dataclasses.replace(obj, **changes)


# --- counts through the API: Fig. 8's ladders and a clip's frames (issue 21) -------

LADDER_CASES = [c for c in TABLE_IDS if TABLE[c].workflow and TABLE[c].workflow[0][0] == "accuracy"
                and TABLE[c].workflow_expect is None]


@pytest.mark.parametrize("case", LADDER_CASES)
def test_accuracy_api_rejects_before_any_run(case, monkeypatch):
    """Each ladder function, and both at once, refuse the config's bad counts by
    the same key (less the config's section) before a single run."""
    from granpipe import accuracy

    def no_run(*args, **kwargs):
        raise AssertionError("a run started before the ladder was checked")

    monkeypatch.setattr(accuracy, "simulate", no_run)
    monkeypatch.setattr(accuracy, "collide", no_run)
    bad = TABLE[case]
    (_, ladder, name), value = bad.workflow
    ladders = copy.deepcopy(_smoke_config()["accuracy"])
    ladders[ladder][name] = value
    if ladder == "collisions":
        def one():
            return accuracy.collision_ladder(**ladders[ladder])
    else:
        def one():
            return accuracy.steady_state_ladder(accuracy.SteadyStateLadder.from_mapping(ladders[ladder]))
    for call in (one, lambda: accuracy.accuracy_cost(**ladders)):
        with pytest.raises(SceneError) as err:
            call()
        _expect(f"accuracy.{err.value}", bad)


def test_clip_frames_are_counted_before_any_is_planned():
    """granpipe animate's plan: 9 periods at 1e-3 periods/s and 120 fps are 1.08e6 frames."""
    from granpipe import animation

    ds = simulate_short_trajectory()
    with pytest.raises(animation.AnimationError, match="gives 1080000 frames, more than 1000000"):
        animation.plan_frames(ds, (0, 9), speed=1.0e-3, fps=120)
    assert animation.plan_frames(ds, (0, 9), speed=1.0e-2, fps=120).n_frames == 108_000


def simulate_short_trajectory():
    from granpipe.simulate import simulate

    scene = Scene.from_dict({"grains": {"N": 2}, "integration": {"periods": 10},
                             "observables": {"trajectory_windows": [[0, 10]], "trajectory_interval_s": 1.0e-3,
                                             "impacts": False, "episodes": False}})
    return simulate(scene, progress=False)


# --- CLI ------------------------------------------------------------------------

def _run_cli(argv, capsys) -> tuple[int, str]:
    try:
        code = cli.main(argv)
    except SystemExit as exc:  # argparse
        code = exc.code
    return code, capsys.readouterr().err


def _simulate_argv(how: str, flags: tuple[str, ...] | None, scene: dict | None, folder: Path) -> list[str]:
    """`granpipe simulate` saying a row's input by flags or by a scene file
    (skips the cell where that interface cannot say it)."""
    if how == "flags":
        if flags is None:
            pytest.skip("no command-line flag says this; covered by the scene file")
        return ["simulate", *flags]
    if scene is None or any(isinstance(v, np.generic) for s in scene.values() if isinstance(s, dict)
                            for v in s.values()):
        pytest.skip("only the command line (or only the API) can say this")
    path = folder / "scene.yaml"
    path.write_text(yaml.safe_dump(scene, allow_unicode=True))
    return ["simulate", "--scene", str(path)]


@pytest.mark.parametrize("how", ["flags", "scene file"])
@pytest.mark.parametrize("case", TABLE_IDS)
def test_cli_rejects(case, how, tmp_path, capsys):
    bad = TABLE[case]
    out = tmp_path / "run.nc"
    argv = _simulate_argv(how, bad.flags, bad.scene, tmp_path) + [*NO_RUN, "-o", str(out)]
    code, err = _run_cli(argv, capsys)
    assert code == 2
    assert err.startswith("granpipe: error: "), err
    _expect(err, bad)
    assert not out.exists()


@pytest.mark.parametrize("how", ["flags", "scene file"])
@pytest.mark.parametrize("case", GOOD_IDS)
def test_cli_accepts_canonical(case, how, tmp_path, capsys):
    """A one-period run; the output's scene holds the canonical value."""
    good = GOOD[case]
    out = tmp_path / "run.nc"
    argv = _simulate_argv(how, good.flags, good.scene, tmp_path)
    if good.path != "integration.periods":
        argv += ["--periods", "1"]
    code, err = _run_cli(argv + ["--integrator", "verlet", "--dt", "1e-7", "-o", str(out)], capsys)
    assert code == 0, err
    with xr.open_dataset(out) as ds:
        raw_scene = json.loads(ds.attrs["scene"])
    section, key = good.path.split(".")
    raw = raw_scene[section][key]
    scene = Scene.from_dict(raw_scene)
    _assert_canonical(raw, good)   # as written to the file, not just after re-validation
    _assert_canonical(_value(scene, good.path), good)


def test_cli_rejects_non_yaml_scene(tmp_path, capsys):
    scene = tmp_path / "scene.yaml"
    scene.write_text("grains: {N: 5\n  tube: [")
    code, err = _run_cli(["simulate", "--scene", str(scene), "-o", str(tmp_path / "x.nc")], capsys)
    assert code == 2 and err.startswith("granpipe: error: scene file") and "not valid YAML" in err


def _deep(n: int) -> str:
    return "[" * n + "]" * n


SCENE_FILES = {
    "a list": ("- 1\n- 2\n", "scene = [1, 2]: must be a mapping"),
    "a scalar": ("5\n", "scene = 5: must be a mapping"),
    "a word": ("hello\n", "scene = 'hello': must be a mapping"),
    "tabs": ("grains:\n\tN: 5\n", "not valid YAML"),
    "binary": (b"\xff\xfe\x00\x81garbage", "not UTF-8 text"),
    "python tag": ("!!python/object/apply:os.system [echo hi]\n", "not valid YAML"),
    "deep nesting": (_deep(5000), "not valid YAML"),
    "recursive alias": ("grains: &a [*a]\n", "]]: must be a mapping"),
    "a date": ("grains: {N: 2024-01-01}\n", "grains.N = datetime.date(2024, 1, 1)"),
    "duplicate section as list": ("grains: {N: 5}\ngrains: [5]\n", "grains = [5]: must be a mapping"),
    "an integer of 5000 digits": ("grains: {N: " + "9" * 5000 + "}\n", "not valid YAML"),
}


@pytest.mark.parametrize("case", list(SCENE_FILES))
def test_cli_rejects_scene_files_that_are_not_scenes(case, tmp_path, capsys):
    text, expected = SCENE_FILES[case]
    scene = tmp_path / "scene.yaml"
    (scene.write_bytes if isinstance(text, bytes) else scene.write_text)(text)
    code, err = _run_cli(["simulate", "--scene", str(scene), *NO_RUN, "-o", str(tmp_path / "x.nc")], capsys)
    assert code == 2, err
    assert err.startswith("granpipe: error: ") and expected in err, err


def test_empty_scene_file_is_the_default_scene(tmp_path, capsys):
    scene = tmp_path / "scene.yaml"
    scene.write_text("")
    code, err = _run_cli(["simulate", "--scene", str(scene), *NO_RUN, "-o", str(tmp_path / "x.nc")], capsys)
    assert code == 2 and "scene needs about" in err, err   # it got as far as the memory check


@pytest.mark.parametrize("scene_arg, expected", [
    ("{folder}", "cannot read it (Is a directory)"),
    ("{folder}/missing.yaml", "cannot read it (No such file or directory)"),
    ("", "cannot read it"),
])
def test_cli_rejects_unreadable_scene_paths(scene_arg, expected, tmp_path, capsys):
    argv = ["simulate", "--scene", scene_arg.format(folder=tmp_path), "-o", str(tmp_path / "x.nc")]
    if scene_arg == "":
        argv = ["simulate", "--scene=", *NO_RUN, "-o", str(tmp_path / "x.nc")]
    code, err = _run_cli(argv, capsys)
    if scene_arg == "":   # an empty --scene means no scene file: the defaults
        assert code == 2 and "scene needs about" in err, err
        return
    assert code == 2 and err.startswith("granpipe: error: --scene") and expected in err, err


@pytest.mark.parametrize("output, expected", [
    ("{tmp}", "is a folder"),
    ("", "is a folder"),
    ("{tmp}/sub/", "is a folder"),
    ("{tmp}/file.txt/run.nc", "is a file"),
    ("/proc/granpipe-test/run.nc", "cannot be written"),
    ("/dev/null", "is not a file"),   # as root, the rename would have replaced the device
    ("{tmp}/\udcff\udcfe.nc", "not a UTF-8 name"),   # a name's undecodable bytes, as Python reads them
])
def test_cli_rejects_unwritable_output_before_running(output, expected, tmp_path, capsys):
    (tmp_path / "file.txt").write_text("x")
    argv = ["simulate", "--periods", "1", "-o", output.format(tmp=tmp_path)]
    code, err = _run_cli(argv, capsys)
    assert code == 2 and err.startswith("granpipe: error: -o") and expected in err, err
    assert "wrote" not in capsys.readouterr().out


def test_cli_output_folder_is_made_for_a_run_only(tmp_path, capsys):
    """The folder is made only for a scene that will run, and holds only the output."""
    out = tmp_path / "a" / "b" / "run.nc"
    code, err = _run_cli(["simulate", "--periods", "1", *NO_RUN, "-o", str(out)], capsys)
    assert code == 2 and "scene needs about" in err
    assert not (tmp_path / "a").exists()
    code, err = _run_cli(["simulate", "--periods", "1", "--integrator", "verlet", "--dt", "1e-7",
                          "-o", str(out)], capsys)
    assert code == 0, err
    assert [p.name for p in out.parent.iterdir()] == ["run.nc"]


def test_cli_rejects_bad_trajectory_text(tmp_path, capsys):
    code, err = _run_cli(["simulate", "--trajectory", "a-b", "-o", str(tmp_path / "x.nc")], capsys)
    assert code == 2 and err.startswith("granpipe: error: --trajectory = 'a-b': must be FIRST:LAST"), err
    code, err = _run_cli(["simulate", "--trajectory", "1:2:3", "-o", str(tmp_path / "x.nc")], capsys)
    assert code == 2 and "must be FIRST:LAST" in err, err


@pytest.mark.parametrize("limit", ["abc", "0", "-1", "nan", "inf", ""])
def test_cli_rejects_bad_memory_limit(limit, tmp_path, capsys):
    code, err = _run_cli(["simulate", f"--memory-limit-mb={limit}", "-o", str(tmp_path / "x.nc")], capsys)
    assert code == 2 and "--memory-limit-mb = " in err and "> 0 [MB]" in err, err


def test_cli_rejects_bad_memory_limit_variable(tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("GRANPIPE_MEMORY_LIMIT_MB", "lots")
    code, err = _run_cli(["simulate", "--periods", "1", "-o", str(tmp_path / "x.nc")], capsys)
    assert code == 2 and "GRANPIPE_MEMORY_LIMIT_MB = 'lots': must be a number > 0 [MB]" in err, err


def test_cli_refuses_a_scene_beyond_the_memory_limit(tmp_path, capsys):
    """100000 periods of the default recordings: 2.6 GB of episode buffer."""
    code, err = _run_cli(["simulate", "--periods", "100000", "--memory-limit-mb", "1000",
                          "-o", str(tmp_path / "x.nc")], capsys)
    assert code == 2, err
    assert "more than the limit of 1000 MB" in err and "observables.episodes_per_period = 400" in err, err
    assert not (tmp_path / "x.nc").exists()


COLLIDE = {
    "speed nan": (("--speed", "nan"), "--speed = nan", "[1e-06, 1000]"),
    "speed inf": (("--speed", "inf"), "--speed = inf", "[1e-06, 1000]"),
    "speed huge": (("--speed", "1e300"), "--speed = 1e+300", "[1e-06, 1000]"),
    "speed negative": (("--speed=-1",), "--speed = -1", "[1e-06, 1000]"),
    "speed text": (("--speed", "fast"), "--speed = 'fast'", "[1e-06, 1000]"),
    "speed unicode": (("--speed", "１"), "--speed = '１'", "[1e-06, 1000]"),
    "wall speed negative": (("--wall-speed=-0.5",), "--wall-speed = -0.5", "[0, 62.8319]"),
    "wall speed huge": (("--wall-speed", "1e300"), "--wall-speed = 1e+300", "[0, 62.8319]"),
    "wall speed for a grain": (("--partner", "grain", "--wall-speed", "0.5"), "wall_speed = 0.5",
                               "only a wall collision"),
    "eta_sep out of range": (("--eta-sep", "2"), "contact.eta_sep = 2", "[0.001, 1]"),
    "contact steps 8.5": (("--contact-steps", "8.5"), "integration.contact_steps = 8.5", "[8, 1000000]"),
    # the closed-form peak overlap, before the run: 23.82 m/s reaches 0.05 d at a wall
    "speed past the overlap limit": (("--speed", "25"), "speed = 25", "<= 23.82 m/s"),
    "grain speed past the overlap limit": (("--partner", "grain", "--speed", "50"), "speed = 50", "<= 28.32 m/s"),
    "a step no signal can stop": (("--integrator", "verlet", "--dt", "1e-15"), "integration.dt_s = 1e-15",
                                  "must be >= 8.97e-14 s"),
}


@pytest.mark.parametrize("case", list(COLLIDE))
def test_cli_collide_rejects(case, capsys):
    flags, name, allowed = COLLIDE[case]
    code, err = _run_cli(["collide", *flags], capsys)
    assert code == 2 and err.startswith("granpipe: error: ") and name in err and allowed in err, err


def test_cli_collide_past_the_default_overlap_limit_with_a_higher_one(capsys):
    assert cli.main(["collide", "--speed", "25", "--max-overlap-fraction", "0.1", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["peak_overlap_m"]["relative_error"] < 1e-5 and out["peak_overlap_m"]["measured"] > 0.05 * 5e-3


def test_cli_refuses_a_period_of_more_steps_than_a_signal_can_wait_for(tmp_path, capsys):
    """A period is the shortest kernel call; at dt = 1e-15 s it would take 2e13
    steps, and SIGTERM went unanswered for 13 minutes."""
    code, err = _run_cli(["simulate", "--integrator", "verlet", "--dt", "1e-15", "-o", str(tmp_path / "x.nc")],
                         capsys)
    assert code == 2 and "integration.dt_s = 1e-15: must be >= 2e-11 s" in err and "2e+13 steps" in err, err
    code, err = _run_cli(["simulate", "--integrator", "verlet", "--dt", "2e-11", *NO_RUN,
                          "-o", str(tmp_path / "x.nc")], capsys)
    assert code == 2 and "scene needs about" in err, err   # at the bound: on to the memory check


def test_cli_collide_default_eta_sep_is_the_scenes(capsys):
    from granpipe.scene import Contact

    assert cli.main(["collide", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["kinetic_energy_ratio"]["closed_form"] == Contact.eta_sep


def test_cli_entry_point_exit_status(tmp_path):
    """The installed command, not just main(): status 2, the message, no traceback."""
    for argv, case in ((["--phi", "1.5"], "phi>1"), (["--n", "5.0", "--gamma", "1e300"], "Gamma=1e300"),
                       (["--periods", "1e12"], "periods=1e12"), (["--n", "100000000"], "N=1e8")):
        proc = subprocess.run([sys.executable, "-m", "granpipe.cli", "simulate", *argv,
                               "-o", str(tmp_path / "x.nc")], capture_output=True, text=True, timeout=120)
        assert proc.returncode == 2, proc.stderr
        assert "Traceback" not in proc.stderr
        _expect(proc.stderr, TABLE[case])


# --- fuzzing: nothing but a scene or a clear error --------------------------------

NASTY_TEXT = ["", " ", "nan", "-nan", "inf", "-inf", "1e400", "-1e400", "-0", "-0.0", "0x10", "1_000",
              "５", "٣", "1e-400", "true", "null", "[5]", "{}", "5,0", "1e", "é", "\x00", "9" * 400,
              "0.9999999999999999", "1e308", "-1e308", "5.0", "3", "0:1", "1e12"]
VALUE_TEXT = st.one_of(st.sampled_from(NASTY_TEXT), st.text(max_size=8),
                       st.integers(-10**30, 10**30).map(str),
                       st.floats(allow_nan=True, allow_infinity=True).map(repr))
FLAGS = ["--n", "--phi", "--f", "--gamma", "--periods", "--transient", "--trajectory", "--integrator",
         "--dt", "--contact-steps", "--eta-sep"]


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(st.tuples(st.sampled_from(FLAGS), VALUE_TEXT), min_size=1, max_size=4))
def test_fuzz_cli_flags(flag_values):
    """Random values for random flags: exit 2 with a one-line message (argparse's
    usage error or granpipe's), never an exception; the memory limit of one
    byte stops every valid scene before it runs."""
    argv = ["simulate", *(f"{flag}={value}" for flag, value in flag_values), *NO_RUN]
    with tempfile.TemporaryDirectory() as folder:
        err = io.StringIO()
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
            try:
                code = cli.main(argv + ["-o", str(Path(folder) / "x.nc")])
            except SystemExit as exc:
                code = exc.code
        assert code == 2, err.getvalue()
        text = err.getvalue()
        assert text.startswith("granpipe: error: ") or "usage:" in text, text
        assert not (Path(folder) / "x.nc").exists()


SCALARS = st.one_of(st.none(), st.booleans(), st.integers(-10**30, 10**30), st.integers(0, 10) | st.just(10**400),
                    st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=6),
                    st.sampled_from([-0.0, 5.0, 0.5, 1e-9, 1e300, "5", "1e-8", "５"]))
VALUES = st.recursive(SCALARS, lambda inner: st.lists(inner, min_size=1, max_size=3)
                      | st.dictionaries(st.text(max_size=3), inner, min_size=1, max_size=2), max_leaves=6)


def _section_strategy(name: str):
    keys = [f.name for f in SECTIONS[name].__dataclass_fields__.values()] + ["bogus"]
    return st.dictionaries(st.sampled_from(keys), VALUES, max_size=3)


SCENE_DICTS = st.fixed_dictionaries({}, optional={name: st.one_of(_section_strategy(name), VALUES)
                                                  for name in SECTIONS})


@settings(max_examples=400, deadline=None)
@given(SCENE_DICTS)
def test_fuzz_api(data):
    """Scene.from_dict returns a scene or raises SceneError; an accepted scene
    is canonical: it survives to_dict / from_dict unchanged and serialises."""
    try:
        scene = Scene.from_dict(data)
    except SceneError as err:
        assert " = " in str(err) or str(err).startswith("scene")
        return
    assert Scene.from_dict(scene.to_dict()) == scene
    assert Scene.from_dict(json.loads(scene.to_json())) == scene


@settings(max_examples=200, deadline=None)
@given(st.one_of(st.text(max_size=60), VALUES.map(lambda v: yaml.safe_dump(v, allow_unicode=True)),
                 SCENE_DICTS.map(lambda v: yaml.safe_dump(v, allow_unicode=True))))
def test_fuzz_scene_file(text):
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "scene.yaml"
        path.write_text(text, encoding="utf-8", errors="surrogatepass")
        try:
            Scene.from_yaml(path)
        except SceneError:
            pass


# --- Snakemake config -------------------------------------------------------------

WORKFLOW_FILES = ("Snakefile", "config", "workflow")
HAS_WORKFLOW = all((ROOT / p).exists() for p in WORKFLOW_FILES) and \
    (ROOT / "workflow" / "schemas" / "config.schema.yaml").exists() and \
    (ROOT / "config" / "smoke.yaml").exists()
SNAKEMAKE = shutil.which("snakemake") or str(Path(sys.executable).with_name("snakemake"))


def _workflow_copy(dest: Path) -> Path:
    dest.mkdir(parents=True)
    for p in WORKFLOW_FILES:
        src = ROOT / p
        (shutil.copytree if src.is_dir() else shutil.copy)(src, dest / p)
    if (ROOT / "matplotlibrc").exists():
        shutil.copy(ROOT / "matplotlibrc", dest / "matplotlibrc")
    return dest


def _dry_run(workdir: Path, config: dict | str) -> subprocess.CompletedProcess:
    path = workdir / "bad.yaml"
    path.write_text(config if isinstance(config, str) else yaml.safe_dump(config, allow_unicode=True))
    return subprocess.run([SNAKEMAKE, "-n", "-j1", "--configfile", str(path)], cwd=workdir,
                          capture_output=True, text=True, timeout=300)


def _smoke_config() -> dict:
    return yaml.safe_load((ROOT / "config" / "smoke.yaml").read_text())


def _with(keys: tuple, value) -> dict:
    config = copy.deepcopy(_smoke_config())
    node = config
    for key in keys[:-1]:
        node = node.setdefault(key, {})
    node[keys[-1]] = copy.deepcopy(value)
    return config


WORKFLOW_CASES = {**{f"bad: {c}": _with(*TABLE[c].workflow) for c in TABLE_IDS if TABLE[c].workflow},
                  **{f"good: {c}": _with(*GOOD[c].workflow) for c in GOOD_IDS if GOOD[c].workflow},
                  "control: smoke": _smoke_config()}


def _workflow_fixture_guard() -> None:
    if not HAS_WORKFLOW or not Path(SNAKEMAKE).exists():
        pytest.skip("the Snakemake workflow (Snakefile, config/, workflow/schemas/) does not exist yet")


@pytest.fixture(scope="module")
def workflow_outcomes(tmp_path_factory):
    """Every workflow cell's dry run, in one process through Snakemake's API
    (tests/snakemake_dry_runs.py): the error message, or None if accepted."""
    _workflow_fixture_guard()
    base = tmp_path_factory.mktemp("workflow")
    work = _workflow_copy(base / "copy")
    cases = {}
    for i, (name, config) in enumerate(WORKFLOW_CASES.items()):
        path = base / f"case{i}.yaml"
        path.write_text(yaml.safe_dump(config, allow_unicode=True))
        cases[name] = str(path)
    (base / "cases.json").write_text(json.dumps(cases))
    subprocess.run([sys.executable, str(ROOT / "tests" / "snakemake_dry_runs.py"), str(work),
                    str(base / "cases.json"), str(base / "results.json")], check=True, timeout=600,
                   capture_output=True)
    return json.loads((base / "results.json").read_text())


@pytest.fixture(scope="module")
def workflow_cli_outcomes(tmp_path_factory):
    """Every workflow cell through Snakemake's console entry point (`snakemake -n
    -j1 --configfile`), each in its own copy and process, two at a time, forked
    from one that imported Snakemake once (tests/snakemake_cli_runs.py):
    (exit status, output)."""
    _workflow_fixture_guard()
    return _forked_dry_runs(tmp_path_factory.mktemp("workflows"), WORKFLOW_CASES)


def _forked_dry_runs(base: Path, configs: dict[str, dict]) -> dict[str, list]:
    """{name: [exit status, output]} of `snakemake -n -j1 --configfile` of each
    config in a workflow copy of its own (base/w0, w1, ...), as _dry_run does,
    through tests/snakemake_cli_runs.py."""
    cases = {}
    for i, (name, config) in enumerate(configs.items()):
        work = _workflow_copy(base / f"w{i}")
        (work / "bad.yaml").write_text(yaml.safe_dump(config, allow_unicode=True))
        cases[name] = [str(work), "-n", "-j1", "--configfile", str(work / "bad.yaml")]
    (base / "cases.json").write_text(json.dumps(cases))
    subprocess.run([sys.executable, str(ROOT / "tests" / "snakemake_cli_runs.py"), str(base / "cases.json"),
                    str(base / "results.json")], check=True, timeout=900, capture_output=True)
    return json.loads((base / "results.json").read_text())


def test_workflow_accepts_smoke_config(tmp_path):
    """Control, through the real command: the unmodified smoke config passes the dry run."""
    _workflow_fixture_guard()
    proc = _dry_run(_workflow_copy(tmp_path / "w"), _smoke_config())
    assert proc.returncode == 0, proc.stderr[-2000:]


def test_workflow_accepts_smoke_config_in_process(workflow_outcomes):
    """Control of the in-process dry runs: the smoke config passes there too."""
    assert workflow_outcomes["control: smoke"] is None


# cases the workflow does not refuse cleanly yet, as strict xfails
WORKFLOW_GAPS: dict[str, str] = {}
WORKFLOW_GOOD_GAPS: dict[str, str] = {}


@pytest.mark.parametrize("case", [
    pytest.param(c, marks=pytest.mark.xfail(strict=True, reason=WORKFLOW_GAPS[c])) if c in WORKFLOW_GAPS else c
    for c in TABLE_IDS if TABLE[c].workflow])
def test_workflow_rejects(case, workflow_outcomes):
    message = workflow_outcomes[f"bad: {case}"]
    assert message is not None, f"snakemake accepted {case}"
    # an exit with a message: snakemake prints it alone (any other exception comes with its frames)
    assert message.startswith("SystemExit: "), message
    _expect(message, TABLE[case], workflow=True)


@pytest.mark.parametrize("case", [
    pytest.param(c, marks=pytest.mark.xfail(strict=True, reason=WORKFLOW_GOOD_GAPS[c]))
    if c in WORKFLOW_GOOD_GAPS else c for c in GOOD_IDS if GOOD[c].workflow])
def test_workflow_accepts_canonical(case, workflow_outcomes):
    message = workflow_outcomes[f"good: {case}"]
    assert message is None, message


@pytest.mark.slow
def test_workflow_cli_agrees_on_every_cell(workflow_cli_outcomes):
    """Every cell again through the real `snakemake -n` (82 runs): the same verdicts."""
    wrong = []
    for name, (code, output) in workflow_cli_outcomes.items():
        kind, case = name.split(": ", 1)
        if case in WORKFLOW_GAPS:   # strict xfails of test_workflow_rejects
            continue
        if kind == "bad":
            try:
                assert code != 0, "accepted"
                assert 'File "' not in output, "a traceback"
                _expect(output, TABLE[case], workflow=True)
            except AssertionError as err:
                wrong.append((name, str(err)[:300]))
        elif (code == 0) != (case not in WORKFLOW_GOOD_GAPS):
            wrong.append((name, output[-300:]))
    assert not wrong, wrong


def test_workflow_refusal_shows_no_traceback(tmp_path):
    """Through the real command: one line naming the key, none of snakemake's frames."""
    _workflow_fixture_guard()
    proc = _dry_run(_workflow_copy(tmp_path / "w"), _with(*TABLE["Gamma=1e300"].workflow))
    assert proc.returncode != 0 and 'File "' not in proc.stdout + proc.stderr
    _expect(proc.stdout + proc.stderr, TABLE["Gamma=1e300"], workflow=True)


def test_workflow_rejects_unknown_top_level_key(tmp_path):
    if not HAS_WORKFLOW:
        pytest.skip("no workflow")
    config = _smoke_config()
    config["colour"] = "red"
    proc = _dry_run(_workflow_copy(tmp_path / "w"), config)
    assert proc.returncode != 0
    assert "colour" in proc.stdout + proc.stderr


def test_workflow_rejects_non_yaml_config(tmp_path):
    if not HAS_WORKFLOW:
        pytest.skip("no workflow")
    proc = _dry_run(_workflow_copy(tmp_path / "w"), "scene: {grains: [\n  : :")
    assert proc.returncode != 0
    # snakemake's own message; it does not name the file
    assert "not valid JSON or YAML" in proc.stdout + proc.stderr


@pytest.mark.slow
def test_the_forked_entry_point_prints_what_the_command_prints(tmp_path):
    """tests/snakemake_cli_runs.py against the installed `snakemake` script, for a
    refused cell and the accepted smoke config: the same exit status and output."""
    _workflow_fixture_guard()
    configs = {"bad": _with(*TABLE["Gamma=1e300"].workflow), "good": _smoke_config()}
    forked = _forked_dry_runs(tmp_path, configs)

    def job_stats(output: str) -> list[str]:
        """A dry run's table of jobs per rule (its job list comes in set order)."""
        lines = output.splitlines()
        first = lines.index("Job stats:")
        return lines[first:lines.index("", first)]

    refused = _dry_run(tmp_path / "w0", configs["bad"])
    assert forked["bad"] == [refused.returncode, refused.stdout + refused.stderr]
    accepted = _dry_run(tmp_path / "w1", configs["good"])
    assert forked["good"][0] == accepted.returncode
    assert job_stats(forked["good"][1]) == job_stats(accepted.stdout + accepted.stderr)
    assert forked["bad"][0] != 0 and forked["good"][0] == 0
