"""Compiled point location on a 1-D Hermite mesh: the hot part of every chunk's geometry.

Points come as an (n, T) array: T tracks (the contact rows of a chunk, say) of n points each.
A track's point is tried first in the element of the track's point before, and the next (a
moving point crosses an element in many steps); only a miss searches the mesh.
"""

from __future__ import annotations

import numpy as np
from numba import njit


def as_tracks(x: np.ndarray) -> np.ndarray:
    """``x`` (floats) as (n, T) tracks: its last axis the tracks, a 1-D array one track."""
    x = np.asarray(x, dtype=float)
    return x.reshape(-1, x.shape[-1]) if x.ndim >= 2 and x.shape[-1] > 0 else x.reshape(-1, 1)


@njit(cache=True)
def hermite_locate(nodes, x, element, weights):
    """Fill element (n, T) and the Hermite weights (n, T, 4) on (w_a, θ_a, w_b, θ_b) of the
    positions x (n, T) on a mesh with increasing ``nodes``. Returns −1, or the flat index
    (i·T + t) of the first position off the mesh (NaN included); the last node belongs to the
    last element."""
    n_el = nodes.shape[0] - 1
    tol = 1e-9 * (nodes[n_el] - nodes[0])
    last = np.zeros(x.shape[1], dtype=np.int64)
    for i in range(x.shape[0]):
        for t in range(x.shape[1]):
            xi = x[i, t]
            if not (xi >= nodes[0] - tol and xi <= nodes[n_el] + tol):
                return i * x.shape[1] + t
            e = last[t]
            if not (nodes[e] <= xi < nodes[e + 1]):  # as the search below decides, for interior points
                if e + 1 < n_el and nodes[e + 1] <= xi < nodes[e + 2]:
                    e += 1
                else:
                    e = min(max(int(np.searchsorted(nodes, xi, side="right")) - 1, 0), n_el - 1)
            last[t] = e
            h = nodes[e + 1] - nodes[e]
            s = min(max((xi - nodes[e]) / h, 0.0), 1.0)
            s2 = s * s
            s3 = s2 * s
            element[i, t] = e
            weights[i, t, 0] = 1.0 - 3.0 * s2 + 2.0 * s3
            weights[i, t, 1] = h * (s - 2.0 * s2 + s3)
            weights[i, t, 2] = 3.0 * s2 - 2.0 * s3
            weights[i, t, 3] = h * (s3 - s2)
    return -1


@njit(cache=True)
def hermite_points(nodes, owner, dynamic_index, profile, absent, x, dofs, weights, height, part):
    """For positions x (n, T) on a mesh whose element e belongs to part owner[e] (−1: a gap, no
    structure there): the part (n, T), the dynamic DOFs (n, T, 4) and weights (n, T, 4) of each
    point (a held DOF, or any on a gap, as index 0, weight 0) and the height (n, T) of the nodal
    ``profile`` (full DOFs) there (``absent`` on a gap). Returns −1, or the flat index of the
    first position off the mesh."""
    bad = hermite_locate(nodes, x, dofs[:, :, 0], weights)
    if bad >= 0:
        return bad
    for i in range(x.shape[0]):
        for t in range(x.shape[1]):
            element = dofs[i, t, 0]
            if owner[element] < 0 and element > 0 and owner[element - 1] >= 0 and x[i, t] <= nodes[element]:
                element -= 1  # a part's last node is its own, as a mesh's last node is its last element's
                dofs[i, t, 0] = element
                weights[i, t, 0], weights[i, t, 1], weights[i, t, 2], weights[i, t, 3] = 0.0, 0.0, 1.0, 0.0
            part[i, t] = owner[element]
            if owner[element] < 0:
                for k in range(4):
                    dofs[i, t, k] = 0
                    weights[i, t, k] = 0.0
                height[i, t] = absent
                continue
            first = 2 * element
            total = 0.0
            for k in range(4):
                total += weights[i, t, k] * profile[first + k]
                dof = dynamic_index[first + k]
                if dof >= 0:
                    dofs[i, t, k] = dof
                else:
                    dofs[i, t, k] = 0
                    weights[i, t, k] = 0.0
            height[i, t] = total
    return -1
