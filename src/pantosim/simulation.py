"""The public entry point: ``simulate(case) -> Result``, a loop over the stepping Simulator."""

from __future__ import annotations

from collections.abc import Callable

from .case import Case
from .results import Result
from .simulator import Simulator


def simulate(case: Case, *, solver: str | None = None,
             progress: Callable[[int, int], None] | None = None) -> Result:
    """Run ``case`` from start to end and return its Result.

    ``solver`` overrides ``case.run.solver`` ("direct" or "modal"). ``progress(done, total)``
    is called during the run with step counts.
    """
    sim = Simulator(case, solver=solver, progress=progress)
    sim.advance()
    return sim.result()
