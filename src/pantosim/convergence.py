"""Whether a run is converged: the case run again with half the element length, half the time
step and (modal solver) twice the mode cut-off, each alone, and every pantograph's statistics
compared with the run's own.

The change of a statistic is (new − old)/old, with old the run's value and new the refined
run's; a refinement passes when every change is within the tolerance. Every run uses the solver
the case itself runs with, so that what changes is the discretisation alone.
"""

from __future__ import annotations

from collections.abc import Callable

from .case import Case, case_from_dict
from .plan import SOLVERS, chosen_solver

COMPARED = ("mean", "std", "max", "min")  # N, over the analysis window, filtered (summary.json)
CUTOFF_FACTOR = 2.0  # the modal solver's refined cut-off, times the case's


def refinements(case: Case, solver: str) -> list[tuple[str, float, float, dict]]:
    """(what, from, to, overrides) of each refinement: every element length halved (a line's
    sections and a portal's stretches too; ``from`` and ``to`` give the first), dt halved, and
    for the modal solver the mode cut-off doubled."""
    lengths = case.catenary.element_lengths()
    first = next(iter(lengths.values()))
    found = [("element_length", first, first / 2, {f"catenary.{key}": value / 2 for key, value in lengths.items()}),
             ("dt", case.run.dt, case.run.dt / 2, {"run.dt": case.run.dt / 2})]
    if SOLVERS[solver].truncated:
        cutoff = case.run.mode_cutoff_hz
        found.append(("mode_cutoff_hz", cutoff, CUTOFF_FACTOR * cutoff,
                      {"run.mode_cutoff_hz": CUTOFF_FACTOR * cutoff}))
    return found


def relative_change(old: float | None, new: float | None) -> float | None:
    """(new − old)/old; 0 if both are 0, None if it is undefined (old 0 and new not, or no value)."""
    if old is None or new is None:
        return None
    if old == 0:
        return 0.0 if new == 0 else None
    return (new - old) / old


def check_convergence(case: Case, *, tolerance: float = 0.01, solver: str | None = None,
                      progress: Callable[[str], None] | None = None) -> dict:
    """Run ``case`` and its refinements; returns {"converged", "tolerance", "solver", "base":
    [statistics per pantograph], "variations": [{"what", "from", "to", "converged",
    "pantographs": [{"name", "mean", "std", "max", "min"}]}]}, the changes as fractions."""
    from .simulator import simulate

    solver = chosen_solver(case, solver)
    quiet = {"output.histories": "none"}  # statistics only: histories are not compared
    data = case.to_toml_dict()

    def statistics(overrides: dict) -> list[dict]:
        return simulate(case_from_dict(data, {**quiet, **overrides}), solver=solver).summary["pantographs"]

    if progress:
        progress("the case as it is")
    base = statistics({})
    variations = []
    for what, old, new, overrides in refinements(case, solver):
        if progress:
            progress(f"{what} {old:g} -> {new:g}")
        refined = statistics(overrides)
        pantographs = [{"name": b["name"], **{key: relative_change(b[key], r[key]) for key in COMPARED}}
                       for b, r in zip(base, refined)]
        passed = all(p[key] is not None and abs(p[key]) <= tolerance for p in pantographs for key in COMPARED)
        variations.append({"what": what, "from": old, "to": new, "converged": passed, "pantographs": pantographs})
    return {"converged": all(v["converged"] for v in variations), "tolerance": tolerance, "solver": solver,
            "base": [{"name": b["name"], **{key: b[key] for key in COMPARED}} for b in base],
            "variations": variations}


def format_check(report: dict) -> str:
    """The changes as a table, a verdict per refinement and one for the run."""
    head = f"{'refinement':<32}{'pantograph':<12}" + "".join(f"{key:>10}" for key in COMPARED) + "  verdict"
    lines = [head, "-" * len(head)]
    for variation in report["variations"]:
        label = f"{variation['what']} {variation['from']:g} -> {variation['to']:g}"
        verdict = "converged" if variation["converged"] else "NOT converged"
        for i, panto in enumerate(variation["pantographs"]):
            cells = "".join("       n/a" if panto[key] is None else f"{100 * panto[key]:>+9.2f}%" for key in COMPARED)
            lines.append(f"{label if i == 0 else '':<32}{panto['name']:<12}{cells}  {verdict if i == 0 else ''}")
    tolerance = 100 * report["tolerance"]
    lines.append(f"changes of the statistics (new − old)/old, {report['solver']} solver; tolerance ±{tolerance:g} %: "
                 + ("the run is converged" if report["converged"] else "the run is NOT converged"))
    return "\n".join(lines)
