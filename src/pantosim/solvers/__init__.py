"""Time integrators of the assembled system. Each solver module offers
``run(system, integrator, *, progress=None) -> History``; a new solver is a new module
registered here.
"""

from __future__ import annotations

from . import direct, modal

SOLVERS = {direct.NAME: direct, modal.NAME: modal}


def get_solver(name: str):
    """The solver module called ``name``."""
    try:
        return SOLVERS[name]
    except KeyError:
        raise ValueError(f"unknown solver {name!r}; available: {', '.join(SOLVERS)}") from None
