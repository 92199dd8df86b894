"""What a case will cost, known before anything is allocated: steps and bytes.

The estimate counts the large arrays each stage holds at its peak (model matrices, modes and
residual flexibility, the histories and the Result built from them), with the copies the
stages make. It is meant to bound the case's own allocations from above; the interpreter and
libraries (a few hundred MB) come on top. Cases above the limits are refused before they
start. The limits are ``PANTOSIM_MAX_STEPS`` (steps) and ``PANTOSIM_MAX_MEMORY_GB`` (GB);
set them in the environment to raise or lower them.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

from .modes import BAND_ENTRIES, DENSE_CUTOFF_LIMIT, DENSE_LIMIT
from .train import case_trajectory, steps_until

CHUNK_STEPS = 16384  # steps per geometry chunk and kernel call (a few MB of geometry)
DEFAULT_MAX_STEPS = 5e7
FLOAT = 8  # bytes
FIXED_BYTES = 16 * 2**20  # Python objects, caches and buffers of any run, however small
SOLVE_BLOCK = 6 * 256  # banded solves take 256 load columns at a time, with their work copies
LIVE_SECTIONS = 3  # sections a modal run steps at once, at most, as budgeted (two pantographs, an overlap)


@dataclass(frozen=True)
class Footprint:
    steps: int
    dofs: int
    modes: int
    parts: dict[str, int]  # bytes, by the case key that drives them

    @property
    def bytes(self) -> int:
        return FIXED_BYTES + sum(self.parts.values())

    @property
    def largest(self) -> str:
        """The key behind the largest share of the memory."""
        return max(self.parts, key=self.parts.get)

    def describe(self) -> str:
        return f"{self.steps:,} steps, {self.dofs:,} DOFs, about {self.bytes / 1e9:.3g} GB"


AUTO_MAX_MODES = 1500  # modes of one bar beyond which "auto" picks the direct solver


def chosen_solver(case, solver: str | None = None) -> str:
    """The solver that runs ``case``: ``solver`` or run.solver, with "auto" resolved. Auto is
    the modal solver, unless one bar (one section, or the whole line given as one piece) needs
    more than AUTO_MAX_MODES modes, or the modal model would not fit in memory where the direct
    one would: the modal set-up grows as n·m in memory and n·m² in time for a bar of n DOFs and
    m modes (both in proportion to its length), the direct solver's as n, at O(n) per step. A
    catenary of wires small enough for one dense eigensolution takes the modal solver whatever
    its modes: its set-up is bounded, and its steps several times cheaper than the direct ones."""
    solver = solver or case.run.solver
    if solver != "auto":
        return solver
    size = case.catenary.size(case.run.mode_cutoff_hz)
    dense = size.get("dense_modes", False) and size["section_dofs"] <= DENSE_CUTOFF_LIMIT  # one dense eigensolution
    if size["section_modes"] > AUTO_MAX_MODES and not dense:
        return "direct"
    max_bytes = limits()[1]
    if footprint(case, "modal").bytes > max_bytes >= footprint(case, "direct").bytes:
        return "direct"
    return "modal"


def footprint(case, solver: str | None = None) -> Footprint:
    """Steps and peak memory of running ``case`` with ``solver`` (default: the case's)."""
    solver = chosen_solver(case, solver)
    size = case.catenary.size(case.run.mode_cutoff_hz)
    steps = steps_until(case_trajectory(case), case.travel[1], case.run.dt)
    n, supports, probes = size["dofs"], size["supports"], len(case.run.probes)
    lumped = [p for p in case.pantographs if p.model == "lumped"]
    rows = sum(len(p.strips) for p in lumped) * (2 if size["sections"] > 1 else 1)  # a row per strip and bar slot
    rows += size.get("fixed_rows", 0)  # and the structure's (droppers)
    forces = len(case.pantographs) - len(lumped)
    pantographs = len(case.pantographs)

    # sparse assembly: 16 entries per element and matrix, as COO (value, row, column) then CSR
    mesh = 3 * 16 * (n // 2) * 3
    if solver == "modal":
        # per distinct bar: its modes and residual flexibility; then the live bars stacked (up to
        # LIVE_SECTIONS of them, none extra for a single bar), at the peak of one bar's eigensolution
        m, n_k, m_k, s_k = size["modes"], size["section_dofs"], size["section_modes"], size["section_supports"]
        distinct = size["distinct_dofs"] / max(n_k, 1)  # distinct bars, counted as the largest
        live = 0 if size["sections"] == 1 else LIVE_SECTIONS
        dense = n_k <= DENSE_LIMIT or (size.get("dense_modes", False) and n_k <= DENSE_CUTOFF_LIMIT)
        eigen = 4 * n_k * n_k if dense else 4 * n_k * m_k + 12 * n_k  # dense eigh, or Lanczos
        band = min(BAND_ENTRIES, n_k * (2 * n_k - 1))  # the residual flexibility's band, at most its cap
        kept = (distinct + live**2) * n_k * m_k + (distinct + live) * band  # the stack is block-diagonal
        mesh += max(eigen, n_k * m_k + band + SOLVE_BLOCK * n_k) + kept
        fixed = (distinct + live**2) * (2 * n_k + m_k) * s_k  # residual and modes at the supports
    else:
        m = 0
        mesh += 40 * n + SOLVE_BLOCK * n  # banded matrices and factors, static solves
        fixed = 2 * n * supports  # the response at the supports
    per_fixed_point = 2 * n + m  # residual (modal) or response (direct) at a probe, and its modes
    # histories: train position and speed and each pantograph's force, and if kept the gap and
    # collector per row and the wire under each moving force; joined once (2×), then the
    # statistics' filtered force, positions and their running maximum, and with the outputs the
    # Result's heads, wires, row forces and time
    output = case.output
    full = output.histories == "full"
    per_step = 2 + pantographs + (2 * rows + forces if full else 0)
    histories = steps * (2 * per_step + 3 * pantographs + (3 * pantographs + rows + 1 if full else 0))
    histories += CHUNK_STEPS * (10 * (rows + forces) + 2 * per_step + 2 * rows)  # a chunk's geometry, loads, outputs
    if size["sections"] > 1 and full and output.keeps("contact_force_by_section"):
        by_section = 2 * pantographs * size["sections"] * (steps // output.decimate + 1)  # and its copy
    else:
        by_section = 0
    parts = {
        "catenary.element_length": FLOAT * (mesh + fixed),
        "catenary.point_masses": FLOAT * 16 * 3 * size["point_masses"],
        "catenary.joints": FLOAT * 16 * 3 * size["joints"],
        "catenary.wear.wavelength": FLOAT * 12 * size["wear_knots"],  # random wear's knots and its cubic
        "run.probes": FLOAT * probes * (per_fixed_point + (3 * steps if full else 0) + 2 * CHUNK_STEPS),
        "run.dt": FLOAT * histories,
        "output.variables": FLOAT * by_section,
        # dense chain operators (mass, damping, stiffness, inverse, three Newmark folds) and the
        # contact rows' sensitivity and active-set tableaux
        "pantographs": FLOAT * (8 * sum(len(p.masses) for p in lumped) ** 2 + 3 * rows * (rows + 1)),
    }
    return Footprint(steps=steps, dofs=n, modes=m, parts=parts)


def limits() -> tuple[float, float]:
    """(max steps, max bytes): from PANTOSIM_MAX_STEPS and PANTOSIM_MAX_MEMORY_GB, else 5e7
    steps and half of this machine's memory."""
    steps = _positive_env("PANTOSIM_MAX_STEPS", DEFAULT_MAX_STEPS)
    default_gb = 0.5 * os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES") / 1e9
    return steps, 1e9 * _positive_env("PANTOSIM_MAX_MEMORY_GB", default_gb)


def _positive_env(name: str, default: float) -> float:
    text = os.environ.get(name)
    if text is None:
        return default
    try:
        value = float(text)
    except ValueError:
        value = -1.0
    if not value > 0:
        from .errors import CaseError

        raise CaseError(f"must be a positive number, got {text!r}", key=f"environment {name}")
    return value


def budget_problems(case, solver: str | None = None) -> list[tuple[str, str]]:
    """(key, reason) if ``case`` would exceed the step or memory limit."""
    found = footprint(case, solver)
    max_steps, max_bytes = limits()
    problems = []
    if found.steps > max_steps:
        problems.append(("run.dt", f"the run would take {found.describe()}, above the limit of {max_steps:,.0f} "
                                   "steps; choose a larger dt or a shorter run (or raise PANTOSIM_MAX_STEPS)"))
    elif found.bytes > max_bytes:
        problems.append((found.largest, f"the run would need {found.describe()}, above the limit of "
                                        f"{max_bytes / 1e9:.3g} GB; this key drives most of it (or raise "
                                        "PANTOSIM_MAX_MEMORY_GB)"))
    return problems


def modes_problems(n_dofs: int, count: int) -> list[tuple[str, str]]:
    """(key, reason) if computing ``count`` modes of a model of ``n_dofs`` DOFs would exceed the
    memory limit: a dense eigensolution (small models, or nearly all modes) holds four n×n
    arrays, Lanczos a basis of 2·count + 1 vectors and the shapes."""
    count = min(count, n_dofs)
    dense = n_dofs <= DENSE_LIMIT or count >= n_dofs - 1
    if n_dofs > DENSE_CUTOFF_LIMIT and count > n_dofs // 2:
        return [("--count", f"{count:,} modes of a model of {n_dofs:,} DOFs: more than half of them, from a model "
                            f"over {DENSE_CUTOFF_LIMIT:,} DOFs, is beyond what an eigensolver does in reasonable "
                            f"time and memory; ask for at most {n_dofs // 2:,}")]
    needed = FLOAT * (4 * n_dofs * n_dofs if dense else n_dofs * (3 * count + 1) + 40 * n_dofs) + FIXED_BYTES
    max_bytes = limits()[1]
    if needed > max_bytes:
        return [("--count", f"{count:,} modes of {n_dofs:,} DOFs would need about {needed / 1e9:.3g} GB, above "
                            f"the limit of {max_bytes / 1e9:.3g} GB; ask for fewer (or raise PANTOSIM_MAX_MEMORY_GB)")]
    return []
