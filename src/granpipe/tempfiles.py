"""Names of the temporary files that atomic writes rename into place.

Kept apart from :mod:`granpipe.datasets` (which imports xarray) so that the
workflow can find leftovers at parse time without paying that import.
"""

import uuid
from pathlib import Path

TEMPORARY_GLOB = ".*.nc.*.tmp"
"""What a temporary file looks like: one left behind was killed before its
rename (SIGKILL, power loss) and holds nothing to read."""


def temporary_path(path: Path) -> Path:
    """A fresh temporary name beside path, matching :data:`TEMPORARY_GLOB`."""
    return path.parent / f".{path.name}.{uuid.uuid4().hex}.tmp"
