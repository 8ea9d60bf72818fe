"""A content-addressed store of results: a run is computed once per recipe.

A run is a pure function of its recipe: the scene (every parameter, the
start included), the state it continues from (if any) and the code that
computes it. :func:`recipe_key` is the SHA-256 of those; the result lives at
``<root>/<kind>/<key[:2]>/<key>.nc``. A workflow job that must produce a batch
of results looks each one up first and computes only the missing ones
(:func:`fetch_or_make`), so that a job rerun because one of its points
changed recomputes only that point.

Entries are written atomically (granpipe.datasets.write_netcdf), so a killed
job leaves none half-made; an entry that cannot be read back is made again.
An entry is placed at its destination by a hard link where the file system
allows it (no second copy), else by a copy. Nothing is ever removed from the
store by granpipe; it is a cache, safe to delete as a whole.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
from pathlib import Path
from typing import Callable

from granpipe.tempfiles import temporary_path


def recipe_key(recipe: dict) -> str:
    """SHA-256 (hex) of a JSON-serialisable recipe, key order ignored."""
    text = json.dumps(recipe, sort_keys=True, separators=(",", ":"), allow_nan=True)
    return hashlib.sha256(text.encode()).hexdigest()


def entry_path(root: str | Path, kind: str, key: str) -> Path:
    return Path(root) / kind / key[:2] / f"{key}.nc"


def place(source: Path, destination: Path) -> None:
    """Put ``source`` at ``destination`` (replacing it): a hard link, else a copy, atomically."""
    destination.parent.mkdir(parents=True, exist_ok=True)
    tmp = temporary_path(destination)
    try:
        try:
            os.link(source, tmp)
        except OSError:
            shutil.copyfile(source, tmp)
        os.replace(tmp, destination)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def fetch_or_make(root: str | Path, kind: str, recipe: dict, destination: str | Path,
                  make: Callable[[Path], None], readable: Callable[[Path], bool]) -> bool:
    """Place the stored result of ``recipe`` at ``destination``, making it first if needed.

    ``make(path)`` writes the result to ``path`` (atomically); ``readable(path)``
    says whether a stored entry is intact. Returns True if the result was made,
    False if it came from the store.
    """
    entry = entry_path(root, kind, recipe_key(recipe))
    made = False
    if not (entry.exists() and readable(entry)):
        entry.parent.mkdir(parents=True, exist_ok=True)
        make(entry)
        made = True
    place(entry, Path(destination))
    return made
