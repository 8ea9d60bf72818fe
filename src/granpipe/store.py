"""Recipe keys: a run is computed once per recipe.

A run is a pure function of its recipe: the scene (every parameter, the
start included), the state it continues from (if any) and the code that
computes it. :func:`recipe_key` is the SHA-256 of those. A workflow job keeps
each run's key beside it in its batch file (granpipe.batch), so that a job
rerun because one of its points changed, or killed half-way, finds the runs
it already has by key and computes only the others.
"""

from __future__ import annotations

import hashlib
import json


def recipe_key(recipe: dict) -> str:
    """SHA-256 (hex) of a JSON-serialisable recipe, key order ignored."""
    text = json.dumps(recipe, sort_keys=True, separators=(",", ":"), allow_nan=True)
    return hashlib.sha256(text.encode()).hexdigest()
