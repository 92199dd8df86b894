"""Time integrators of the assembled system.

A solver is a module with ``NAME`` and a ``Stepper(system, integrator)`` class that fulfils
``base.Stepper``, and one line of the solver table (``plan.SOLVERS``: its module, its memory
and whether it truncates to modes); ``get_solver`` imports it by that line.
"""

from __future__ import annotations

import importlib

from ..plan import SOLVERS


def get_solver(name: str):
    """The solver module called ``name`` (a key of ``plan.SOLVERS``)."""
    try:
        entry = SOLVERS[name]
    except KeyError:
        raise ValueError(f"unknown solver {name!r}; available: {', '.join(SOLVERS)}") from None
    return importlib.import_module(entry.module)
