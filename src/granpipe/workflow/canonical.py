"""The config in one canonical order, so that reruns follow content, not formatting.

Snakemake compares a rule's ``params`` with the ones recorded by its last
run through their text, and a dict's text follows its insertion order: the
same config with its keys in another order (as ``yaml.safe_dump`` writes it)
would rerun every job. :func:`canonicalise` sorts every mapping of the config
by key, recursively and in place, before any rule reads it; lists keep their
order (it means something: windows, grids, steps).
"""

from __future__ import annotations

from typing import Any


def canonical(value: Any) -> Any:
    """``value`` with every mapping in it sorted by key (a new dict), lists in order."""
    if isinstance(value, dict):
        return {name: canonical(value[name]) for name in sorted(value, key=str)}
    if isinstance(value, list):
        return [canonical(item) for item in value]
    return value


def canonicalise(config: dict) -> dict:
    """Sort ``config`` in place (Snakemake's own ``config`` object is kept); returns it."""
    ordered = canonical(config)
    config.clear()
    config.update(ordered)
    return config
