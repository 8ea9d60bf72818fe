"""Variable registry, CF attributes and atomic netCDF I/O.

Every variable a granpipe dataset may hold is registered here once, with its
dimensions, units and meaning; :func:`make_dataset` checks each variable
against the registry and attaches the CF attributes, so no code sprinkles
metadata by hand. :func:`write_netcdf` writes through a temporary file and a
rename, so an interrupted run never leaves a half-written file;
:func:`open_dataset` refuses a truncated or corrupt one with a clear error.
"""

from __future__ import annotations

import os
import tempfile
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path
from typing import Mapping

import numpy as np
import xarray as xr

from granpipe import __version__


@dataclass(frozen=True)
class Variable:
    dims: tuple[str, ...]
    units: str
    long_name: str
    description: str = ""


REGISTRY: dict[str, Variable] = {}


def register(name: str, dims: tuple[str, ...], units: str, long_name: str, description: str = "") -> None:
    if name in REGISTRY:
        raise ValueError(f"variable {name!r} registered twice")
    REGISTRY[name] = Variable(tuple(dims), units, long_name, description)


# --- coordinates ------------------------------------------------------------
register("grain", ("grain",), "1", "grain index, left to right")
register("wall", ("wall",), "1", "wall (left or right)")
register("period", ("period",), "1", "drive period index (period p spans [p T, (p+1) T))")
register("episode", ("episode",), "1", "contact episode index")
register("impact", ("impact",), "1", "wall-force peak (impact) index")
register("time", ("time",), "s", "time")
for _name, _units, _long in (("Gamma", "1", "dimensionless acceleration A (2 pi f)^2 / g"),
                             ("phi", "1", "filling fraction N d / L"),
                             ("N", "1", "number of grains"),
                             ("f", "Hz", "drive frequency")):
    register(_name, (_name,), _units, _long)

# --- per period ---------------------------------------------------------------
register("energy_start", ("period",), "J", "chain energy at the period's start",
         "kinetic plus elastic energy of the grains and their contacts at t = p T")
register("kinetic_energy", ("period",), "J", "period-averaged kinetic energy")
register("elastic_energy", ("period",), "J", "period-averaged elastic energy",
         "energy stored along the loading curve, (2/5) k delta^(5/2) per contact")
register("wall_work", ("period", "wall"), "J", "work done by each wall on the chain in the period")
register("dissipated_energy", ("period",), "J", "energy dissipated in contacts in the period")
register("impact_count", ("period", "wall"), "1", "number of impacts (wall-force peaks) in the period")
register("largest_impact_phase", ("period", "wall"), "1",
         "phase within the period of the largest wall-force peak",
         "(t f) mod 1 of the largest peak; NaN in a period without an impact")
register("largest_impact_force", ("period", "wall"), "N", "force of the period's largest wall-force peak")

# --- contact episodes -------------------------------------------------------------
register("episode_contact", ("episode",), "1", "contact index",
         "0: left wall with grain 0; i = 1..N-1: grains i-1 and i; N: grain N-1 with the right wall")
register("episode_start", ("episode",), "s", "time the overlap became positive")
register("episode_end", ("episode",), "s", "time the overlap returned to zero")
register("episode_peak_force", ("episode",), "N", "largest contact force in the episode")
register("episode_peak_time", ("episode",), "s", "time of the largest contact force")
register("episode_entry_speed", ("episode",), "m s-1", "approach speed (overlap rate) at the start")
register("episode_exit_speed", ("episode",), "m s-1", "separation speed (minus the overlap rate) at the end")
register("episode_max_overlap", ("episode",), "m", "largest overlap in the episode")

# --- impacts ----------------------------------------------------------------
register("impact_wall", ("impact",), "1", "wall of the impact (0 left, 1 right)")
register("impact_time", ("impact",), "s", "time of the wall-force peak")
register("impact_force", ("impact",), "N", "wall force at the peak")
register("impact_period", ("impact",), "1", "period index of the impact")
register("impact_phase", ("impact",), "1", "phase of the impact within its period, (t f) mod 1")

# --- trajectories -----------------------------------------------------------
register("x", ("time", "grain"), "m", "grain centre position")
register("v", ("time", "grain"), "m s-1", "grain velocity")
register("wall_position", ("time", "wall"), "m", "wall surface position")
register("wall_force", ("time", "wall"), "N", "force between each wall and its neighbouring grain")


def cf_attrs(name: str) -> dict[str, str]:
    var = REGISTRY[name]
    attrs = {"units": var.units, "long_name": var.long_name}
    if var.description:
        attrs["description"] = var.description
    return attrs


def make_dataset(data_vars: Mapping[str, np.ndarray], coords: Mapping[str, np.ndarray],
                 attrs: Mapping[str, object]) -> xr.Dataset:
    """A Dataset whose every variable is registered, has the registered
    dimensions and carries CF attributes."""
    def checked(name: str, values) -> xr.Variable:
        if name not in REGISTRY:
            raise KeyError(f"variable {name!r} is not in the granpipe registry")
        var = REGISTRY[name]
        values = np.asarray(values)
        if values.ndim != len(var.dims):
            raise ValueError(f"variable {name!r} needs dims {var.dims}, got shape {values.shape}")
        return xr.Variable(var.dims, values, attrs=cf_attrs(name))

    ds = xr.Dataset(
        {name: checked(name, values) for name, values in data_vars.items()},
        coords={name: checked(name, values) for name, values in coords.items()},
        attrs={"Conventions": "CF-1.10", "granpipe_version": __version__, **attrs},
    )
    return ds


def _netcdf_attr(value):
    if isinstance(value, bool):
        return int(value)
    if value is None:
        return "none"
    return value


def write_netcdf(ds: xr.Dataset, path: str | Path) -> Path:
    """Write atomically: a temporary file in the target folder, then a rename."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    ds = ds.copy()
    ds.attrs = {k: _netcdf_attr(v) for k, v in ds.attrs.items()}
    stamp = datetime.now(timezone.utc).isoformat(timespec="seconds")
    history = ds.attrs.get("history", "")
    ds.attrs["history"] = (history + "\n" if history else "") + f"{stamp} written by granpipe {__version__}"
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    try:
        ds.to_netcdf(tmp, engine="netcdf4", format="NETCDF4")
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


class CorruptDatasetError(OSError):
    """A file under results/ is truncated or not a granpipe netCDF."""


def open_dataset(path: str | Path) -> xr.Dataset:
    """Load a granpipe netCDF fully into memory, or fail clearly if it is damaged."""
    path = Path(path)
    try:
        with xr.open_dataset(path, engine="netcdf4") as ds:
            ds = ds.load()
    except FileNotFoundError:
        raise
    except Exception as err:  # netCDF4 raises OSError, RuntimeError or ValueError on damage
        raise CorruptDatasetError(f"{path}: not a readable netCDF file ({err}); delete it to rebuild") from None
    if "granpipe_version" not in ds.attrs:
        raise CorruptDatasetError(f"{path}: not written by granpipe (no granpipe_version attribute)")
    return ds
