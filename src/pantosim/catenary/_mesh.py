"""Compiled point location on a 1-D Hermite mesh: the hot part of every chunk's geometry."""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def hermite_locate(nodes, x, element, weights):
    """Fill element (N,) and the Hermite weights (N, 4) on (w_a, θ_a, w_b, θ_b) of positions
    x (N,) on a mesh with increasing ``nodes``. Returns −1, or the index of the first position
    off the mesh (NaN included); the last node belongs to the last element."""
    n_el = nodes.shape[0] - 1
    tol = 1e-9 * (nodes[n_el] - nodes[0])
    for i in range(x.shape[0]):
        xi = x[i]
        if not (xi >= nodes[0] - tol and xi <= nodes[n_el] + tol):
            return i
        e = min(max(int(np.searchsorted(nodes, xi, side="right")) - 1, 0), n_el - 1)
        h = nodes[e + 1] - nodes[e]
        s = min(max((xi - nodes[e]) / h, 0.0), 1.0)
        s2 = s * s
        s3 = s2 * s
        element[i] = e
        weights[i, 0] = 1.0 - 3.0 * s2 + 2.0 * s3
        weights[i, 1] = h * (s - 2.0 * s2 + s3)
        weights[i, 2] = 3.0 * s2 - 2.0 * s3
        weights[i, 3] = h * (s3 - s2)
    return -1


@njit(cache=True)
def hermite_points(nodes, dynamic_index, profile, x, dofs, weights, height):
    """For positions x (N,): the dynamic DOFs (N, 4) and weights (N, 4) of each point (a held
    DOF as index 0, weight 0) and the height (N,) of the nodal ``profile`` (full DOFs) there.
    Returns −1, or the index of the first position off the mesh."""
    bad = hermite_locate(nodes, x, dofs[:, 0], weights)
    if bad >= 0:
        return bad
    for i in range(x.shape[0]):
        first = 2 * dofs[i, 0]
        total = 0.0
        for k in range(4):
            total += weights[i, k] * profile[first + k]
            dof = dynamic_index[first + k]
            if dof >= 0:
                dofs[i, k] = dof
            else:
                dofs[i, k] = 0
                weights[i, k] = 0.0
        height[i] = total
    return -1
