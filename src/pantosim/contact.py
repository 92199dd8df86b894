"""Penalty contact and its active set, shared by every solver.

Contact is a list of rows. Row r joins a collector (a pantograph head's DOF, or the ground for
a fixed unilateral element of the structure) to a point x_r of the catenary. Its gap
(penetration) is δ_r = z_collector − z_wire(x_r) − s_r = g_rᵀU − s_r, with g_r = +1 on the
collector and −N(x_r) on the catenary DOFs, and its force F_r = k_r·max(0, δ_r), pushing the
collector down and the catenary up (paper eqs. 5–6). A pantograph owns one row per collector
strip (and, on overlaps, per bar); its contact force is the sum of its rows'.

Within a step a solver reduces the implicit system to the rows' gaps: without contact forces
the gaps would be d0; a contact multiplier c_q changes them by H[:, q]·c_q, where H = Gᵀ S⁻¹ G
is built from the solver's effective matrix S (positive definite). Active rows satisfy
(diag(1/κ) + H_AA) c_A = −d0_A, κ_r being row r's penalty stiffness as weighted by the
integrator. The active set is consistent when every active gap is positive and every inactive
gap is not. In λ = max(0, δ) this is a linear complementarity problem with matrix I + H·diag(κ),
a P-matrix: each principal minor is det(S + G_J κ_J G_Jᵀ)/det(S) > 0, because S plus the rows of
any subset J is still positive definite. That holds for penalty contacts (κ > 0) and also for
rows of negative stiffness that take out a spring contained in S (a slack dropper, κ = −k:
S − k g gᵀ is the structure without that dropper). So Murty's least-index pivoting reaches the
unique consistent set in a finite number of flips from any start; the active block
(diag(1/κ) + H)_AA is no longer definite then, but its leading minors do not vanish, so
elimination without pivoting still solves it. The flip budget
grows with the number of rows; starting from the last step's set, a step needs one or two.
"""

from __future__ import annotations

import numpy as np
from numba import njit

MIN_FLIPS = 64


@njit(cache=True, inline="always")
def resolve_active_set(h, d0, kappa, active, multiplier, gap, work):
    """Make ``active`` consistent; fill ``multiplier`` (c) and ``gap`` (δ) in place.

    h: (n, n) gap sensitivities; d0: (n,) gaps without contact; kappa: (n,) weighted penalty
    stiffness of each row (N/m); active: (n,) bool, the guess on entry; work: (n, n + 1)
    scratch. Returns the number of solves, or −1 if no consistent set was found within the
    flip budget (max(64, 16·n²)).
    """
    n = d0.shape[0]
    for solves in range(1, max(MIN_FLIPS, 16 * n * n) + 1):
        _solve_active(h, d0, kappa, active, multiplier, work)
        # δ = d0 + H·c over the active columns only: the others' c is 0, so skipping them adds
        # nothing and changes no bit of the sums (a step has a few active rows among ~100 droppers)
        for i in range(n):
            gap[i] = d0[i]
        for j in range(n):
            c = multiplier[j]
            if c != 0.0:
                for i in range(n):
                    gap[i] += h[i, j] * c
        flip = -1
        for i in range(n):
            if active[i] != (gap[i] > 0.0):
                flip = i
                break
        if flip < 0:
            return solves
        active[flip] = not active[flip]
    return -1


@njit(cache=True, inline="always")
def _solve_active(h, d0, kappa, active, multiplier, work):
    """Solve (diag(1/κ) + H)_AA c_A = −d0_A by Gaussian elimination (no leading minor vanishes:
    see the module's docstring, so no pivoting is needed)."""
    n = d0.shape[0]
    m = 0
    for i in range(n):
        multiplier[i] = 0.0
        if not active[i]:
            continue
        k = 0
        for j in range(n):
            if active[j]:
                work[m, k] = h[i, j] + (1.0 / kappa[i] if i == j else 0.0)
                k += 1
        work[m, n] = -d0[i]
        m += 1
    for col in range(m):
        pivot = work[col, col]
        for row in range(col + 1, m):
            factor = work[row, col] / pivot
            for k in range(col, m):
                work[row, k] -= factor * work[col, k]
            work[row, n] -= factor * work[col, n]
    for row in range(m - 1, -1, -1):
        total = work[row, n]
        for k in range(row + 1, m):
            total -= work[row, k] * work[k, n]
        work[row, n] = total / work[row, row]
    m = 0
    for i in range(n):
        if active[i]:
            multiplier[i] = work[m, n]
            m += 1


def contact_force(gap: np.ndarray, stiffness) -> np.ndarray:
    """Penalty law F = k·max(0, δ), N (``stiffness`` per row, or one value): the force a row
    adds to the linear system."""
    return stiffness * np.maximum(gap, 0.0)


def element_force(gap: np.ndarray, stiffness: np.ndarray) -> np.ndarray:
    """The force each row's element carries, N: a contact's k·max(0, δ); for a row of negative
    stiffness −k, a tension-only spring whose linear part is in the structure (a dropper), its
    tension k·max(0, −δ), zero when slack (the row's own force only cancels the compression).
    Both are max(0, k·δ) with the row's signed stiffness: one product, no temporaries."""
    return np.maximum(stiffness * gap, 0.0)
