"""The public entry point: ``simulate(case) -> Result``."""

from __future__ import annotations

import time
from collections.abc import Callable

from .case import Case
from .integrators import from_case
from .results import Result, make_result
from .solvers import get_solver
from .system import build_system


def simulate(case: Case, *, solver: str | None = None,
             progress: Callable[[int, int], None] | None = None) -> Result:
    """Run ``case`` and return its Result.

    ``solver`` overrides ``case.run.solver`` ("direct" or "modal"). ``progress(done, total)``
    is called during the run with step counts.
    """
    started = time.perf_counter()
    system = build_system(case)
    name = solver or case.run.solver
    module = get_solver(name)
    report = None if progress is None else (lambda done: progress(done, system.n_steps))
    history = module.run(system, from_case(case.run), progress=report)
    wall = time.perf_counter() - started
    return make_result(system, history, solver=name, wall_time=wall, extra_run=history.info)
