"""The contract every solver's ``Stepper`` fulfils (a solver module also has ``NAME``; see
``pantosim.solvers``). SI units; z up."""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np

from ..system import Chunk
from .history import ChunkOutputs


@runtime_checkable
class Stepper(Protocol):
    """One case's time integration, built as ``Stepper(system, integrator)``."""

    info: dict  # counters and timings of the run, JSON-ready (they join summary.json's run)

    def static_rise(self, dofs: np.ndarray, weights: np.ndarray, forces: np.ndarray) -> np.ndarray:
        """The static rise (m) of the contact surface at points (S, N, 4) under forces (S, N) at the
        same points, per sample, from the solver's own model (its working heights)."""

    def start(self, chunk: Chunk) -> ChunkOutputs:
        """The static equilibrium at the chunk's single step (step 0), as outputs."""

    def advance(self, chunk: Chunk) -> ChunkOutputs:
        """Integrate the chunk's steps; raises SimulationDiverged with the time and place."""

    def get_state(self) -> object:
        """A deep copy of everything that carries over between steps."""

    def set_state(self, state: object) -> None:
        """Restore a state from ``get_state`` (rollback)."""

    @property
    def active_set_solves(self) -> int:
        """Solves of the contact rows' gap system so far, the static start's included: one per
        step with rows, plus one per flip of the active set. Part of the state (rolled back by
        ``set_state``)."""

    @property
    def support_max(self) -> np.ndarray:
        """The running maxima of the support displacements (m), one per support."""
