"""Named parameter sets from the literature, stored as TOML data files with their citation.

A new parameter set is a new file in ``pantographs/`` or ``catenaries/``; no code changes.
"""

from __future__ import annotations

import copy
import tomllib
from functools import cache
from importlib import resources

KINDS = ("pantographs", "catenaries")


@cache
def _load_kind(kind: str) -> dict[str, dict]:
    folder = resources.files(__name__).joinpath(kind)
    sets = {}
    for entry in folder.iterdir():
        if entry.name.endswith(".toml"):
            data = tomllib.loads(entry.read_text(encoding="utf-8"))
            sets[data["name"]] = data
    return sets


def names(kind: str) -> list[str]:
    """Sorted names of the presets of one kind ("pantographs" or "catenaries")."""
    return sorted(_load_kind(kind))


def get(kind: str, name: str) -> dict:
    """The preset's data (a fresh copy), including its ``name`` and ``citation``.

    Raises KeyError with the list of valid names when ``name`` is unknown.
    """
    sets = _load_kind(kind)
    if name not in sets:
        raise KeyError(f"unknown preset {name!r}; available: {', '.join(sorted(sets))}")
    return copy.deepcopy(sets[name])


def find(name: str) -> tuple[str, dict]:
    """Look a preset up by name in every kind; returns (kind, data)."""
    for kind in KINDS:
        if name in _load_kind(kind):
            return kind, get(kind, name)
    every = [n for kind in KINDS for n in names(kind)]
    raise KeyError(f"unknown preset {name!r}; available: {', '.join(every)}")

