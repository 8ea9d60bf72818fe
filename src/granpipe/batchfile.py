"""A batch of runs (or of their summaries) as one dataset with a ``run`` dimension.

A study's runs are members of an ensemble, so they live in one file per
batch, not one file per run (STYLE habit 9): per-file costs (an HDF5 header,
a chunk and a checksum per variable, an open) are paid once per batch.

Layout of a batch dataset (:func:`pack`):

====================  ==============  =========================================
name                  dims            meaning
====================  ==============  =========================================
run                   (run)           the run's name in its batch (G20_r3)
Gamma, phi, N, f,     (run)           where the run sits in the study (the
replica, ...                          ``index`` given to :func:`pack`)
run_meta              (run)           JSON: the run's global attributes (its
                                      scene among them) and which variables
                                      it holds
<variable>            (run, ...)      a variable whose dims have the same
                                      size and coordinates in every run
<variable>            (<dim>, ...)    a ragged one (impacts, episodes, a
                                      continued run's periods): the runs'
                                      rows one after the other
<dim>_per_run         (run)           rows of the ragged dim <dim> each run
                                      holds (CF's contiguous ragged array)
====================  ==============  =========================================

:func:`unpack` gives back each run as the Dataset it was, values
bit-for-bit. :func:`open_run` reads a run from a file by reference,
``path::name``, loading each batch file once (:func:`load_batch`).
A batch packed with ``impacts="records"`` (every runs file of the
workflow: nothing it runs reads impact rows, granpipe.batch) stores each run's
per-period impact records (impact_count as the smallest integer type that
holds it, the largest impact's phase and force) and not its per-impact rows:
those variables (dim ``impact``) are absent from its runs, which say so in
their attribute :data:`IMPACT_ROWS_ATTR`, as the file does in its own. The
occupation study's 576 runs of 20,000 periods: 887 MB, 1.54 MB a run, with
rows; 543 MB, 0.94 MB a run, with records (the rest is per-period energies).

Checkpoints (:func:`save_checkpoint`) keep a job's finished runs while the
job goes on, in a format that costs a millisecond, so a killed job loses
only its unfinished runs.
"""

from __future__ import annotations

import json
import os
import shutil
import sys
import zlib
from collections import OrderedDict
from collections.abc import Mapping
from pathlib import Path
from typing import Iterable

import numpy as np
import xarray as xr

from granpipe import __version__
from granpipe.datasets import netcdf_attr
from granpipe.tempfiles import atomic
from granpipe.variables import REGISTRY, Contents, cf_attrs

RUN_DIM = "run"
REFERENCE_SEPARATOR = "::"
META = "run_meta"
RUN_ATTRS = {
    RUN_DIM: {"units": "1", "long_name": "run name in its batch"},
    META: {"units": "1", "long_name": "the run's attributes and variables (JSON)"},
}


def _per_run(dim: str) -> str:
    return f"{dim}_per_run"


def _jsonable(value):
    if isinstance(value, np.ndarray):
        return [_jsonable(v) for v in value.tolist()]
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    return value


def _attr_json(value):
    """An attribute as netCDF would give it back (granpipe.datasets.netcdf_attr), as JSON."""
    return _jsonable(netcdf_attr(value))


def _plain_values(values: np.ndarray) -> np.ndarray:
    """Text as numpy str (netCDF reads it back as objects), everything else as is."""
    values = np.asarray(values)
    if values.dtype.kind in "OSU":
        return np.asarray(values, dtype=str)
    return values


def _same(a: np.ndarray, b: np.ndarray) -> bool:
    return a.shape == b.shape and bool(np.all(_plain_values(a) == _plain_values(b)))


def _shared_dims(runs: list[xr.Dataset | Contents]) -> set[str]:
    """Dims of the same size and coordinates in every run: stacked along ``run``."""
    dims = set().union(*(ds.sizes for ds in runs))
    shared = set()
    for dim in dims:
        if not all(dim in ds.sizes and ds.sizes[dim] == runs[0].sizes[dim] for ds in runs):
            continue
        first = runs[0].variables[dim].values if dim in runs[0].coords else None
        if first is not None and not all(
                dim in ds.coords and _same(ds.variables[dim].values, first) for ds in runs):
            continue
        shared.add(dim)
    return shared


def _filler(template: xr.Variable, shape: tuple[int, ...]) -> np.ndarray:
    kind = template.dtype.kind
    if kind == "f" or kind == "c":
        return np.full(shape, np.nan, dtype=template.dtype)
    if kind in "OSU":
        return np.full(shape, "", dtype=str)
    return np.zeros(shape, dtype=template.dtype)


DERIVED_FROM_IMPACTS = ("impact", "impact_period", "impact_phase", "impact_count", "largest_impact_phase",
                        "largest_impact_force")
"""What a run's impacts (wall, time, force) determine (granpipe.simulate.impact_records):
not stored, made again when the run is read, bit for bit."""


def _impact_inputs(ds: xr.Dataset) -> dict | None:
    if not {"impact_time", "impact_wall", "impact_force", "period"} <= set(ds.variables) \
            or "derived_period_s" not in ds.attrs or ds.sizes["period"] == 0:
        return None
    counts = ds.variables.get("impact_count")
    transient = int(np.argmax(counts.values[:, 0] >= 0)) if counts is not None else 0
    if counts is not None and not (counts.values[:, 0] >= 0).any():
        transient = ds.sizes["period"]
    return {"period_s": float(ds.attrs["derived_period_s"]), "first_period": int(ds.variables["period"].values[0]),
            "periods": int(ds.sizes["period"]), "transient_periods": transient}


def _derived(ds: xr.Dataset, inputs: Mapping) -> dict[str, np.ndarray]:
    from granpipe.simulate import impact_records

    out = impact_records(ds.variables["impact_wall"].values, ds.variables["impact_time"].values,
                         ds.variables["impact_force"].values, **inputs)
    out["impact"] = np.arange(ds.sizes["impact"])
    return out


IMPACT_STORAGE = ("rows", "records")
"""How :func:`pack` stores a run's impacts: "rows", every impact (the per-period
records remade from them on reading); "records", the per-period records alone."""
IMPACT_ROWS_ATTR = "impact_rows"
IMPACT_ROWS_NOTE = ("not stored: the batch file keeps the per-period impact records alone "
                    "(granpipe.batchfile, impacts='records')")


def _smallest_int(values: np.ndarray) -> np.ndarray:
    """Integers in the smallest signed type that holds them (unpack restores the type)."""
    if values.size == 0:
        return values.astype(np.int8)
    low, high = int(values.min()), int(values.max())
    for kind in (np.int8, np.int16, np.int32):
        info = np.iinfo(kind)
        if info.min <= low and high <= info.max:
            return values.astype(kind)
    return values


def _without_impact_rows(ds: xr.Dataset) -> tuple[xr.Dataset, None]:
    """The run with its per-period records and without its per-impact rows (dim ``impact``)."""
    rows = [name for name, var in ds.variables.items() if "impact" in var.dims]
    if not rows:
        return ds, None
    kept = ds.drop_vars(rows)
    kept.attrs = {**ds.attrs, IMPACT_ROWS_ATTR: f"{', '.join(sorted(rows))} {IMPACT_ROWS_NOTE}"}
    return kept, None


def _compact(ds: xr.Dataset) -> tuple[xr.Dataset, dict | None]:
    """The run without what its impacts determine, where remaking it gives the
    same bits (checked here), and what is needed to remake it."""
    inputs = _impact_inputs(ds)
    if inputs is None:
        return ds, None
    remade = _derived(ds, inputs)
    names = [n for n in DERIVED_FROM_IMPACTS if n in ds.variables and remade[n].dtype == ds.variables[n].dtype
             and remade[n].shape == ds.variables[n].shape
             and np.array_equal(remade[n], ds.variables[n].values, equal_nan=remade[n].dtype.kind == "f")]
    if not names:
        return ds, None
    attrs = {n: {k: _jsonable(v) for k, v in ds.variables[n].attrs.items()} for n in names}
    coords = [n for n in names if n in ds.coords]
    return ds.drop_vars(names), {**inputs, "names": names, "attrs": attrs, "coords": coords}


def pack(runs: Mapping[str, xr.Dataset | Contents], index: Mapping[str, Mapping[str, object]],
         title: str, impacts: str = "rows") -> xr.Dataset:
    """One dataset of the ``runs`` ({name: Dataset}), with ``index`` ({name:
    {field: value}}, the same fields for every run) as coordinates along ``run``;
    ``impacts``: how their impacts are stored (:data:`IMPACT_STORAGE`)."""
    names = list(runs)
    if not names:
        raise ValueError("a batch needs at least one run")
    if impacts not in IMPACT_STORAGE:
        raise ValueError(f"impacts = {impacts!r}: not one of {', '.join(IMPACT_STORAGE)}")
    compact = [(_compact if impacts == "rows" else _without_impact_rows)(runs[name]) for name in names]
    members = [ds for ds, _ in compact]
    shared = _shared_dims(members)
    templates: dict[str, xr.Variable] = {}
    for ds in members:
        for name, var in ds.variables.items():
            templates.setdefault(name, var)
    ragged_dims = sorted({d for var in templates.values() for d in var.dims if d not in shared})
    variables: dict[str, xr.Variable] = {}
    for name, template in templates.items():
        if name in shared:
            variables[name] = xr.Variable((name,), _plain_values(template.values), attrs=template.attrs)
            continue
        ragged = [d for d in template.dims if d not in shared]
        if len(ragged) > 1:
            raise ValueError(f"variable {name!r}: more than one dim ({', '.join(ragged)}) differs between runs")
        parts = []
        for ds in members:
            if name in ds.variables:
                parts.append(_plain_values(ds.variables[name].values))
            else:
                shape = tuple(ds.sizes.get(d, 0) for d in template.dims)
                parts.append(_filler(template, shape))
        if ragged:
            axis = template.dims.index(ragged[0])
            variables[name] = xr.Variable(template.dims, np.concatenate(parts, axis=axis), attrs=template.attrs)
        else:
            variables[name] = xr.Variable((RUN_DIM,) + template.dims, np.stack(parts), attrs=template.attrs)
    for dim in ragged_dims:
        variables[_per_run(dim)] = xr.Variable(
            (RUN_DIM,), np.array([ds.sizes.get(dim, 0) for ds in members], dtype=np.int64),
            attrs={"units": "1", "long_name": f"rows of {dim} each run holds", "sample_dimension": dim})
    meta = [json.dumps({"attrs": {k: _attr_json(v) for k, v in ds.attrs.items()},
                        "variables": sorted(ds.data_vars), "coords": sorted(ds.coords), "derived": derived},
                       sort_keys=True, allow_nan=True) for ds, derived in compact]
    variables[META] = xr.Variable((RUN_DIM,), np.array(meta, dtype=str), attrs=RUN_ATTRS[META])
    file_attrs = {}
    if impacts == "records":
        file_attrs[IMPACT_ROWS_ATTR] = IMPACT_ROWS_NOTE
        _narrow(variables, "impact_count")
    coords = {RUN_DIM: xr.Variable((RUN_DIM,), np.array(names, dtype=str), attrs=RUN_ATTRS[RUN_DIM])}
    fields = list(index[names[0]])
    for field in fields:
        coords[field] = xr.Variable((RUN_DIM,), np.array([index[n][field] for n in names]),
                                    attrs={"long_name": f"{field} of the run"})
    coord_names = set(coords) | {n for n in variables if any(n in ds.coords for ds in members)}
    data = {n: v for n, v in variables.items() if n not in coord_names}
    coords.update({n: v for n, v in variables.items() if n in coord_names})
    return xr.Dataset(data, coords=coords, attrs={
        "Conventions": "CF-1.10", "granpipe_version": __version__, "title": title,
        "granpipe_batch": "runs in one dataset along 'run' (granpipe.batchfile)",
        "ragged_dims": " ".join(ragged_dims), **file_attrs})


STORED_AS = "granpipe_stored_as"
"""Attribute of a batch variable kept in a narrower type: the run's own type, restored on reading."""


def _narrow(variables: dict[str, xr.Variable], name: str) -> None:
    var = variables.get(name)
    if var is None or var.dtype.kind != "i":
        return
    narrow = _smallest_int(var.values)
    if narrow.dtype != var.dtype:
        variables[name] = xr.Variable(var.dims, narrow, attrs={**var.attrs, STORED_AS: var.dtype.str})


def _restored(var: xr.Variable, values: np.ndarray) -> tuple[np.ndarray, dict]:
    """Values in the run's own type and the variable's attributes without :data:`STORED_AS`."""
    if STORED_AS not in var.attrs:
        return values, var.attrs
    attrs = {k: v for k, v in var.attrs.items() if k != STORED_AS}
    return values.astype(np.dtype(str(var.attrs[STORED_AS]))), attrs


def run_names(batch: xr.Dataset) -> list[str]:
    return [str(name) for name in batch.variables[RUN_DIM].values]


def _offsets(batch: xr.Dataset) -> dict[str, np.ndarray]:
    dims = str(batch.attrs.get("ragged_dims", "")).split()
    return {d: np.concatenate([[0], np.cumsum(batch.variables[_per_run(d)].values)]) for d in dims}


def unpack(batch: xr.Dataset, name: str, variables: Iterable[str] | None = None) -> xr.Dataset:
    """The run ``name`` of a packed batch, as it was before :func:`pack`
    (``variables``: only those, with the coordinates they need)."""
    names = run_names(batch)
    if name not in names:
        raise KeyError(f"no run {name!r} in the batch (it holds {', '.join(names[:5])}"
                       f"{', ...' if len(names) > 5 else ''})")
    return _unpack_at(batch, names.index(name), _offsets(batch), variables)


def unpack_all(batch: xr.Dataset, variables: Iterable[str] | None = None) -> dict[str, xr.Dataset]:
    """Every run of a batch, {name: Dataset}, in order."""
    offsets = _offsets(batch)
    return {name: _unpack_at(batch, i, offsets, variables) for i, name in enumerate(run_names(batch))}


def _unpack_at(batch: xr.Dataset, i: int, offsets: Mapping[str, np.ndarray],
               wanted: Iterable[str] | None) -> xr.Dataset:
    meta = json.loads(str(batch.variables[META].values[i]))
    data_names = meta["variables"] if wanted is None else [n for n in meta["variables"] if n in set(wanted)]

    def piece(name: str) -> xr.Variable:
        var = batch.variables[name]
        if var.dims and var.dims[0] == RUN_DIM:
            values, attrs = _restored(var, _plain_values(var.values[i]))
            return xr.Variable(var.dims[1:], values, attrs=attrs)
        ragged = [d for d in var.dims if d in offsets]
        values = var.values
        if ragged:
            axis = var.dims.index(ragged[0])
            start, end = offsets[ragged[0]][i], offsets[ragged[0]][i + 1]
            values = values[(slice(None),) * axis + (slice(start, end),)]
        values, attrs = _restored(var, _plain_values(values))
        return xr.Variable(var.dims, values, attrs=attrs)

    data = {name: piece(name) for name in data_names}
    needed = {d for v in data.values() for d in v.dims}
    coords = {name: piece(name) for name in meta["coords"]
              if wanted is None or set(batch.variables[name].dims) - {RUN_DIM} <= needed}
    derived = meta.get("derived")
    if derived and (wanted is None or set(derived["names"]) & set(wanted)):
        inputs = xr.Dataset({n: piece(n) for n in ("impact_wall", "impact_time", "impact_force")})
        remade = _derived(inputs, {k: derived[k] for k in ("period_s", "first_period", "periods",
                                                           "transient_periods")})
        dims = {"impact": ("impact",), "impact_period": ("impact",), "impact_phase": ("impact",)}
        for name in derived["names"]:
            if wanted is not None and name not in wanted and name != "impact":
                continue
            var = xr.Variable(dims.get(name, ("period", "wall")), remade[name], attrs=derived["attrs"][name])
            (coords if name in derived["coords"] else data)[name] = var
    return xr.Dataset(data, coords=coords, attrs=meta["attrs"])


class RunView(Mapping):
    """One run of a loaded batch, read only, each variable made when it is
    asked for (an xarray Variable: ``.values``, ``int()``, ``float()``) and
    the run's ``attrs``: what an aggregation over thousands of runs reads,
    at a few microseconds a variable where a Dataset costs milliseconds.
    Variables that :func:`pack` left to be remade are not offered."""

    def __init__(self, batch: xr.Dataset, i: int, offsets: Mapping[str, np.ndarray], meta: dict):
        self._batch, self._i, self._offsets = batch, i, offsets
        self._names = [n for n in meta["variables"] + meta["coords"]]
        self.attrs = meta["attrs"]

    def __getitem__(self, name: str) -> xr.Variable:
        if name not in self._names:
            raise KeyError(name)
        var = self._batch.variables[name]
        if var.dims and var.dims[0] == RUN_DIM:
            values, _ = _restored(var, _plain_values(var.values[self._i]))
            return xr.Variable(var.dims[1:], values, fastpath=True)
        ragged = [d for d in var.dims if d in self._offsets]
        values = var.values
        if ragged:
            axis = var.dims.index(ragged[0])
            start, end = self._offsets[ragged[0]][self._i], self._offsets[ragged[0]][self._i + 1]
            values = values[(slice(None),) * axis + (slice(start, end),)]
        values, _ = _restored(var, _plain_values(values))
        return xr.Variable(var.dims, values, fastpath=True)

    def __iter__(self):
        return iter(self._names)

    def __len__(self) -> int:
        return len(self._names)


def run_views(batch: xr.Dataset) -> list[RunView]:
    """Every run of a loaded batch as a :class:`RunView`, in order."""
    offsets = _offsets(batch)
    return [RunView(batch, i, offsets, json.loads(str(meta))) for i, meta in enumerate(batch.variables[META].values)]


def open_run_views(refs: Iterable[str | Path]) -> list[RunView]:
    """The runs of ``refs`` (``file::name``) as views, in order, each file read once."""
    refs = [split_reference(ref) for ref in refs]
    by_file: dict[Path, dict[str, RunView]] = {}
    for path, _ in refs:
        if path not in by_file:
            batch = load_batch(path)
            by_file[path] = dict(zip(run_names(batch), run_views(batch)))
    return [by_file[path][name] for path, name in refs]


def reference(path: str | Path, name: str) -> str:
    return f"{path}{REFERENCE_SEPARATOR}{name}"


def split_reference(ref: str | Path) -> tuple[Path, str | None]:
    """(file, run name) of ``file.nc::name``; (file, None) for a plain path."""
    text = str(ref)
    if REFERENCE_SEPARATOR in text:
        path, name = text.rsplit(REFERENCE_SEPARATOR, 1)
        return Path(path), name
    return Path(text), None


_LOADED: "OrderedDict[tuple, xr.Dataset]" = OrderedDict()
_LOADED_MAX = 4


def load_batch(path: str | Path) -> xr.Dataset:
    """A batch file, loaded and its checksums verified (granpipe.datasets.open_dataset),
    once per version of the file: reading many of its runs costs one read."""
    from granpipe.datasets import open_dataset

    stat = os.stat(path)
    key = (str(Path(path).resolve()), stat.st_mtime_ns, stat.st_size)
    if key in _LOADED:
        _LOADED.move_to_end(key)
        return _LOADED[key]
    ds = open_dataset(path)
    if RUN_DIM not in ds.dims:
        from granpipe.datasets import CorruptDatasetError
        raise CorruptDatasetError(f"{path}: not a batch of runs (no '{RUN_DIM}' dimension)", path)
    _LOADED[key] = ds
    while len(_LOADED) > _LOADED_MAX:
        _LOADED.popitem(last=False)
    return ds


def open_run(path: str | Path, name: str, variables: Iterable[str] | None = None) -> xr.Dataset:
    return unpack(load_batch(path), name, variables)


def open_runs(refs: Iterable[str | Path], variables: Iterable[str] | None = None) -> list[xr.Dataset]:
    """The runs of ``refs`` (``file::name``), in order, each file read once."""
    refs = [split_reference(ref) for ref in refs]
    by_file: dict[Path, dict[str, xr.Dataset]] = {}
    for path, _ in refs:
        if path not in by_file:
            by_file[path] = unpack_all(load_batch(path), variables)
    return [by_file[path][name] for path, name in refs]


def select(batch: xr.Dataset, **where: float) -> str:
    """The name of the one run whose index fields equal ``where`` (e.g. Gamma=20, replica=3)."""
    mask = np.ones(batch.sizes[RUN_DIM], dtype=bool)
    for field, value in where.items():
        if field not in batch.coords or batch[field].dims != (RUN_DIM,):
            raise KeyError(f"the batch has no field {field!r} (it has "
                           f"{', '.join(n for n in batch.coords if batch[n].dims == (RUN_DIM,))})")
        mask &= np.isclose(batch[field].values.astype(float), float(value), rtol=0, atol=1e-9)
    found = [name for name, hit in zip(run_names(batch), mask) if hit]
    if len(found) != 1:
        shown = ", ".join(f"{k} = {v:g}" for k, v in where.items())
        raise KeyError(f"{len(found)} runs of the batch match {shown}" +
                       (f": {', '.join(found)}" if found else ""))
    return found[0]


# --- checkpoints: a job's finished runs while the job goes on -------------------

def _part_header(ds: xr.Dataset | Contents) -> tuple[list[np.ndarray], dict]:
    """The arrays of ``ds`` in its variables' order and their header: per variable its
    name, dims, dtype and shape in columns, and its attributes only where they are
    not the registry's (a run and its summary hold ~120 variables: a header of a
    dict per variable took as long to encode as the data to write)."""
    arrays, header = [], {"attrs": {k: _attr_json(v) for k, v in ds.attrs.items()}, "names": [], "dims": [],
                          "dtypes": [], "shapes": [], "coords": [], "attrs_of": {}}
    for name, var in ds.variables.items():
        values = _plain_values(np.asarray(var.values))      # tobytes() writes C order
        arrays.append(values)
        header["names"].append(name)
        header["dims"].append(list(var.dims))
        header["dtypes"].append(values.dtype.str)
        header["shapes"].append(list(values.shape))
        if not (name in REGISTRY and var.attrs == cf_attrs(name)):
            header["attrs_of"][name] = {k: _jsonable(v) for k, v in var.attrs.items()}
    header["coords"] = [name for name in header["names"] if name in ds.coords]
    return arrays, header


def _part_contents(payload: bytes, offset: int, header: dict) -> tuple[Contents, int]:
    """The part that :func:`_part_header` wrote from ``offset`` of the payload, and the offset after it."""
    variables = {}
    for name, dims, dtype, shape in zip(header["names"], header["dims"], header["dtypes"], header["shapes"]):
        dtype = np.dtype(dtype)
        count = int(np.prod(shape))
        values = np.frombuffer(payload, dtype=dtype, count=count, offset=offset).reshape(shape).copy()
        offset += count * dtype.itemsize
        attrs = header["attrs_of"][name] if name in header["attrs_of"] else cf_attrs(name)
        variables[name] = xr.Variable(tuple(dims), values, attrs=attrs)
    return Contents(variables, header["coords"], header["attrs"]), offset


CHECKPOINT_MAGIC = b"GRANPIPE-CHECKPOINT-2\n"


def save_checkpoint(folder: str | Path, key: str, parts: Mapping[str, xr.Dataset | Contents]) -> Path:
    """Keep ``parts`` ({"run": ds, "summary": ds}) of the run ``key`` in ``folder``, atomically.

    One file: a JSON header (each part's variables, dims, dtypes, shapes and
    attributes, a CRC-32 of the data) and the arrays' raw bytes after it, in
    the header's order. Not .npz: zip's per-member cost made a checkpoint cost
    30 ms for a run of 0.4 s (benchmarks/bench_overhead.py); this costs ~1.5 ms.
    """
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    chunks, headers, crc = [], {}, 0
    for part, ds in parts.items():
        arrays, headers[part] = _part_header(ds)
        for values in arrays:
            chunk = values.tobytes()
            crc = zlib.crc32(chunk, crc)
            chunks.append(chunk)
    header = json.dumps({"parts": headers, "crc32": crc}, allow_nan=True).encode()
    path = folder / f"{key}.ckpt"
    # not flushed to disk: after a crash a torn checkpoint fails its CRC and its run is made again
    with atomic(path, durable=False) as tmp, open(tmp, "wb") as file:
        file.write(CHECKPOINT_MAGIC + len(header).to_bytes(8, "little") + header)
        file.writelines(chunks)
    return path


def _read_checkpoint(path: Path) -> dict[str, Contents]:
    raw = path.read_bytes()
    if not raw.startswith(CHECKPOINT_MAGIC):
        raise ValueError("not a granpipe checkpoint of this version")
    at = len(CHECKPOINT_MAGIC)
    length = int.from_bytes(raw[at:at + 8], "little")
    header = json.loads(raw[at + 8:at + 8 + length])
    payload = raw[at + 8 + length:]
    if zlib.crc32(payload) != header["crc32"]:
        raise ValueError("its data do not match their CRC-32")
    parts, offset = {}, 0
    for part, part_header in header["parts"].items():
        parts[part], offset = _part_contents(payload, offset, part_header)
    if offset != len(payload):
        raise ValueError(f"its header accounts for {offset} bytes of data, the file holds {len(payload)}")
    return parts


def load_checkpoints(folder: str | Path) -> dict[str, dict[str, Contents]]:
    """{key: {part: Contents}} of every sound checkpoint in ``folder`` (a damaged one is skipped:
    its run is simulated again)."""
    found = {}
    for path in sorted(Path(folder).glob("*.ckpt")) if Path(folder).is_dir() else []:
        try:
            found[path.stem] = _read_checkpoint(path)
        except (OSError, ValueError, KeyError, TypeError) as err:
            print(f"granpipe: checkpoint {path} is damaged ({err}): its run is made again", file=sys.stderr)
    return found


def remove_checkpoints(folder: str | Path) -> None:
    shutil.rmtree(folder, ignore_errors=True)


__all__ = ["IMPACT_ROWS_ATTR", "IMPACT_STORAGE", "RUN_DIM", "RunView", "load_batch", "load_checkpoints",
           "open_run", "open_run_views", "open_runs", "pack", "reference", "run_views",
           "remove_checkpoints", "run_names", "save_checkpoint", "select", "split_reference", "unpack",
           "unpack_all"]
