"""Wording shared by figure titles and report captions."""

from __future__ import annotations


def plural(count: int, noun: str, many: str | None = None) -> str:
    """'1 replica', '2 replicas' (``many``: an irregular plural)."""
    count = int(count)
    return f"{count} {noun if count == 1 else many or noun + 's'}"
