"""What the netCDF checksums cost: writing and reading one run file with and
without them, in this process, fastest of several repeats.

The file is Fig. 4's run (N = 5, phi = 0.5, f = 50 Hz, Gamma = 20, 1000
periods, episodes, trajectory over periods 995-1000). Variants: the earlier
encoding (zlib on data variables, coordinates as they are), plus HDF5's
fletcher32 on every variable, plus the digest of scalars and attributes (what
:func:`granpipe.datasets.write_netcdf` writes). Reading is
:func:`granpipe.datasets.open_dataset` (every chunk read, checksums verified).

    python benchmarks/bench_checksums.py [--interval 1e-4] [--repeats 5]
"""

import argparse
import os
import tempfile
import time
from pathlib import Path

from granpipe import datasets
from granpipe.datasets import COMPRESSION, open_dataset, write_netcdf
from granpipe.scene import Scene
from granpipe.simulate import simulate


def write_earlier(ds, path: Path) -> None:
    """The encoding before the checksums."""
    ds = ds.copy()
    ds.attrs = {k: datasets.netcdf_attr(v) for k, v in ds.attrs.items()}
    ds.to_netcdf(path, engine="netcdf4", format="NETCDF4",
                 encoding={name: dict(COMPRESSION) for name in ds.data_vars})


def write_fletcher_only(ds, path: Path) -> None:
    ds = ds.copy()
    ds.attrs = {k: datasets.netcdf_attr(v) for k, v in ds.attrs.items()}
    encoding = {name: {**datasets.CHECKSUM, **(COMPRESSION if name in ds.data_vars else {})}
                for name, var in ds.variables.items() if var.ndim}
    ds.to_netcdf(path, engine="netcdf4", format="NETCDF4", encoding=encoding)


def fastest(action, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        action()
        times.append(time.perf_counter() - start)
    return min(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--interval", type=float, default=1.0e-4, help="trajectory interval [s]")
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    scene = Scene().replace(drive={"Gamma": 20.0}, integration={"periods": 1000},
                            observables={"episodes": True, "trajectory_windows": [[995, 1000]],
                                         "trajectory_interval_s": args.interval})
    ds = simulate(scene, progress=False)
    print(f"run: {ds.sizes.get('time', 0)} trajectory samples, {ds.sizes.get('episode', 0)} episodes, "
          f"{ds.nbytes / 1e6:.1f} MB in memory")
    with tempfile.TemporaryDirectory() as folder:
        variants = {"earlier (zlib)": write_earlier, "+ fletcher32": write_fletcher_only,
                    "+ fletcher32 + digest (write_netcdf)": write_netcdf}
        results = {}
        for name, write in variants.items():
            path = Path(folder) / f"{len(results)}.nc"
            w = fastest(lambda: write(ds, path), args.repeats)
            r = fastest(lambda: open_dataset(path), args.repeats)
            results[name] = (w, r, os.path.getsize(path))
        base_w, base_r, _ = results["earlier (zlib)"]
        for name, (w, r, size) in results.items():
            print(f"{name:<38} write {w * 1e3:7.1f} ms ({w / base_w:5.2f}x)  "
                  f"read {r * 1e3:7.1f} ms ({r / base_r:5.2f}x)  {size / 1e6:6.2f} MB")


if __name__ == "__main__":
    main()
