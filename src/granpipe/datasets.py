"""Atomic netCDF I/O with checksums (the variables themselves: granpipe.variables).

:func:`write_netcdf` writes through a temporary file and a
rename, so an interrupted run never leaves a half-written file;
:func:`open_dataset` refuses a truncated or corrupt one with a clear error
(per-chunk checksums, :data:`CHECKSUM`, and a digest of the rest), and
:func:`open_rule_input` also removes it so that the workflow rebuilds it.
"""

from __future__ import annotations

import hashlib
import json
from datetime import datetime, timezone
from pathlib import Path

import numpy as np
import xarray as xr

from granpipe import __version__, interrupts
from granpipe.tempfiles import atomic


def netcdf_attr(value):
    """An attribute as netCDF stores it and gives it back: bools as 0/1, None as 'none'."""
    if isinstance(value, bool):
        return int(value)
    if value is None:
        return "none"
    return value


COMPRESSION = {"zlib": True, "complevel": 1, "shuffle": True}
"""netCDF4 encoding of every data variable. Level 1 because higher levels buy
almost nothing: on the full run's largest file (Gamma = 20, N = 5, 1e6
trajectory samples and 1.3e4 episodes) levels 1 / 2 / 4 / 6 give 9.89 / 9.88 /
9.76 / 9.76 MB against 25.2 MB uncompressed, written in 0.25 / 0.28 / 0.28 /
0.31 s against 0.04 s; an N = 10 run of 9.5e4 episodes shrinks from 7.0 to
5.1 MB at level 1 (0.11 s against 0.03 s). Shuffle groups the bytes of the
floats by significance, which is what zlib can compress."""

TEXT = {"dtype": "S1"}
"""netCDF4 encoding of every text array: characters (a fixed-width char array,
UTF-8, read back as the same strings), not HDF5 variable-length strings, whose
bytes sit in a heap that no filter compresses or checksums. A batch's run_meta
(each run's attributes as JSON, its scene among them) took ~4.5 kB a run in
each of a batch's files, and takes ~0.45 kB (8 runs at N = 5: 36 -> 3.6 kB)."""

CHECKSUM = {"fletcher32": True}
"""HDF5's per-chunk Fletcher-32 checksum on every chunked variable, coordinates
included (they are stored in chunks for it): the library verifies a chunk
when it reads it, so a damaged chunk fails :func:`open_dataset`'s load.
A scalar variable, and a small array (:data:`SMALL_BYTES`), sit outside any
chunk, where no filter applies; :data:`DIGEST_ATTRIBUTE` covers those and the
global attributes."""

SMALL_BYTES = 16384
"""Arrays up to this size (but text, and empty ones) are stored contiguous,
outside any chunk: a chunked HDF5 variable costs ~3 kB of chunk index and
header however small, and a batch's summaries are ~80 small arrays (a value or
a few per run). Without a chunk they have no chunk checksum: the digest covers
them. A summaries file of 8 runs at N = 5: 296 -> 116 kB, its runs file
827 -> 753 kB."""

DIGEST_ATTRIBUTE = "granpipe_sha256"
"""Global attribute: SHA-256 of the variables stored outside chunks, the
scalars (most of a summary: a flipped byte in E_t went unnoticed) and the
small arrays (:data:`SMALL_BYTES`), which no chunk checksum covers, and of the
global attributes (the scene's JSON among them; HDF5 checksums the header that
holds them as well). Checked by :func:`open_dataset` where present; which
arrays it covers the file itself says (those stored contiguous), so a file
written before small arrays were, whose arrays are all chunked, reads as before."""


def _plain(value):
    """An attribute or scalar as the same Python value before writing and after reading."""
    if isinstance(value, np.ndarray):
        return [_plain(v) for v in value.tolist()] if value.ndim else _plain(value.item())
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    return value


def _array_digest(values: np.ndarray) -> str:
    """SHA-256 of an array's dtype, shape and bytes, every NaN as numpy's own (reading
    gives that one for the fill value, where arithmetic may have left another)."""
    if values.dtype.kind in "fc":
        values = np.where(np.isnan(values), np.nan, values).astype(values.dtype)
    digest = hashlib.sha256(f"{values.dtype.str}{values.shape}".encode())
    digest.update(np.ascontiguousarray(values).tobytes())
    return digest.hexdigest()


def content_digest(ds: xr.Dataset, arrays=()) -> str:
    """SHA-256 of the global attributes (but the digest), the scalar variables of ds
    and the arrays named in ``arrays`` (those stored outside chunks).

    Not the variables' own attributes: decoding moves some of them (_FillValue,
    a time's units) into the encoding, so they are not the same before writing
    and after reading, and a false alarm would have a good file rebuilt."""
    content = {
        "attrs": {k: _plain(v) for k, v in ds.attrs.items() if k != DIGEST_ATTRIBUTE},
        "scalars": {name: _plain(var.values) for name, var in ds.variables.items() if var.ndim == 0},
    }
    if arrays:
        content["arrays"] = {name: _array_digest(ds.variables[name].values) for name in sorted(arrays)}
    text = json.dumps(content, sort_keys=True, default=repr, allow_nan=True)
    return hashlib.sha256(text.encode()).hexdigest()


def write_netcdf(ds: xr.Dataset, path: str | Path) -> Path:
    """Write atomically: a temporary file in the target folder, then a rename.
    Every data variable and every text array is compressed (:data:`COMPRESSION`,
    :data:`TEXT`); every variable carries chunk checksums (:data:`CHECKSUM`),
    and the file a digest of the rest (:data:`DIGEST_ATTRIBUTE`)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    ds = ds.copy()
    ds.attrs = {k: netcdf_attr(v) for k, v in ds.attrs.items()}
    stamp = datetime.now(timezone.utc).isoformat(timespec="seconds")
    history = ds.attrs.get("history", "")
    ds.attrs["history"] = (history + "\n" if history else "") + f"{stamp} written by granpipe {__version__}"
    small = [name for name, var in ds.variables.items() if _is_small(var)]
    ds.attrs[DIGEST_ATTRIBUTE] = content_digest(ds, small)
    encoding = {name: {"contiguous": True} if name in small else
                {**CHECKSUM, **(COMPRESSION if name in ds.data_vars or _is_text(var) else {}),
                 **(TEXT if _is_text(var) else {})}
                for name, var in ds.variables.items() if var.ndim}
    with atomic(path, errors=(OSError, RuntimeError)) as tmp:   # netCDF: "HDF error" for a full disk
        with interrupts.deferred():   # a signal inside xarray's locks would leave one held
            store = _DefineThenWrite.open(str(tmp), mode="w", format="NETCDF4")
            try:
                ds.dump_to_store(store, encoding=encoding)
            finally:
                store.close()
    return path


class _DefineThenWrite(xr.backends.NetCDF4DataStore):
    """xarray's netCDF4 store (its encoding, its attributes), defining every
    variable before it writes any: ``to_netcdf`` writes each one as it defines
    it, and the file's time grows with the variables, not the bytes. A
    summaries file of 16 runs (82 variables) took 81 ms and takes 48, its runs
    file 53 and 37; what reads back is what xarray's own order writes, values,
    attributes and encodings (tests/test_batchfile.py)."""

    def set_variables(self, variables, check_encoding_set, writer, unlimited_dims=None):
        defined = [self.prepare_variable(name, var, name in check_encoding_set, unlimited_dims=unlimited_dims)
                   for name, var in variables.items()]
        for target, source in defined:
            writer.add(source, target)


def _is_text(var: xr.Variable) -> bool:
    return var.dtype.kind == "U" or (var.dtype.kind == "O" and all(isinstance(v, str) for v in var.values.flat))


def _is_small(var: xr.Variable) -> bool:
    """Stored contiguous (:data:`SMALL_BYTES`); not an empty array, whose zero-length
    dimension netCDF makes unlimited, which needs chunks."""
    return var.ndim > 0 and 0 < var.size and var.dtype.itemsize * var.size <= SMALL_BYTES and not _is_text(var)


def _unchunked_arrays(ds: xr.Dataset) -> list[str]:
    """The arrays of a read file stored outside chunks (the digest's, :func:`write_netcdf`)."""
    return [name for name, var in ds.variables.items() if var.ndim and var.encoding.get("contiguous")]


class CorruptDatasetError(OSError):
    """A file under results/ is truncated, damaged or not a granpipe netCDF (``path``)."""

    def __init__(self, message: str, path: str | Path | None = None):
        super().__init__(message)
        self.path = None if path is None else Path(path)


def open_dataset(path: str | Path) -> xr.Dataset:
    """Load a granpipe netCDF fully into memory, or fail clearly if it is damaged.

    Loading reads every chunk, so the HDF5 library checks every chunk's
    checksum (a header-only open checks none); the digest of attributes and
    scalars is checked after. Files written before the checksums have none,
    and are read as before. ``file.nc::name`` is the run ``name`` of a batch
    file (granpipe.batchfile), the file read once however many of its runs
    are asked for."""
    from granpipe import batchfile

    path, name = batchfile.split_reference(path)
    if name is not None:
        return batchfile.open_run(path, name)
    try:
        with interrupts.deferred(), xr.open_dataset(path, engine="netcdf4") as ds:
            ds = ds.load()
    except FileNotFoundError:
        raise
    except Exception as err:  # netCDF4 raises OSError, RuntimeError or ValueError on damage
        raise CorruptDatasetError(f"{path}: not a readable netCDF file ({err})", path) from None
    if "granpipe_version" not in ds.attrs:
        raise CorruptDatasetError(f"{path}: not written by granpipe (no granpipe_version attribute)", path)
    recorded = ds.attrs.get(DIGEST_ATTRIBUTE)
    if recorded is not None and recorded != content_digest(ds, _unchunked_arrays(ds)):
        raise CorruptDatasetError(f"{path}: damaged: its attributes or scalar variables do not match "
                                  f"their checksum ({DIGEST_ATTRIBUTE})", path)
    return _numpy_text(ds)


def _numpy_text(ds: xr.Dataset) -> xr.Dataset:
    """Text arrays as numpy str, as they were written (xarray reads :data:`TEXT`'s
    characters as Python objects, variable-length strings as numpy str)."""
    indexed = {}
    for name, var in ds.variables.items():
        if var.ndim and var.dtype.kind == "O" and _is_text(var):
            if name in ds.indexes:   # an index is replaced, not written into
                indexed[name] = xr.Variable(var.dims, var.values.astype(str), attrs=var.attrs)
            else:
                var.values = var.values.astype(str)
    return ds.assign_coords(indexed) if indexed else ds


def job_output_of(path: str | Path) -> Path:
    """The file that the workflow job that made ``path`` (a file, or a run in
    a batch file, ``file::name``) declared as its output."""
    from granpipe.batchfile import split_reference

    return split_reference(path)[0]


def open_rule_input(path: str | Path) -> xr.Dataset:
    """:func:`open_dataset` for a workflow rule's input, itself another job's
    output: a damaged file is removed (so that the next ``snakemake`` run
    rebuilds it) and the error names it."""
    return open_rule_inputs([path])[0]


def open_rule_inputs(paths, views: bool = False) -> list:
    """:func:`open_rule_input` of many paths or runs (``file::name``), each
    file read once; ``views``: runs as granpipe.batchfile.RunView, for
    aggregations over thousands of them."""
    from granpipe import batchfile

    paths = list(paths)
    try:
        if views:
            return batchfile.open_run_views(paths)
        if all(batchfile.split_reference(p)[1] is not None for p in paths):
            return batchfile.open_runs(paths)
        return [open_dataset(p) for p in paths]
    except CorruptDatasetError as err:
        if err.path is None:
            raise
        damaged = err.path
        damaged.unlink(missing_ok=True)
        raise CorruptDatasetError(f"{err}; removed {damaged}: the next snakemake run rebuilds it", damaged) from None
