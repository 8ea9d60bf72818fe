"""Are the outputs of this checkout bit-identical to those of another commit?

Runs a fixed set of scenes (:func:`scenes`: both integrators; N = 1, 2, 5, 10;
phi 0.5 and 0.9; closed-form and integrated pairs; the touching start and a
given start; trajectories, episodes and impacts on; the ramp, its width-0
sign switch and the hysteresis; elastic, static-wall and short runs) in this
checkout and in the other commit, and compares every dataset variable and
coordinate byte for byte, every attribute but the wall clock, and the
kernel's final state (positions, velocities, accelerations, contact states)
and counters.

The other commit is checked out with ``git worktree add`` into a temporary
folder (benchmarks/checkout.py) and the same scene set runs there in a child
process with that checkout's ``src`` first on PYTHONPATH (this script, not
the other commit's, defines the set). Its outputs are kept in ``results/compare_outputs/`` under
the commit's hash and a digest of the scene set, so a second comparison
against the same commit reruns only this checkout.

    python benchmarks/compare_outputs.py [--against main] [--only NAME ...]
    python benchmarks/compare_outputs.py --save FILE     # this checkout's outputs only

Prints one line per difference and, last, ``differences: <count>``; exits 1
if there are any.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from checkout import ROOT, commit_of, imported_from, worktree

IGNORED_ATTRS = ("wall_clock_s",)


def scenes() -> dict[str, dict]:
    """name -> scene mapping; every scene runs as written (integrator included)."""
    out: dict[str, dict] = {}
    event = {"integrator": "event", "periods": 60, "transient_periods": 10}
    verlet = {"integrator": "verlet", "periods": 4, "transient_periods": 1}
    recording = {"event": {"trajectory_windows": [[20, 30]], "trajectory_interval_s": 2e-5},
                 "verlet": {"trajectory_windows": [[2, 3]], "trajectory_interval_s": 2e-5}}
    runs = {"event": event, "verlet": verlet}
    for name, integ in runs.items():
        obs = recording[name]
        for n in (1, 2, 5, 10):
            for phi in (0.5, 0.9):
                out[f"{name} N{n} phi{phi}"] = {
                    "grains": {"N": n}, "tube": {"phi": phi}, "integration": integ, "observables": obs}
        chain = {"integration": integ, "observables": obs}
        out[f"{name} Gamma35"] = {**chain, "drive": {"Gamma": 35.0}}
        out[f"{name} f25 N7"] = {**chain, "grains": {"N": 7}, "drive": {"Gamma": 25.0, "frequency_Hz": 25.0}}
        out[f"{name} hysteresis"] = {**chain, "contact": {"switch": "hysteresis"}}
        out[f"{name} sign switch"] = {**chain, "contact": {"switch_width_m_s": 0.0}}
        out[f"{name} wide ramp"] = {**chain, "contact": {"switch_width_m_s": 0.05}}
        out[f"{name} elastic"] = {**chain, "effects": {"dissipation": False}}
        out[f"{name} static walls"] = {**chain, "drive": {"Gamma": 0.0}}
        out[f"{name} short"] = {"integration": {**integ, "periods": 3, "transient_periods": 0,
                                                "duration_s": 2.5 / 50.0},
                                "observables": {"trajectory_windows": [[0, 3]], "trajectory_interval_s": 1e-4}}
        out[f"{name} given start"] = {
            **chain, "tube": {"phi": 0.6},
            "initial": {"positions_m": [0.004, 0.0105, 0.017, 0.025, 0.033],
                        "velocities_m_s": [0.3, -0.2, 0.5, 0.0, -0.4]}}
        # two grains meeting head-on in a long static tube, and one grain on a moving wall
        pair = {"grains": {"N": 2}, "tube": {"length_m": 0.1}, "drive": {"Gamma": 0.0},
                "initial": {"positions_m": [0.0475, 0.0525], "velocities_m_s": [0.5, -0.5]},
                "integration": {**integ, "periods": 1, "transient_periods": 0, "duration_s": 2e-4}}
        out[f"{name} pair"] = pair
        out[f"{name} pair ramp"] = {**pair, "contact": {"switch_width_m_s": 0.03}}
        out[f"{name} wall"] = {
            "grains": {"N": 1}, "tube": {"length_m": 0.1},
            "drive": {"amplitude_m": 0.5 / (2 * np.pi * 0.1), "frequency_Hz": 0.1},
            "initial": {"positions_m": [0.0025], "velocities_m_s": [-0.5]},
            "integration": {**integ, "periods": 1, "transient_periods": 0, "duration_s": 2e-4}}
    for steps in (16, 128):
        out[f"event contact_steps {steps}"] = {"integration": {**event, "contact_steps": steps}}
    out["event no closed-form pairs"] = {"integration": {**event, "closed_form_pairs": False},
                                         "observables": recording["event"]}
    out["event pair integrated"] = {**out["event pair"],
                                    "integration": {**out["event pair"]["integration"],
                                                    "closed_form_pairs": False}}
    out["event long"] = {"grains": {"N": 5}, "drive": {"Gamma": 20.0},
                         "integration": {"integrator": "event", "periods": 300, "transient_periods": 200},
                         "observables": {"episodes": False}}
    return out


def set_digest() -> str:
    return hashlib.sha256(json.dumps(scenes(), sort_keys=True).encode()).hexdigest()[:12]


def _final_state(arr) -> dict[str, np.ndarray]:
    """The kernel's arrays after the run, named the same in every version."""
    state = getattr(arr, "state", None)
    if state is None:  # before the kernel bundles: flat arrays
        return {"x": arr.x, "v": arr.v, "a": arr.a, "contacts": arr.cs, "detectors": arr.ps,
                "scalars": arr.ks[:7], "counters": arr.cnt, "fault": arr.ft}
    from granpipe.kernels import layout as L

    rec = arr.recordings
    counters = np.zeros(8, dtype=np.int64)
    for old, (bundle, index) in enumerate(((rec.counts, L.RC_EPISODES), (rec.counts, L.RC_PEAKS),
                                           (rec.counts, L.RC_SAMPLES), (rec.counts, L.RC_STATUS),
                                           (rec.counts, L.RC_FAULT_INDEX),
                                           (state.counters, L.SC_WINDOW), (state.counters, L.SC_STEP),
                                           (state.counters, L.SC_EVENTS))):
        counters[old] = bundle[index]
    return {"x": state.x, "v": state.v, "a": state.a, "contacts": state.contacts,
            "detectors": state.detectors, "scalars": state.scalars[:7], "counters": counters,
            "fault": rec.fault}


def _attr_value(value):
    if isinstance(value, np.generic):
        return value.item()
    return value


def run_all(names: list[str] | None) -> dict[str, np.ndarray]:
    """Every output of every scene, flattened to ``scene|kind|name`` -> array."""
    from granpipe.scene import Scene
    from granpipe.simulate import run_kernel, to_dataset

    out: dict[str, np.ndarray] = {}
    for name, data in scenes().items():
        if names and name not in names:
            continue
        scene = Scene.from_dict(data)
        arr, wall_s = run_kernel(scene, progress=False)
        ds = to_dataset(scene, arr, wall_s)
        for var in list(ds.data_vars) + list(ds.coords):
            out[f"{name}|var|{var}"] = ds[var].values
        attrs = {k: _attr_value(v) for k, v in ds.attrs.items() if k not in IGNORED_ATTRS}
        out[f"{name}|attrs|"] = np.array(json.dumps(attrs, sort_keys=True))
        for key, value in _final_state(arr).items():
            out[f"{name}|state|{key}"] = np.asarray(value)
    return out


def differences(ref: dict[str, np.ndarray], new: dict[str, np.ndarray]) -> list[str]:
    found = []
    for key in sorted(set(ref) | set(new)):
        if key not in new:
            found.append(f"{key}: only in the other commit")
            continue
        if key not in ref:
            found.append(f"{key}: only in this checkout")
            continue
        a, b = ref[key], new[key]
        if a.dtype.kind == "U" and key.endswith("|attrs|"):
            da, db = json.loads(str(a)), json.loads(str(b))
            for k in sorted(set(da) | set(db)):
                if da.get(k, "<absent>") != db.get(k, "<absent>"):
                    found.append(f"{key}{k}: {da.get(k, '<absent>')!r} -> {db.get(k, '<absent>')!r}")
            continue
        if a.shape != b.shape or a.dtype != b.dtype:
            found.append(f"{key}: {a.dtype}{a.shape} -> {b.dtype}{b.shape}")
        elif a.tobytes() != b.tobytes():
            if a.dtype.kind in "fc":
                with np.errstate(invalid="ignore"):
                    worst = np.nanmax(np.abs(a - b)) if a.size else 0.0
                found.append(f"{key}: values differ (largest difference {worst:.3g})")
            else:
                found.append(f"{key}: values differ")
    return found


def _save(path: Path, names: list[str] | None) -> None:
    outputs = run_all(names)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp.npz")
    np.savez_compressed(tmp, **outputs)
    os.replace(tmp, path)


def _load(path: Path) -> dict[str, np.ndarray]:
    with np.load(path, allow_pickle=False) as f:
        return {k: f[k] for k in f.files}


def reference(rev: str, names: list[str] | None) -> dict[str, np.ndarray]:
    """The scene set's outputs at commit ``rev``, from the cache or run there."""
    commit = commit_of(rev)
    tag = "-".join(sorted(names)) if names else "all"
    cache = ROOT / "results" / "compare_outputs" / (
        f"{commit[:12]}-{set_digest()}-{hashlib.sha256(tag.encode()).hexdigest()[:8]}.npz")
    if cache.exists():
        return _load(cache)
    with worktree(commit) as tree:
        env = dict(os.environ, PYTHONPATH=str(tree / "src"))
        args = [sys.executable, str(Path(__file__).resolve()), "--save", str(cache), "--expect-src",
                str(tree / "src")]
        for name in names or []:
            args += ["--only", name]
        subprocess.run(args, env=env, cwd=tree.parent, check=True)
    return _load(cache)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--against", default="main", help="commit to compare with (default: main)")
    parser.add_argument("--save", type=Path, help="only write this checkout's outputs to FILE (.npz)")
    parser.add_argument("--only", action="append", help="run only this scene (repeatable)")
    parser.add_argument("--expect-src", help=argparse.SUPPRESS)
    parser.add_argument("--list", action="store_true", help="list the scenes and exit")
    args = parser.parse_args()
    if args.list:
        print("\n".join(scenes()))
        return 0
    if args.expect_src:
        imported_from(args.expect_src)
    if args.save:
        _save(args.save, args.only)
        return 0
    start = time.perf_counter()
    ref = reference(args.against, args.only)
    ref_s = time.perf_counter() - start
    new = run_all(args.only)
    found = differences(ref, new)
    for line in found:
        print(line)
    n_scenes = len({key.split("|")[0] for key in new})
    print(f"compared {n_scenes} scenes, {len(new)} arrays against {args.against} "
          f"(reference {ref_s:.0f} s, this checkout {time.perf_counter() - start - ref_s:.0f} s)")
    print(f"differences: {len(found)}")
    return 1 if found else 0


if __name__ == "__main__":
    sys.exit(main())
