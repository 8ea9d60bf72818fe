"""The project's config files as the workflow reads them, for the workflow tests."""

from __future__ import annotations

from pathlib import Path

import yaml

REPO = Path(__file__).resolve().parents[1]


def config_file(name: str) -> dict:
    """config/<name>, alone."""
    return yaml.safe_load((REPO / "config" / name).read_text())


def merged_config(*names: str) -> dict:
    """Config files merged key by key, later over earlier, as Snakemake merges --configfile."""
    def merge(into, extra):
        for k, v in extra.items():
            if isinstance(v, dict) and isinstance(into.get(k), dict):
                merge(into[k], v)
            else:
                into[k] = v
    config: dict = {}
    for name in names:
        merge(config, config_file(name))
    return config
