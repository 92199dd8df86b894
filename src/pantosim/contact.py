"""Penalty contact and its active set, shared by every solver.

For pantograph p the gap (penetration) is δ_p = z_head − z_wire(x_c) − r(x_c) = g_pᵀU − s_p,
with g_p = +1 on the head and −N(x_c) on the wire DOFs. The force is F_p = k_c·max(0, δ_p),
pushing the head down and the wire up (paper eqs. 5–6).

Within a step a solver reduces the implicit system to the pantographs' gaps: without contact
forces the gaps would be d0; a contact multiplier c_q changes them by H[:, q]·c_q, where
H = Gᵀ S⁻¹ G is built from the solver's effective matrix S (positive definite). Active
pantographs satisfy (I/κ + H_AA) c_A = −d0_A, κ being the penalty stiffness as weighted by the
integrator. The active set is consistent when every active gap is positive and every inactive
gap is not; since I/κ + H is positive definite, Murty's least-index pivoting reaches it in a
finite number of flips from any start.
"""

from __future__ import annotations

import numpy as np
from numba import njit

MAX_FLIPS = 64


@njit(cache=True, inline="always")
def resolve_active_set(h, d0, kappa, active, multiplier, gap, work):
    """Make ``active`` consistent; fill ``multiplier`` (c) and ``gap`` (δ) in place.

    h: (n, n) gap sensitivities; d0: (n,) gaps without contact; kappa: weighted penalty
    stiffness (N/m); active: (n,) bool, the guess on entry; work: (n, n + 1) scratch.
    Returns the number of solves, or −1 if no consistent set was found.
    """
    n = d0.shape[0]
    for solves in range(1, MAX_FLIPS + 1):
        _solve_active(h, d0, kappa, active, multiplier, work)
        for i in range(n):
            total = d0[i]
            for j in range(n):
                total += h[i, j] * multiplier[j]
            gap[i] = total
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
    """Solve (I/κ + H_AA) c_A = −d0_A by Gaussian elimination (SPD, no pivoting needed)."""
    n = d0.shape[0]
    m = 0
    for i in range(n):
        multiplier[i] = 0.0
        if not active[i]:
            continue
        k = 0
        for j in range(n):
            if active[j]:
                work[m, k] = h[i, j] + (1.0 / kappa if i == j else 0.0)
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


def contact_force(gap: np.ndarray, stiffness: float) -> np.ndarray:
    """Penalty law F = k_c·max(0, δ), N."""
    return stiffness * np.maximum(gap, 0.0)
