"""Simulate one batch of points (granpipe.simulate): one run netCDF per point."""

import sys
from pathlib import Path

from granpipe.datasets import write_netcdf
from granpipe.joblog import log_to
from granpipe.scene import Scene
from granpipe.simulate import simulate

log_to(snakemake.log[0])

folder = Path(snakemake.output[0])
for name, scene in snakemake.params.scenes.items():
    ds = simulate(Scene.from_dict(scene), progress=False)
    write_netcdf(ds, folder / name)
    print(f"{name}: {ds.attrs['wall_clock_s']:.2f} s in the kernel", file=sys.stderr)
