"""The ``granpipe`` command: simulate a scene, calibrate one collision, print a run's states, animate a run.

    granpipe simulate --n 5 --phi 0.5 --f 50 --gamma 20 --periods 1000 -o run.nc
    granpipe simulate --scene scene.yaml --integrator verlet --dt 1e-8 -o run.nc
    granpipe simulate --continue-from run.nc --periods 400 --gamma 22 -o next.nc
    granpipe collide --partner wall --speed 1.0 --wall-speed 0.3 --json
    granpipe summarize run.nc --json
    granpipe animate run.nc -o chain.mp4 --window 995:1000 --fps 30
    granpipe occupation --n 5 --gamma 17 21 25 --replicas 4 --periods 10000 --snapshots -o occupation.nc
    granpipe hysteresis --n 3 --gamma 8 10 12 14 16 --dwell 300 1000 --sweeps 2 -o loops.nc
    granpipe parameters

Options given on the command line override the scene file. Invalid input
(a parameter out of its range, an unreadable scene file, an output path that
cannot be written, a scene too large for the memory limit) exits with status
2 and a message naming the parameter and its allowed range, before any
simulation runs. Numbers are read as the scene file's YAML would read them
wherever they are plain decimals (5, 5.0, 1e-8); the scene judges them, so
``--n 5.0`` is 5 and ``--n 5.5`` is refused, as in a scene file.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import re
import signal
import sys
from pathlib import Path
from typing import NoReturn, Sequence

from granpipe import __version__, interrupts
from granpipe.tempfiles import replaceable


class UsageError(ValueError):
    """A command-line value that is not a scene parameter is invalid."""


def _overrides(args: argparse.Namespace) -> dict:
    """Scene keys set on the command line, by section."""
    table = {
        "grains": {"N": args.n},
        "tube": {"phi": args.phi},
        "drive": {"Gamma": args.gamma, "frequency_Hz": args.f},
        "contact": {"eta_sep": args.eta_sep},
        "integration": {"integrator": args.integrator, "dt_s": args.dt,
                        "contact_steps": args.contact_steps, "periods": args.periods,
                        "transient_periods": args.transient},
    }
    out = {s: {k: v for k, v in keys.items() if v is not None} for s, keys in table.items()}
    if args.trajectory:
        out["observables"] = {"trajectory_windows": [_window(w) for w in args.trajectory]}
    return {s: keys for s, keys in out.items() if keys}


def _window(text: str) -> list:
    parts = text.split(":")
    if len(parts) != 2:
        raise UsageError(f"--trajectory = {text!r}: must be FIRST:LAST periods, e.g. 995:1000")
    return [_scalar(p) for p in parts]


_DECIMAL = re.compile(r"[+-]?([0-9]+\.?[0-9]*|\.[0-9]+)([eE][+-]?[0-9]+)?|[+-]?(nan|inf|infinity)",
                      re.IGNORECASE)


def _scalar(text: str) -> int | float | str:
    """A number as written (int if integral), else the text: the scene, not
    argparse, judges every value, so that each error names the scene
    parameter and its allowed range (tests/test_bad_input.py). Only ASCII
    decimals are numbers (Python's int() also reads '５' and '1_000')."""
    if not _DECIMAL.fullmatch(text.strip()):
        return text
    try:
        return int(text)
    except ValueError:
        return float(text)


def _check_output(path_text: str) -> Path:
    """Refuse, before the run, an output path that cannot be written: a
    folder, a path under a file, a folder that cannot be made or written
    (access(2) also says so for a read-only file system), a name netCDF cannot
    take (not UTF-8), or something other than a file, which the atomic rename
    would replace (a device: /dev/full became a netCDF file). The folder is
    made, as the write would make it. No probe file: one would look like the
    write's temporary file, and an interrupt could leave it behind."""
    path = Path(path_text)
    try:
        path_text.encode("utf-8")
    except UnicodeEncodeError:
        raise UsageError(f"-o {path_text!r}: not a UTF-8 name, which the file formats need") from None
    try:
        if not path_text or path_text.endswith(os.sep) or path.is_dir():
            raise UsageError(f"-o {path_text!r}: is a folder; give the path of a file")
        if not replaceable(path):
            raise UsageError(f"-o {path_text!r}: exists and is not a file (a device, a pipe or a socket), "
                             "which the write would replace; give the path of a file")
        path.parent.mkdir(parents=True, exist_ok=True)
    except FileExistsError:
        raise UsageError(f"-o {path_text!r}: {path.parent} or a folder above it is a file") from None
    except OSError as err:
        raise UsageError(f"-o {path_text!r}: cannot be written ({err.strerror or err})") from None
    if not os.access(path.parent, os.W_OK | os.X_OK):
        raise UsageError(f"-o {path_text!r}: the folder {path.parent} is not writable")
    return path


def _memory_limit(args: argparse.Namespace) -> int | None:
    from granpipe.resources import parse_limit_mb

    if args.memory_limit_mb is None:
        return None
    return parse_limit_mb(args.memory_limit_mb, "--memory-limit-mb")


def _load_scene(args: argparse.Namespace, parent=None):
    """The scene file's scene, else the default one, or the scene of the run
    continued from (``parent``); the options override it."""
    from granpipe.scene import Scene

    if args.scene_of:
        if args.scene or parent is not None:
            raise UsageError("--scene-of: give it alone, without --scene or --continue-from")
        from granpipe.analysis.summary import scene_of
        from granpipe.scene import SceneError

        run = _load_run(args.scene_of, "--scene-of")
        if "scene" not in run.attrs:
            raise UsageError(f"--scene-of {args.scene_of!r}: holds no scene (not a run file of granpipe simulate)")
        try:
            scene = scene_of(run)
        except SceneError as err:
            raise UsageError(f"--scene-of {args.scene_of!r}: its scene is refused: {err}") from None
        except ValueError:   # not JSON
            raise UsageError(f"--scene-of {args.scene_of!r}: its scene attribute is not a scene") from None
        return scene.replace(**_overrides(args))
    if not args.scene:
        return (Scene() if parent is None else _continued_scene(parent)).replace(**_overrides(args))
    try:
        scene = Scene.from_yaml(args.scene)
    except OSError as err:
        raise UsageError(f"--scene {args.scene!r}: cannot read it ({err.strerror or err})") from None
    return scene.replace(**_overrides(args))


def _continued_scene(parent):
    """The scene of the run continued from, recording from its own start: no
    transient and no trajectory window unless the options ask for them."""
    from granpipe.restart import parent_scene

    return parent_scene(parent).replace(integration={"transient_periods": 0},
                                        observables={"trajectory_windows": []})


def _load_parent(path_text: str):
    """The run file to continue from, or a UsageError saying why it cannot be read."""
    return _load_run(path_text, "--continue-from")


def _load_run(path_text: str, option: str):
    """One run: a run file, or FILE::NAME in a study's batch file; a UsageError naming ``option``."""
    from granpipe.datasets import CorruptDatasetError, open_dataset

    try:
        run = open_dataset(path_text)
    except FileNotFoundError:
        raise UsageError(f"{option} {path_text!r}: no such file") from None
    except (CorruptDatasetError, KeyError) as err:
        raise UsageError(f"{option}: {err}") from None
    if "run" in run.dims:
        raise UsageError(f"{option} {path_text!r}: a study's batch of {run.sizes['run']} runs; "
                         f"name one as FILE::NAME, e.g. {path_text}::{run['run'].values[0]}")
    return run


def _cmd_simulate(args: argparse.Namespace) -> int:
    from granpipe.datasets import write_netcdf
    from granpipe.resources import check_memory
    from granpipe.simulate import simulate

    from granpipe.restart import origin

    parent = None if args.continue_from is None else _load_parent(args.continue_from)
    scene = _load_scene(args, parent)
    # a continued run also spans the parent's periods (granpipe.resources)
    first_period = 0 if parent is None else origin(parent, scene).period
    check_memory(scene, _memory_limit(args), first_period)
    output = _check_output(args.output)   # last: it makes the folder, for a run that will go ahead
    ds = simulate(scene, progress=args.progress, continue_from=parent)
    if args.scene_of:   # the same replica: say which, as its original says
        original = _load_run(args.scene_of, "--scene-of").attrs
        ds.attrs.update({k: v for k, v in original.items() if k == "start_origin" or k.startswith("replica")})
    write_netcdf(ds, output)
    print(f"wrote {output}: {scene.grains.N} grains, {scene.integration.periods} periods, "
          f"{ds.attrs['wall_clock_s']:.2f} s ({scene.integration.integrator})")
    return 0


def _collision_speeds(args: argparse.Namespace) -> tuple[float, float]:
    """--speed and --wall-speed in the ranges a collision scene can take: an
    approach speed up to the scene's largest grain speed, a wall speed that
    the slow drive of granpipe.collide reaches within the largest amplitude."""
    from granpipe.collide import SLOW_DRIVE_HZ
    from granpipe.scene import SPEED_MAX_M_S, allowed, number

    wall_max = 2.0 * math.pi * SLOW_DRIVE_HZ * allowed("drive.amplitude_m").high
    speed = number(1.0e-6, SPEED_MAX_M_S).check("--speed", args.speed)
    wall = number(0.0, wall_max).check("--wall-speed", args.wall_speed)
    return speed, wall


def _cmd_collide(args: argparse.Namespace) -> int:
    from granpipe.collide import collide
    from granpipe.scene import Contact

    speed, wall_speed = _collision_speeds(args)
    integration = {k: v for k, v in {"integrator": args.integrator, "dt_s": args.dt,
                                     "contact_steps": args.contact_steps,
                                     "max_overlap_fraction": args.max_overlap_fraction}.items() if v is not None}
    eta_sep = Contact.eta_sep if args.eta_sep is None else args.eta_sep
    report = collide(args.partner, speed, wall_speed, integration=integration, eta_sep=eta_sep)
    out = report.to_dict()
    if args.json:
        print(json.dumps(out, indent=2))
        return 0
    print(f"{args.partner} collision at {speed:g} m/s (wall speed {wall_speed:g} m/s), "
          f"{report.integrator}, {report.wall_clock_s * 1e3:.1f} ms")
    print(f"{'quantity':<24}{'measured':>16}{'closed form':>16}{'rel. error':>12}")
    for name in ("duration_s", "velocity_restitution", "kinetic_energy_ratio", "peak_overlap_m"):
        m = out[name]
        print(f"{name:<24}{m['measured']:>16.10g}{m['closed_form']:>16.10g}{m['relative_error']:>12.2e}")
    return 0


def _period_pair(text: str | None):
    """FIRST:LAST as two numbers, None if not given, else the text itself,
    which the option's own check refuses by name."""
    if text is None:
        return None
    parts = [_scalar(p.strip()) for p in text.split(":")]
    if len(parts) != 2 or not all(isinstance(p, (int, float)) for p in parts):
        return text
    return tuple(parts)


def _pixels(text: str):
    """WIDTHxHEIGHT as two numbers, else the text itself (refused by name)."""
    parts = [_scalar(p.strip()) for p in text.lower().split("x")]
    return tuple(parts) if len(parts) == 2 else text


def _refuse(message: str) -> int:
    print(f"granpipe: error: {message}", file=sys.stderr)
    return 2


def _selected_run(args: argparse.Namespace):
    """The run of ``args.run``: the file itself, or in a study's batch file
    (granpipe.batchfile) the run that --run, or --gamma and --replica, select."""
    from granpipe import batchfile
    from granpipe.datasets import open_dataset

    where = {name: value for name, value in (("Gamma", args.gamma), ("replica", args.replica))
             if value is not None}
    for name, value in where.items():
        if not (isinstance(value, (int, float)) and math.isfinite(value)):
            raise UsageError(f"--{name.lower()} {value!r}: must be a number")
    path, name = batchfile.split_reference(args.run)
    try:
        ds = open_dataset(path)
    except FileNotFoundError:
        raise UsageError(f"{str(path)!r}: no such file") from None
    if batchfile.RUN_DIM not in ds.dims:
        if where or args.select or name:
            raise UsageError(f"--gamma, --replica and --run select a run of a study's batch file; "
                             f"{path} holds one run")
        return ds
    name = args.select or name
    names = batchfile.run_names(ds)
    try:
        if name is None:
            name = batchfile.select(ds, **where) if where or len(names) > 1 else names[0]
        return batchfile.unpack(ds, name)
    except KeyError as err:
        raise UsageError(f"{path}: {err.args[0]}; choose with --run NAME ({', '.join(names[:8])}"
                         f"{', ...' if len(names) > 8 else ''}) or --gamma and --replica") from None


def _selection_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--run", dest="select", metavar="NAME",
                   help="in a study's batch file (results/runs/...), the run NAME (e.g. G20_r3)")
    p.add_argument("--gamma", type=_scalar, help="in a study's batch file, the run at this Gamma")
    p.add_argument("--replica", type=_scalar, help="in a study's batch file, this replica (0: the paper's start)")


def _cmd_summarize(args: argparse.Namespace) -> int:
    from granpipe import run_states
    from granpipe.datasets import CorruptDatasetError

    try:
        ds = _selected_run(args)
        summary = run_states.summarize(ds, _period_pair(args.window), _period_pair(args.energy_window),
                                       names=("--window", "--energy-window"))
    except CorruptDatasetError as err:
        return _refuse(str(err))
    except run_states.RunStatesError as err:
        return _refuse(f"{args.run}: {err}")
    if args.json:
        print(json.dumps({"file": args.run, **run_states.to_dict(summary)}, indent=2))
        return 0
    a = summary.attrs
    print(f"{args.run}: N = {a['N']}, phi = {a['phi']:g}, Gamma = {a['Gamma']:g}, f = {a['f']:g} Hz, "
          f"{ds.sizes['period']} periods")
    print(run_states.format_table(summary))
    return 0


def _cmd_animate(args: argparse.Namespace) -> int:
    import time

    from granpipe.animation import AnimationError, animate
    from granpipe.datasets import CorruptDatasetError

    start = time.perf_counter()
    try:
        ds = _selected_run(args)
        path = animate(ds, args.output, window=_period_pair(args.window), speed=args.speed, fps=args.fps,
                       size=_pixels(args.size), progress=args.progress)
    except CorruptDatasetError as err:
        return _refuse(str(err))
    except AnimationError as err:
        return _refuse(f"{args.run}: {err}")
    except OSError as err:  # ffmpeg or Pillow failed while writing: a WriteError, naming the file
        print(f"granpipe: error: {err}", file=sys.stderr)
        return 1
    print(f"wrote {path} in {time.perf_counter() - start:.1f} s")
    return 0


def _occupation_rows(occ) -> list[dict]:
    """Per Gamma: the levels' time fractions and residence times with their 95 %
    intervals, the mean level and the switch rate (levels with no time omitted)."""
    rows = []
    for gamma in occ["Gamma"].values:
        point = occ.sel(Gamma=gamma).squeeze(("phi", "N", "f"))
        levels = []
        for level in point["level"].values:
            at = point.sel(level=level)
            if not float(at["occupation"]) > 0.0:
                continue
            levels.append({name: float(at[name]) for name in (
                "occupation", "occupation_low", "occupation_high", "residence_time", "residence_time_low",
                "residence_time_high", "residence_time_lower_bound")} | {"level": int(level)})
        rows.append({"Gamma": float(gamma), "runs": int(point["runs"]), "mean_level": float(point["mean_level"]),
                     "mean_level_low": float(point["mean_level_low"]),
                     "mean_level_high": float(point["mean_level_high"]),
                     "switch_rate_per_1000_periods": float(point["switch_rate"]),
                     "no_switch": bool(point["no_switch"]), "levels": levels})
    return rows


def _occupation_table(rows: list[dict]) -> str:
    lines = ["Gamma  runs  mean n [95 %]        switches/1000 T  level: time fraction [95 %], mean residence "
             "[95 %] (periods)"]
    for row in rows:
        parts = []
        for lv in row["levels"]:
            if row["no_switch"] or not lv["residence_time"] < float("inf"):   # no exit from it seen
                residence = f"> {lv['residence_time_lower_bound']:.0f}"
            else:
                residence = f"{lv['residence_time']:.0f} [{lv['residence_time_low']:.0f}, {lv['residence_time_high']:.0f}]"
            parts.append(f"n={lv['level']}: {100 * lv['occupation']:.0f}% [{100 * lv['occupation_low']:.0f}, "
                         f"{100 * lv['occupation_high']:.0f}], {residence}")
        mean = f"{row['mean_level']:.2f} [{row['mean_level_low']:.2f}, {row['mean_level_high']:.2f}]"
        lines.append(f"{row['Gamma']:5g}  {row['runs']:4d}  {mean:18s}  "
                     f"{row['switch_rate_per_1000_periods']:15.2f}  " + "; ".join(parts))
    return "\n".join(lines)


def _snapshot_rows(occ) -> list[dict]:
    """Per Gamma and snapshot period: the runs' fraction in each level with its 95 %
    Wilson interval, against the level's occupation with its bootstrap interval; the
    total-variation distance of the snapshot to the occupation and what as many draws
    from the occupation itself reach (granpipe.analysis.occupation.snapshot_distance)."""
    from granpipe.analysis.states import wilson_interval

    rows = []
    for gamma in occ["Gamma"].values:
        point = occ.sel(Gamma=gamma).squeeze(("phi", "N", "f"))
        resolved = float(point["occupation"].sum())
        levels = [int(lv) for lv in point["level"].values if float(point["occupation"].sel(level=lv)) > 0.0
                  or (point["snapshot_fraction"].sel(level=lv) > 0.0).any()]
        long_run = {lv: {name: float(point[name].sel(level=lv)) / resolved for name in
                         ("occupation", "occupation_low", "occupation_high")} for lv in levels}
        snapshots = []
        for period in point["snapshot_period"].values:
            at = point.sel(snapshot_period=period)
            runs = int(at["snapshot_runs"])
            fractions = {}
            for lv in levels:
                p = float(at["snapshot_fraction"].sel(level=lv))
                low, high = wilson_interval(round(p * runs), runs) if runs else (float("nan"),) * 2
                fractions[lv] = {"fraction": p, "low": low, "high": high}
            snapshots.append({"period": int(period), "runs": runs, "levels": fractions,
                              "distance": float(at["snapshot_distance"])})
        rows.append({"Gamma": float(gamma), "runs": int(point["runs"]), "occupation": long_run,
                     "noise": float(point["snapshot_noise"]), "snapshots": snapshots})
    return rows


def _snapshot_table(rows: list[dict]) -> str:
    lines = ["Snapshots against the occupation: fraction of the resolved runs in each level [95 % Wilson]; "
             "the occupation over the resolved time [95 % bootstrap]; TV distance (noise: what as many "
             "draws from the occupation reach)"]
    def cell(p, low, high):
        return f"{100 * p:3.0f}% [{100 * low:.0f}, {100 * high:.0f}]"
    for row in rows:
        lines.append(f"Gamma {row['Gamma']:g}, {row['runs']} runs, noise {row['noise']:.2f}")
        for snap in row["snapshots"]:
            parts = [f"n={lv}: " + cell(c["fraction"], c["low"], c["high"]) for lv, c in snap["levels"].items()]
            lines.append(f"  period {snap['period']:6d} ({snap['runs']:3d} resolved)  TV {snap['distance']:.2f}  "
                         + "; ".join(parts))
        parts = [f"n={lv}: " + cell(c["occupation"], c["occupation_low"], c["occupation_high"])
                 for lv, c in row["occupation"].items()]
        lines.append("  occupation                       " + "; ".join(parts))
    return "\n".join(lines)


def _onset_rows(occ) -> list[dict]:
    """Onset Gamma of each level n >= 1 (where its occupation first exceeds n - 1's) per N,
    with its 95 % bootstrap interval; levels that never do are left out."""
    rows = []
    for n_grains in occ["N"].values:
        at = occ.sel(N=n_grains).squeeze(("phi", "f"))
        for level in range(1, int(n_grains) + 1):
            onset = float(at["onset_Gamma"].sel(level=level))
            if onset == onset:
                rows.append({"N": int(n_grains), "level": level, "onset_Gamma": onset,
                             "low": float(at["onset_Gamma_low"].sel(level=level)),
                             "high": float(at["onset_Gamma_high"].sel(level=level))})
    return rows


def _onset_table(rows: list[dict]) -> str:
    if not rows:
        return "onset Gamma: none within the grid (give two or more Gamma)"
    def onset(r):
        if r["onset_Gamma"] == float("-inf"):
            return "below the grid"
        return f"{r['onset_Gamma']:.1f} [{r['low']:.1f}, {r['high']:.1f}]"
    return "onset Gamma (occupation of n first above n - 1's) [95 %]: " + "; ".join(
        f"N={r['N']} n={r['level']}: {onset(r)}" for r in rows)


def _cmd_occupation(args: argparse.Namespace) -> int:
    from granpipe.datasets import write_netcdf
    from granpipe.longruns import occupation_of_points
    from granpipe.resources import check_memory

    scene = _load_scene(args)
    gammas = [_scene_gamma(scene, g) for g in args.gammas]
    check_memory(scene, _memory_limit(args))
    output = None if args.output is None else _check_output(args.output)
    report = (lambda line: print(line, file=sys.stderr)) if args.progress else None
    occ = occupation_of_points(scene, gammas, args.replicas, args.seed, progress=report,
                               snapshot_periods=args.snapshot_periods)
    if output is not None:
        write_netcdf(occ, output)
    rows = _occupation_rows(occ)
    if args.json:
        extra = {"snapshots": _snapshot_rows(occ)} if args.snapshots else {}
        print(json.dumps({"points": rows, "onsets": _onset_rows(occ), **extra}, indent=2))
        return 0
    print(_occupation_table(rows))
    print(_onset_table(_onset_rows(occ)))
    if args.snapshots:
        print(_snapshot_table(_snapshot_rows(occ)))
    return 0


def _cmd_hysteresis(args: argparse.Namespace) -> int:
    from granpipe.datasets import write_netcdf
    from granpipe.longruns import hysteresis_of_dwells

    scene = _load_scene(args)
    output = None if args.output is None else _check_output(args.output)
    report = (lambda line: print(line, file=sys.stderr)) if args.progress else None
    loops = hysteresis_of_dwells(scene, args.gammas, args.dwells, args.sweeps, args.seed, progress=report,
                                 memory_limit_bytes=_memory_limit(args))
    if output is not None:
        write_netcdf(loops, output)
    rows = _hysteresis_rows(loops)
    print(json.dumps(rows, indent=2) if args.json else _hysteresis_table(rows))
    return 0


def _hysteresis_rows(loops) -> list[dict]:
    """Per dwell and sweep: the up and down branches' n per Gamma, each level's loop width
    and the loop's area [Gamma] (granpipe.analysis.occupation.loop_widths)."""
    rows = []
    for dwell in loops["continuation_dwell"].values:
        for k in loops["sweep_start"].values:
            at = loops.sel(continuation_dwell=dwell, sweep_start=k).squeeze(("phi", "N", "f"))
            width = at["loop_width"]
            rows.append({"dwell_periods": int(dwell), "sweep_start": int(k),
                         "Gamma": [float(g) for g in at["Gamma"].values],
                         "up": [float(v) for v in at["branch_n_resonant"].sel(direction="up").values],
                         "down": [float(v) for v in at["branch_n_resonant"].sel(direction="down").values],
                         "loop_width": {int(lv): float(width.sel(level=lv)) for lv in width["level"].values
                                        if lv > 0 and float(width.sel(level=lv)) == float(width.sel(level=lv))},
                         "loop_area": float(at["loop_area"])})
    return rows


def _hysteresis_table(rows: list[dict]) -> str:
    def branch(values):
        return " ".join("-" if v != v else f"{v:.0f}" for v in values)
    lines = []
    for row in rows:
        widths = ", ".join(f"n={lv}: {w:g}" for lv, w in row["loop_width"].items()) or "none"
        lines.append(f"dwell {row['dwell_periods']} periods, sweep {row['sweep_start']}: loop width [Gamma] "
                     f"{widths}; area {row['loop_area']:.1f}")
        lines.append(f"  Gamma {row['Gamma'][0]:g} .. {row['Gamma'][-1]:g}")
        lines.append(f"  up    {branch(row['up'])}")
        lines.append(f"  down  {branch(row['down'])}")
    return "\n".join(lines)


def _scene_gamma(scene, gamma):
    """Gamma as the scene checks it (its range and type), so a bad value is refused by name."""
    return scene.replace(drive={"Gamma": gamma, "amplitude_m": None}).drive.Gamma


def _cmd_parameters(args: argparse.Namespace) -> int:
    from granpipe.scene import parameter_table

    rows = parameter_table()
    width = max(len(name) for name, _, _ in rows)
    for name, default, allowed in rows:
        print(f"{name:<{width}}  {json.dumps(default):>12}  {allowed}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="granpipe", description=__doc__.split("\n")[0])
    parser.add_argument("--version", action="version", version=f"granpipe {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)

    def integration_options(p: argparse.ArgumentParser) -> None:
        p.add_argument("--integrator", help="verlet or event (scene default if omitted)")
        p.add_argument("--dt", type=_scalar, help="fixed step of verlet [s]")
        p.add_argument("--contact-steps", type=_scalar, help="steps per contact duration of event")
        p.add_argument("--eta-sep", type=_scalar, help="energy restitution of a contact (scene default if omitted)")

    def chain_options(p: argparse.ArgumentParser) -> None:
        """The scene file and the chain of the long-run commands (Gamma is theirs to sweep)."""
        p.add_argument("--scene", help="scene YAML file (command-line options override it)")
        p.add_argument("--n", type=_scalar, help="number of grains N")
        p.add_argument("--phi", type=_scalar, help="filling fraction phi = N d / L")
        p.add_argument("--f", type=_scalar, help="drive frequency [Hz]")

    sim = sub.add_parser("simulate", help="simulate one scene and write a netCDF file")
    sim.add_argument("--scene", help="scene YAML file (command-line options override it)")
    sim.add_argument("--continue-from", metavar="RUN.nc",
                     help="continue this run (a run file, or FILE::NAME for a run of a study's batch file, "
                          "e.g. results/runs/f50_N5_phi0.5/b002.nc::G20_r3) from its final state; the scene is its own (with no transient and "
                          "no trajectory unless given), the options override what a continued run may change "
                          "(the drive's Gamma, --periods, --transient, --trajectory, --contact-steps, --eta-sep); "
                          "periods count from the continued run's start")
    sim.add_argument("--scene-of", metavar="RUN",
                     help="simulate again the scene of this run, its start included (a run file, or FILE::NAME "
                          "for a replica of a study's batch file): with --trajectory FIRST:LAST, the replica "
                          "with a trajectory window")
    sim.add_argument("--n", type=_scalar, help="number of grains N")
    sim.add_argument("--phi", type=_scalar, help="filling fraction phi = N d / L")
    sim.add_argument("--f", type=_scalar, help="drive frequency [Hz]")
    sim.add_argument("--gamma", type=_scalar, help="dimensionless acceleration Gamma")
    sim.add_argument("--periods", type=_scalar, help="number of drive periods")
    sim.add_argument("--transient", type=_scalar, help="periods before episodes and impacts are recorded")
    sim.add_argument("--trajectory", action="append", metavar="FIRST:LAST",
                     help="record x, v in periods [FIRST, LAST) (repeatable)")
    integration_options(sim)
    sim.add_argument("--progress", action=argparse.BooleanOptionalAction, default=None,
                     help="progress bar on stderr (default: when stderr is a terminal)")
    sim.add_argument("--memory-limit-mb", type=_scalar,
                     help="refuse a scene whose arrays need more [MB] (default: $GRANPIPE_MEMORY_LIMIT_MB, "
                          "else half the available memory)")
    sim.add_argument("-o", "--output", required=True, help="output netCDF path")
    sim.set_defaults(func=_cmd_simulate)

    col = sub.add_parser("collide", help="one collision against its closed form")
    col.add_argument("--partner", choices=("wall", "grain"), default="wall")
    col.add_argument("--speed", type=_scalar, default=1.0, help="approach speed [m/s]")
    col.add_argument("--wall-speed", type=_scalar, default=0.0, help="wall speed towards the grain [m/s]")
    integration_options(col)
    col.add_argument("--max-overlap-fraction", type=_scalar,
                     help="overlap [of d] past which a run stops (scene default 0.05); a faster collision needs more")
    col.add_argument("--json", action="store_true", help="print JSON instead of a table")
    col.set_defaults(func=_cmd_collide)

    summ = sub.add_parser("summarize", help="print a run's states: periods, n, mode, E_t / E_1, impact "
                                            "phases and switches")
    summ.add_argument("run", help="run netCDF file (from granpipe simulate), or a study's batch file "
                                  "with a selection (--run, --gamma, --replica)")
    _selection_options(summ)
    summ.add_argument("--window", metavar="START:END",
                      help="analysis window [START, END) periods (default: the run's second half, from "
                           "the first period with recorded impacts)")
    summ.add_argument("--energy-window", metavar="START:END",
                      help="energy window [START, END) periods (default: the run's last tenth)")
    summ.add_argument("--json", action="store_true", help="print JSON instead of a table")
    summ.set_defaults(func=_cmd_summarize)

    ani = sub.add_parser("animate", help="render a run's trajectory window as MP4 or GIF")
    ani.add_argument("run", help="run netCDF file with a trajectory window (granpipe simulate --trajectory), "
                                 "or a study's batch file with a selection (--run, --gamma, --replica)")
    _selection_options(ani)
    ani.add_argument("-o", "--output", required=True, help="output .mp4 (ffmpeg) or .gif (Pillow)")
    ani.add_argument("--window", metavar="FIRST:LAST",
                     help="periods to show, inside a recorded trajectory window (default: the last one)")
    ani.add_argument("--speed", type=_scalar, default=1.0,
                     help="drive periods per second of video, in [0.001, 1000] (default 1)")
    ani.add_argument("--fps", type=_scalar, default=30,
                     help="frames per second, in [1, 120]; at most 50 for GIF (default 30)")
    ani.add_argument("--size", default="960x540", metavar="WIDTHxHEIGHT",
                     help="frame size in pixels, each even, in [160, 3840] (default 960x540)")
    ani.add_argument("--progress", action=argparse.BooleanOptionalAction, default=None,
                     help="progress bar on stderr (default: when stderr is a terminal)")
    ani.set_defaults(func=_cmd_animate)

    occ = sub.add_parser("occupation", help="long runs of many starts at each Gamma: the time in each "
                                            "resonance level, residence times and switch rates")
    chain_options(occ)
    occ.add_argument("--gamma", dest="gammas", type=_scalar, nargs="+", required=True, metavar="GAMMA",
                     help="one or more Gamma")
    occ.add_argument("--periods", type=_scalar, help="periods of each run (the states hop after 10^2-10^4)")
    occ.add_argument("--replicas", type=_scalar, default=4,
                     help="runs a Gamma: replica 0 the paper's start, the others seeded random starts (default 4)")
    occ.add_argument("--seed", type=_scalar, default=20261216, help="seed of the random starts")
    occ.add_argument("--snapshot-periods", type=_scalar, nargs="+", metavar="PERIOD",
                     help="periods at which the runs' levels are counted against the occupation, each in "
                          "[1, periods] (default 500 1000 2000 4000; NaN past the runs' end)")
    integration_options(occ)
    occ.add_argument("--progress", action=argparse.BooleanOptionalAction, default=False,
                     help="a line on stderr per finished run")
    occ.add_argument("--memory-limit-mb", type=_scalar, help="as for simulate")
    occ.add_argument("--json", action="store_true", help="print JSON instead of a table")
    occ.add_argument("--snapshots", action="store_true",
                     help="also print the runs' levels at each snapshot period against the occupation")
    occ.add_argument("-o", "--output", help="also write the occupation Dataset (netCDF)")
    occ.set_defaults(func=_cmd_occupation, gamma=None, transient=None, trajectory=None, scene_of=None)

    hys = sub.add_parser("hysteresis", help="continuation sweeps up and down in Gamma at several dwells "
                                            "(periods a step): each level's loop width against the dwell")
    chain_options(hys)
    hys.add_argument("--gamma", dest="gammas", type=_scalar, nargs="+", required=True, metavar="GAMMA",
                     help="the sweep's Gammas, ascending (two or more)")
    hys.add_argument("--dwell", dest="dwells", type=_scalar, nargs="+", required=True, metavar="PERIODS",
                     help="periods a step, each at least 200 (100 to settle, then analysed)")
    hys.add_argument("--sweeps", type=_scalar, default=1,
                     help="sweeps a dwell and direction: sweep k from replica k's start, 0 the paper's (default 1)")
    hys.add_argument("--seed", type=_scalar, default=20261216, help="seed of the random starts")
    integration_options(hys)
    hys.add_argument("--progress", action=argparse.BooleanOptionalAction, default=False,
                     help="a line on stderr per step")
    hys.add_argument("--memory-limit-mb", type=_scalar, help="as for simulate, for a step of the longest dwell")
    hys.add_argument("--json", action="store_true", help="print JSON instead of a table")
    hys.add_argument("-o", "--output", help="also write the loops' Dataset (netCDF)")
    hys.set_defaults(func=_cmd_hysteresis, gamma=None, periods=None, transient=None, trajectory=None,
                     scene_of=None)

    par = sub.add_parser("parameters", help="every scene parameter: default and allowed values")
    par.set_defaults(func=_cmd_parameters)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    # SIGTERM's default action kills at once, leaving a half-written temporary
    # file (tests/test_nothing_lost.py); turn it, and SIGINT, into an exception.
    with interrupts.handled():
        try:
            status = _run_command(args)
        except interrupts.Interrupted as exc:
            return _report_interrupted(exc)
        except BaseException:
            # an interrupt swallowed where it landed can leave a library's state
            # broken; whatever that raises next is the interrupt's doing
            if (exc := interrupts.pending()) is not None:
                return _report_interrupted(exc)
            raise
        if status != 0 and (exc := interrupts.pending()) is not None:
            return _report_interrupted(exc)
        return status


def _run_command(args) -> int:
    from granpipe.scene import SceneError
    from granpipe.simulate import SimulationError

    try:
        return args.func(args)
    except (SceneError, UsageError) as err:   # ResourceError is a SceneError
        print(f"granpipe: error: {err}", file=sys.stderr)
        return 2
    except SimulationError as err:
        print(f"granpipe: error: {err}", file=sys.stderr)
        return 1
    except OSError as err:   # writing the output failed after the run (disk full, ...)
        print(f"granpipe: error: {err}; no output written", file=sys.stderr)
        return 1


def run() -> NoReturn:
    """The ``granpipe`` command (and ``python -m granpipe.cli``): :func:`main`'s
    status as the exit status; after an interrupt, without Python's finalization
    (:func:`granpipe.interrupts.leave_now`). :func:`main` itself only returns."""
    status = main()
    if status in interrupts.EXIT_STATUSES:
        interrupts.leave_now(status)
    sys.exit(status)


def _report_interrupted(exc: interrupts.Interrupted) -> int:
    name = signal.Signals(exc.signum).name
    print(f"granpipe: interrupted by {name}; no output written", file=sys.stderr)
    return exc.exit_status


if __name__ == "__main__":
    run()
