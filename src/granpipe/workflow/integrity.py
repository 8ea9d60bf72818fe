"""Is a result file whole? A check cheap enough to run on every file of a DAG.

An HDF5 file (netCDF4 is HDF5) opens with a superblock that records where
the file ends; HDF5 itself refuses a file shorter than that ("truncated
file"). :func:`damage` reads those first bytes and the file's size: about
40 us for a run file, against about 9 ms for opening it with netCDF4 (which
reads every variable's header), so that the workflow can check every result
on every call (the full study has about 2000 files: 0.1 s against 20 s). It finds what a crash or a cut copy leaves: an empty or
truncated file, or one that is not HDF5. Corruption inside the data is left
to the checksums that :func:`granpipe.datasets.open_dataset` verifies when a
rule reads the file.

Superblock layouts (HDF5 file format specification, "Superblock"):
version 0 and 1 hold the end-of-file address at byte 24 + 2 O (version 1: 28 +
2 O), versions 2 and 3 at 12 + 2 O, O the "size of offsets" (byte 13 in
versions 0 and 1, byte 9 in 2 and 3); every address is relative to the base
address, the first address field, little-endian.
"""

from __future__ import annotations

import os
from pathlib import Path

HDF5_SIGNATURE = b"\x89HDF\r\n\x1a\n"
_BASE_ADDRESS_AT = {0: 24, 1: 28, 2: 12, 3: 12}
"""Superblock version -> offset of the base address (the first address field)."""
_SIZE_OF_OFFSETS_AT = {0: 13, 1: 13, 2: 9, 3: 9}


def damage(path: str | Path) -> str | None:
    """Why the HDF5 file at path is not whole, or None if it is."""
    try:
        size = os.stat(path).st_size
        with open(path, "rb") as file:
            head = file.read(64)
    except OSError as err:
        return f"unreadable ({err.strerror})"
    if not head.startswith(HDF5_SIGNATURE):
        return "not an HDF5 (netCDF4) file" if size else "empty"
    version = head[8] if len(head) > 8 else None
    if version not in _BASE_ADDRESS_AT or len(head) <= _SIZE_OF_OFFSETS_AT[version]:
        return "its HDF5 superblock is cut off or of an unknown version"
    width = head[_SIZE_OF_OFFSETS_AT[version]]
    at = _BASE_ADDRESS_AT[version]
    if width not in (2, 4, 8, 16) or len(head) < at + 3 * width:
        return "its HDF5 superblock is cut off or damaged"
    base = int.from_bytes(head[at:at + width], "little")
    end = int.from_bytes(head[at + 2 * width:at + 3 * width], "little")
    if size < base + end:
        return f"truncated: {size} of {base + end} bytes"
    return None


def damaged_files(path: str | Path) -> dict[Path, str]:
    """{file: what is wrong} for a netCDF file, or for every one in a folder;
    a path that does not exist holds no damage (its job makes it)."""
    path = Path(path)
    files = sorted(path.glob("*.nc")) if path.is_dir() else [path] if path.suffix == ".nc" else []
    found = {file: damage(file) for file in files if file.exists()}
    return {file: why for file, why in found.items() if why}
