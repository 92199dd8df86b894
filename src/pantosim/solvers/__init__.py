"""Time integrators of the assembled system.

A solver module offers ``NAME`` and a ``Stepper(system, integrator)`` class with:

- ``static_rise(dofs, weights, forces)``: the static rise (m) of the contact surface at points
  (S, N, 4) under forces (S, N) at the same points, per sample, from the solver's own model;
- ``start(chunk)``: the static equilibrium at the chunk's single step (step 0), as outputs;
- ``advance(chunk)``: integrate the chunk's steps, returning ``ChunkOutputs``; raises
  ``SimulationDiverged`` with the time and place;
- ``get_state()`` / ``set_state(state)``: a deep copy of everything that carries over between
  steps, and its restoration (rollback);
- ``support_max``: the running maxima of the support displacements (m), and ``info`` (dict).

A new solver is a new module registered here.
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
