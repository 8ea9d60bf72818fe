"""Which package sources each stage computes with, as a hash for ``params:``.

Snakemake tracks a rule's own script but not the modules it imports; a hash
of those modules as a param makes an edit rerun the rule (params are a rerun
trigger) while a mere touch, or a checkout that leaves them unchanged, does
not.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

import granpipe

PACKAGE = Path(granpipe.__file__).parent

# What each stage computes with, beyond its own script. Not scene.py (a changed
# default changes the scenes, which are params already) nor variables.py (its
# registry holds names and units, not numbers): editing them reruns nothing.
SIMULATION = ("kernels/*.py", "simulate.py", "physics.py", "restart.py", "stored_state.py")
"""What decides a run's numbers and the state it stores (restart: continued runs)."""
ANALYSIS = ("analysis/*.py", "physics.py")
ACCURACY = ("accuracy.py", "collide.py")


def source_hash(*patterns: str, package: Path = PACKAGE) -> str:
    """SHA-256 of the package sources matching the glob patterns (relative to
    the package folder), names and contents, in a fixed order."""
    digest = hashlib.sha256()
    for pattern in patterns:
        for path in sorted(package.glob(pattern)):
            digest.update(path.relative_to(package).as_posix().encode())
            digest.update(path.read_bytes())
    return digest.hexdigest()


def stage_hashes(package: Path = PACKAGE) -> dict[str, str]:
    """The ``sources`` param of each computing stage."""
    simulation = source_hash(*SIMULATION, package=package)
    return {"simulation": simulation,
            "analysis": source_hash(*ANALYSIS, package=package),
            # the ladder runs simulations: their sources count too
            "accuracy": source_hash(*ACCURACY, package=package) + simulation}


def figure_hash(figure: str, package: Path = PACKAGE) -> str:
    """A figure's own module and the figures' shared helpers."""
    return source_hash("figures/__init__.py", "figures/phase_cells.py", f"figures/{figure}.py", package=package)
